"""What the benchmark scripts share (they run as scripts: ``python bench/bench_x.py``)."""

import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def code_state() -> str:
    """HEAD and the uncommitted package files: what the measured code was built from."""
    def git(*arguments):
        try:
            return subprocess.run(['git', '-C', str(REPO), *arguments], capture_output=True,
                                  text=True, timeout=10).stdout.rstrip()
        except (OSError, subprocess.SubprocessError):
            return ''
    head = git('rev-parse', '--short', 'HEAD') or 'unknown'
    dirty = [line[3:] for line in git('status', '--porcelain', '--', 'thruster_sim', 'config',
                                      'setup.py', 'package.xml').splitlines() if line]
    return f'commit {head}' + (f' plus uncommitted changes to {", ".join(dirty)}'
                               if dirty else ' (package files clean)')
