"""What the benchmark scripts share (they run as scripts: ``python bench/bench_<name>.py``)."""

import datetime
import fcntl
import json
import math
import os
import platform
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
#: Where ``record_results`` writes; THRUSTER_SIM_BENCH_RESULTS names another folder, or
#: ``none`` for no file.
RESULTS = REPO / 'bench' / 'results'
RESULTS_SCHEMA = 1


def _git(*arguments) -> str:
    """The output of a git command in this checkout ('' when git cannot answer)."""
    try:
        return subprocess.run(['git', '-C', str(REPO), *arguments], capture_output=True,
                              text=True, timeout=10).stdout.rstrip()
    except (OSError, subprocess.SubprocessError):
        return ''


def head_commit() -> str:
    """The short hash of this checkout's HEAD ('unknown' outside git)."""
    return _git('rev-parse', '--short', 'HEAD') or 'unknown'


def code_state() -> str:
    """HEAD and the uncommitted package files: what the measured code was built from."""
    head = head_commit()
    dirty = [line[3:] for line in _git('status', '--porcelain', '--', 'thruster_sim', 'config',
                                       'setup.py', 'package.xml').splitlines() if line]
    return f'commit {head}' + (f' plus uncommitted changes to {", ".join(dirty)}'
                               if dirty else ' (package files clean)')


def code_tree(commit: str, directory: Path) -> Path:
    """Extract ``thruster_sim`` and ``config`` of ``commit`` (git archive) into ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(['git', '-C', str(REPO), 'archive', commit, 'thruster_sim',
                              'config'], capture_output=True, check=True).stdout
    subprocess.run(['tar', '-x', '-C', str(directory)], input=archive, check=True)
    return directory


def run_in_tree(tree: Path | None, arguments: list[str], timeout: float = 600.0) -> dict:
    """Run ``python arguments`` importing thruster_sim from ``tree`` (None: this checkout).

    Returns the JSON object the script prints on its last line of output.
    """
    import json
    import os
    import sys
    path = [str(tree or REPO), *filter(None, [os.environ.get('PYTHONPATH')])]
    environment = dict(os.environ, PYTHONPATH=os.pathsep.join(path))
    if tree is not None:
        # The tree's own config/ (code_tree extracts it), not the installed one of this
        # checkout, which an older package may not read (a layout key it does not know).
        environment.pop('AMENT_PREFIX_PATH', None)
    process = subprocess.run([sys.executable, *arguments], capture_output=True, text=True,
                             timeout=timeout, check=True, env=environment)
    return json.loads(process.stdout.strip().splitlines()[-1])


def machine() -> dict:
    """The machine and the software a benchmark ran on, for its results file."""
    cpu = 'unknown'
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as cpuinfo:
            cpu = next((line.split(':', 1)[1].strip() for line in cpuinfo
                        if line.startswith('model name')), cpu)
    except OSError:
        pass
    versions = {}
    from importlib.metadata import PackageNotFoundError, version
    for name, distribution in (('numpy', 'numpy'), ('numba', 'numba'), ('scipy', 'scipy'),
                               ('rclpy', 'ros-jazzy-rclpy'), ('rosbags', 'rosbags'),
                               ('mcap', 'mcap')):
        try:
            versions[name] = version(distribution)
        except PackageNotFoundError:
            pass
    cores = (len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity')
             else os.cpu_count())
    return {'nproc': cores, 'cpu': cpu, 'arch': platform.machine(),
            'system': f'{platform.system()} {platform.release()}',
            'python': platform.python_version(), **versions,
            'numba_disabled': os.environ.get('THRUSTER_SIM_NUMBA') == '0',
            'load_average': [round(v, 2) for v in os.getloadavg()]}


def _number(value):
    """A figure as JSON holds it: a finite float, or None for not measured."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return float(f'{value:.6g}') if math.isfinite(value) else None


def record_results(benchmark: str, figures: dict, targets: dict | None = None, *,
                   quick: bool = False, info: dict | None = None,
                   directory: Path | str | None = None) -> Path | None:
    """Append this run's figures to ``bench/results/<date>-<commit>.json``; return the file.

    ``figures`` maps names (unit in the name: ``_us``, ``_pct``, ``_x``...) to numbers, None
    or NaN for not measured.  ``targets`` maps a figure to ``('<=' or '>=', limit)``; the
    verdict is stored beside it.  ``info`` holds anything that is not a number (the commit
    compared against, a digest).  One file per UTC date and commit holds every run made
    there, in the order they ended; ``bench/trend.py`` reads them.
    """
    where = directory if directory is not None else os.environ.get(
        'THRUSTER_SIM_BENCH_RESULTS', str(RESULTS))
    if str(where).lower() == 'none':
        return None
    now = datetime.datetime.now(datetime.timezone.utc)
    commit = head_commit()
    numbers = {name: _number(value) for name, value in figures.items()}
    for name in targets or {}:
        numbers.setdefault(name, None)      # a target of a part not run: not measured
    verdicts = {}
    for name, (sense, limit) in (targets or {}).items():
        value = numbers.get(name)
        met = None if value is None else (value <= limit if sense == '<=' else value >= limit)
        verdicts[name] = {'sense': sense, 'limit': limit, 'met': met}
    run = {'benchmark': benchmark, 'ended_utc': now.strftime('%Y-%m-%dT%H:%M:%SZ'),
           'command': ' '.join(['python', os.path.relpath(sys.argv[0], REPO), *sys.argv[1:]]),
           'code': code_state(), 'quick': quick, 'machine': machine(), 'figures': numbers,
           'targets': verdicts, 'info': info or {}}
    folder = Path(where)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f'{now:%Y-%m-%d}-{commit}.json'
    lock = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(lock, fcntl.LOCK_EX)      # two benchmarks ending together
        results = (json.loads(path.read_text(encoding='utf-8')) if path.exists() else
                   {'schema': RESULTS_SCHEMA, 'date': f'{now:%Y-%m-%d}', 'commit': commit,
                    'runs': []})
        results['runs'].append(run)
        results['runs'].sort(key=lambda entry: entry['ended_utc'])
        scratch = path.with_name(path.name + '.part')
        scratch.write_text(json.dumps(results, indent=1) + '\n', encoding='utf-8')
        scratch.replace(path)
    finally:
        os.close(lock)
    print(f'results: {path.relative_to(REPO) if path.is_relative_to(REPO) else path}')
    return path
