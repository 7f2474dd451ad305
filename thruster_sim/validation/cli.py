"""``ros2 run thruster_sim validate``: run the paper's experiments on the model and check them.

Exit status: 0 when every figure the paper states is met, 1 when one is
missed, 2 for bad input (an invalid parameter file, an unwritable directory).
"""

from __future__ import annotations

import argparse
import csv
import json
import signal
import sys
from pathlib import Path

import numpy as np

from ..console import ConsoleLogger
from ..config_files import ConfigError, load_thruster_parameters
from ..physics.parameters import ParameterError
from .experiments import STEP_COLUMNS
from .report import ValidationResult, validate_parameters

SWEEP_COLUMNS = ('u_v_V', 'p_load_Pa', 'q_motor_m3s', 'n_rpm', 'm_prop_Nm', 'thrust_N')


def _logger() -> ConsoleLogger:
    return ConsoleLogger('thruster_sim.validate')


def step_csv_name(voltage: float) -> str:
    """Return the CSV file name of a step test, e.g. ``step_+5.0V.csv``."""
    return f'step_{voltage:+.1f}V.csv'


def _write_csv(path: Path, columns, rows) -> None:
    with path.open('w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(columns)
        writer.writerows(rows)


def write_outputs(result: ValidationResult, directory: Path, figures: bool = True) -> list[Path]:
    """Write the step CSVs, sweep.csv, summary.json and (optionally) the figures."""
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for voltage, trace in sorted(result.steps.items()):
        path = directory / step_csv_name(voltage)
        _write_csv(path, STEP_COLUMNS,
                   np.column_stack([trace[c] for c in STEP_COLUMNS]).tolist())
        written.append(path)
    path = directory / 'sweep.csv'
    _write_csv(path, SWEEP_COLUMNS,
               np.column_stack([result.sweep[c] for c in SWEEP_COLUMNS]).tolist())
    written.append(path)
    path = directory / 'summary.json'
    path.write_text(json.dumps(result.summary(), indent=2) + '\n', encoding='utf-8')
    written.append(path)
    if figures:
        from .figures import write_figures
        written += write_figures(result, directory)
    return written


def _table(result: ValidationResult) -> str:
    lines = [f'thruster_sim validate: {result.parameters.model_name}, steps from rest at V_A = 0',
             f'{"":4} {"figure":<10} {"quantity":<58} {"paper":>10} {"model":>10} {"error":>9}']
    bounds = {'at least': '>=', 'at most': '<='}
    for check in result.checks:
        if check.tolerance_kind in bounds:
            # A bound, not a value to match: no error to show, the verdict says it.
            paper, error = f'{bounds[check.tolerance_kind]} {check.paper:.4g}', ''
        else:
            paper = f'{check.paper:.4g}'
            error = (f'{100 * check.error:+.2f}%' if check.tolerance_kind == 'relative'
                     else f'{check.error:+.3g}')
        lines.append(f'{"ok" if check.passed else "FAIL":4} {check.figure:<10} '
                     f'{check.quantity[:58]:<58} {paper:>10} {check.model:>10.4g} '
                     f'{error:>9}')
    summary = result.summary()['closed_loop']

    def loop(curve):
        worst = summary[curve]
        demand, error = worst['worst_demand_N'], worst['worst_error_N']
        verdict = 'within' if worst['within_tolerance'] else 'outside'
        return (f'{error:+.3g} N ({100 * error / abs(demand):+.2f} %) at {demand:g} N, '
                f'{verdict} 2 % or 10 N')
    lines.append('thrust commanded through u_v = f(T), held 3 s, 10 N to max, both signs; '
                 'worst against 2 % or 10 N:')
    lines.append(f'     paper eq. (16) {loop("paper_eq16")}; refit {loop("refit")}')
    lines.append('PASS: every stated figure is met' if result.passed else
                 'FAIL: a stated figure is missed')
    return '\n'.join(lines)


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    parser = argparse.ArgumentParser(
        prog='validate',
        description='Run the paper\'s experiments (Huang et al. 2018) on the hydraulic thruster '
                    'model: steps of -5, -3, -1, 1, 3, 5 V for 1 s from rest at V_A = 0 '
                    '(Figs. 3-8), the steady sweep 0-5 V (Figs. 9-12) and thrust commanded '
                    'through u_v = f(T) (eq. 16); check every figure the paper states.',
        epilog='Exit status: 0 all figures met, 1 a figure missed, 2 bad input, 130 interrupted '
               '(Ctrl-C or SIGTERM: no verdict).')
    source = parser.add_mutually_exclusive_group()
    source.add_argument('--type', default='hte380ba_32', metavar='NAME',
                        help='thruster parameter set in config/thrusters (default: %(default)s)')
    source.add_argument('--params', type=Path, metavar='FILE',
                        help='a thruster parameter YAML file instead of --type')
    parser.add_argument('--out', type=Path, metavar='DIR',
                        help='write step_<V>.csv, sweep.csv, summary.json and Figs. 3-12 here')
    parser.add_argument('--no-figures', action='store_true', help='with --out: skip the PNGs')
    parser.add_argument('--json', action='store_true',
                        help='print the summary as JSON instead of a table')
    return parser


#: Exit status of an interrupted check: not 0, which would read as a pass.
INTERRUPTED = 130


def _interrupted(signum, frame) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``validate`` executable; SIGINT (Ctrl-C) or SIGTERM end it with 130.

    Both are taken over as the other executables take them (``signals.StopSignals``), also
    when the process started with SIGINT ignored (a script's background job): a check that
    cannot be stopped would pass where it was meant to be interrupted.
    """
    program = argv is None
    stops = (signal.SIGINT, signal.SIGTERM)
    previous = {signum: signal.signal(signum, _interrupted) for signum in stops}
    try:
        return _validate(argv)
    except KeyboardInterrupt:
        # Later signals must not turn the one-line message into a traceback.
        for signum in stops:
            signal.signal(signum, signal.SIG_IGN)
        _logger().error('interrupted: no verdict')
        return INTERRUPTED
    finally:
        # As the program: a signal after the verdict cannot change its exit status; called
        # in-process: the caller's handlers back.
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_IGN if program else handler)


def _validate(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    log = _logger()
    try:
        parameters = load_thruster_parameters(args.params or args.type)
    except (ConfigError, ParameterError) as error:
        log.error(str(error))
        return 2
    log.info(f'{parameters.model_name}: running the paper\'s experiments')
    result = validate_parameters(parameters)
    if args.out is not None:
        try:
            written = write_outputs(result, args.out, figures=not args.no_figures)
        except OSError as error:
            log.error(f'cannot write to {args.out}: {error.strerror or error}')
            return 2
        log.info(f'wrote {len(written)} files to {args.out}')
    if args.json:
        print(json.dumps(result.summary(), indent=2))
    else:
        print(_table(result))
    return 0 if result.passed else 1


if __name__ == '__main__':
    sys.exit(main())
