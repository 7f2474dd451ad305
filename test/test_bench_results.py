"""The benchmarks' results files: the writer every benchmark calls, the trend script, the files.

The benchmarks themselves are not tests (they time things); what is tested here is that their
figures land where docs/BENCHMARKS.md says, in the form ``bench/trend.py`` reads, and that the
files in ``bench/results`` keep that form.  No ROS.
"""

import datetime
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / 'bench'
sys.path.insert(0, str(BENCH))

import benchutil  # noqa: E402  (bench/)
import trend  # noqa: E402  (bench/)


def head() -> str:
    return subprocess.run(['git', '-C', str(REPO), 'rev-parse', '--short', 'HEAD'],
                          capture_output=True, text=True, check=True).stdout.strip()


def test_runs_are_appended_to_the_file_of_their_date_and_commit(tmp_path):
    first = benchutil.record_results('bench_x', {'a_us': 3.0, 'b_x': math.nan, 'c': None},
                                     {'a_us': ('<=', 2.0), 'b_x': ('>=', 1.0),
                                      'd_x': ('>=', 5.0)},        # d: its part not run
                                     directory=tmp_path)
    second = benchutil.record_results('bench_y', {'a_us': 1.5}, {'a_us': ('>=', 1.0)},
                                      quick=True, info={'against': 'abc1234'},
                                      directory=tmp_path)
    today = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d')
    assert first == second == tmp_path / f'{today}-{head()}.json'
    assert sorted(p.name for p in tmp_path.iterdir()) == [first.name]
    results = json.loads(first.read_text())
    assert (results['schema'], results['date'], results['commit']) == (1, today, head())
    one, two = results['runs']
    assert (one['benchmark'], two['benchmark']) == ('bench_x', 'bench_y')
    assert one['figures'] == {'a_us': 3.0, 'b_x': None, 'c': None, 'd_x': None}
    assert one['targets'] == {'a_us': {'sense': '<=', 'limit': 2.0, 'met': False},
                              'b_x': {'sense': '>=', 'limit': 1.0, 'met': None},
                              'd_x': {'sense': '>=', 'limit': 5.0, 'met': None}}
    assert two['targets']['a_us']['met'] is True
    assert (one['quick'], two['quick'], two['info']) == (False, True, {'against': 'abc1234'})
    assert one['ended_utc'] <= two['ended_utc']
    assert one['code'].startswith(f'commit {head()}')
    assert one['machine']['nproc'] >= 1 and one['machine']['python'].count('.') == 2


def test_no_file_when_the_results_folder_is_none(tmp_path, monkeypatch):
    monkeypatch.setenv('THRUSTER_SIM_BENCH_RESULTS', 'none')
    monkeypatch.chdir(tmp_path)
    assert benchutil.record_results('bench_x', {'a': 1.0}) is None
    assert list(tmp_path.iterdir()) == []


def write_results(folder: Path, date: str, commit: str, runs: list[dict]) -> None:
    (folder / f'{date}-{commit}.json').write_text(json.dumps(
        {'schema': 1, 'date': date, 'commit': commit, 'runs': runs}))


def test_trend_prints_a_figure_across_the_rounds_in_time_order(tmp_path, capsys):
    target = {'sense': '<=', 'limit': 1.3}
    write_results(tmp_path, '2026-12-15', 'bbbbbbb', [
        {'benchmark': 'bench_fleet', 'ended_utc': '2026-12-15T10:24:00Z', 'quick': False,
         'figures': {'cpu_over_floor': 1.31}, 'targets': {'cpu_over_floor': dict(
             target, met=False)}},
        {'benchmark': 'bench_core', 'ended_utc': '2026-12-15T10:22:00Z', 'quick': True,
         'figures': {'real_time_factor_n8': 3017.6}, 'targets': {}}])
    write_results(tmp_path, '2026-12-13', 'aaaaaaa', [
        {'benchmark': 'bench_fleet', 'ended_utc': '2026-12-13T20:24:00Z', 'quick': False,
         'figures': {'cpu_over_floor': 1.22, 'fleet_cpu_pct': None},
         'targets': {'cpu_over_floor': dict(target, met=True)}, 'reconstructed': True}])
    assert trend.main(['--results', str(tmp_path), 'cpu_over_floor']) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == 'bench_fleet.cpu_over_floor   (target <= 1.3)'
    assert [line.split() for line in lines[1:3]] == [
        ['2026-12-13', '20:24', 'aaaaaaa', '1.22', 'met', 'reconstructed'],
        ['2026-12-15', '10:24', 'bbbbbbb', '1.31', 'MISSED']]
    assert trend.main(['--results', str(tmp_path), '--full', 'bench_*.*']) == 0
    shown = capsys.readouterr().out
    assert 'bench_core.real_time_factor_n8' not in shown      # a --quick run
    assert re.search(r'bench_fleet\.fleet_cpu_pct\n .* aaaaaaa +- ', shown)
    assert trend.main(['--results', str(tmp_path), 'no_such_figure']) == 1
    assert trend.main(['--results', str(tmp_path)]) == 0
    listing = capsys.readouterr().out.splitlines()
    assert listing[0].split()[:4] == ['bench_core.real_time_factor_n8', '1', 'runs,', 'latest']


RESULTS_FILES = sorted((BENCH / 'results').glob('*.json'))


@pytest.mark.parametrize('path', RESULTS_FILES, ids=[p.name for p in RESULTS_FILES])
def test_the_results_files_keep_the_form_trend_reads(path):
    results = json.loads(path.read_text())
    assert path.name == f'{results["date"]}-{results["commit"]}.json'
    assert results['schema'] == benchutil.RESULTS_SCHEMA
    times = [run['ended_utc'] for run in results['runs']]
    assert times == sorted(times) and all(t.startswith(results['date']) for t in times)
    for run in results['runs']:
        assert (BENCH / f'{run["benchmark"]}.py').exists(), run['benchmark']
        assert run['code'].startswith('commit ') and run['command'].split()[0] in (
            'python', 'PYTHONPATH=.', 'PYTHONPATH=.:bench', 'bash')
        for name, value in run['figures'].items():
            assert value is None or (isinstance(value, (int, float)) and math.isfinite(value))
        for name, target in run['targets'].items():
            value = run['figures'][name]
            expected = (None if value is None else value <= target['limit']
                        if target['sense'] == '<=' else value >= target['limit'])
            assert target['met'] == expected, (run['benchmark'], name)
        assert not run.get('reconstructed') or run['source'].startswith('docs/BENCHMARKS.md')


def test_there_are_results_files():
    assert RESULTS_FILES, 'bench/results holds no results'


@pytest.mark.parametrize('script', sorted(BENCH.glob('bench_*.py')), ids=lambda p: p.name)
def test_every_benchmark_records_its_figures_and_has_its_section(script):
    assert f"record_results('{script.stem}'" in script.read_text()
    page = (REPO / 'docs' / 'BENCHMARKS.md').read_text()
    assert re.search(rf'^## .*\b{script.name}\b', page, re.MULTILINE), script.name
