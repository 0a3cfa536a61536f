# Copyright 2026 The tdirb_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""The ``tdirb`` argument parser: every command's options, their defaults and units."""

import argparse
import math
import os
from pathlib import Path
import re

from .bag_replay import OFFLINE_MAX_SOLVE_TIME, REPLAY_TOPICS
from .core import SolverOptions
from .core.config import PRESETS
from .core.newton import FAST_ITERATIONS
from .settings import MONITOR_PARAMETERS

EXIT_OK, EXIT_NOT_CONVERGED, EXIT_BAD_INPUT = 0, 1, 2


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'not finite: {text!r}')
    return value


def _add_model_options(p: argparse.ArgumentParser) -> None:
    p.add_argument('--config', type=Path, metavar='FILE|PRESET',
                   help="bearing YAML, or a shipped preset's name: "
                        f'{", ".join(PRESETS)} (default: paper_tdirb, the Table 1 '
                        'bearing of the paper)')
    p.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                   help='override one bearing key, e.g. --set friction_coefficient=0.1 '
                        '(repeatable; keys and units: see the YAML preset)')
    p.add_argument('--max-iterations', type=int, default=SolverOptions().max_iterations,
                   metavar='N', help='outer Newton iterations per solver attempt (default '
                                     '%(default)s; a warm-started batch case first tries a '
                                     f'fast path of at most {FAST_ITERATIONS}); a case '
                                     'that no attempt finishes is reported as not converged')


# The paper's rated speed of the 5 MW floating direct-drive turbine.
SHAFT_SPEED_RPM = 12.1
NEGATIVE_NUMBER = re.compile(r'^-(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$')
# One solve of tdirb solve / batch / plot may take this long before it returns its best state
# with status time_limit: some 25 times the slowest cold solve of the main robustness cells
# (0.38 s in BENCHMARKS.md), room for this VM, whose speed has varied 5x between runs.
CLI_MAX_SOLVE_TIME = 10.0


def _add_solve_bounds(p: argparse.ArgumentParser) -> None:
    p.add_argument('--max-solve-time', type=_finite_float, default=CLI_MAX_SOLVE_TIME,
                   metavar='S', help='wall-clock bound of one solve [s]; a solve that hits it '
                                     'returns its best state with status time_limit (default '
                                     '%(default)s)')
    p.add_argument('--max-solve-evaluations', type=_finite_float, default=0.0, metavar='N',
                   help='work bound of one solve in whole-bearing evaluations, the same on '
                        'every machine (the results report theirs); a solve that hits it '
                        'returns its best state with status evaluation_limit (default 0: none)')


class _Parser(argparse.ArgumentParser):
    """
    An argument parser whose errors are one line (``--help`` shows the usage).

    Negative numbers with an exponent (``--fz -350e3``) are values, not options: argparse's own
    test only knows ``-350`` and ``-3.5``.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f'{self.prog}: error: {message}\n')


def build_parser() -> argparse.ArgumentParser:
    """Return the ``tdirb`` argument parser."""
    parser = _Parser(
        prog='tdirb',
        description='Internal loads of a tapered double-inner-ring roller bearing (SI units).')
    sub = parser.add_subparsers(dest='command', required=True)

    solve = sub.add_parser(
        'solve', help='solve one load case',
        description='Solve one load case. Forces in N, moments in N m, tilts in rad. A tilt '
                    'given is prescribed (misalignment) and its moment becomes a reaction '
                    'output; a tilt not given is free and the moment is applied.')
    _add_load_options(solve)
    _add_model_options(solve)
    _add_solve_bounds(solve)
    solve.add_argument('--json', action='store_true', help='print one JSON object (SI)')
    solve.add_argument('--slices', action='store_true',
                       help='with --json: include slice loads and pressures')
    _add_life_options(solve)

    batch = sub.add_parser(
        'batch', help='solve every case of a CSV file',
        description='Solve each row of CASES.csv (columns fx, fy, fz [N], mx, my [N m], '
                    'tilt_x, tilt_y [rad], optional stamp; an empty tilt cell = free tilt, a '
                    'missing column = 0 load / free tilt), each warm-started from the previous '
                    'case. OUT.csv gets one summary row per case, OUT.jsonl the full --json '
                    'object per case. Exit 0 if every case converged, 1 if some did not, 2 on '
                    'bad input.')
    batch.add_argument('cases', type=Path, metavar='CASES.csv')
    batch.add_argument('-o', '--output', type=Path, required=True,
                       metavar='OUT.csv|OUT.parquet|OUT.jsonl',
                       help='.parquet needs the extra tdirb_ros[parquet] (pyarrow)')
    _add_model_options(batch)
    _add_solve_bounds(batch)
    batch.add_argument('--overwrite', action='store_true', help='replace an existing output')
    _add_life_options(batch)
    batch.add_argument('--keep-going', action='store_true',
                       help='write an error record for a bad row and go on (exit code 2 still '
                            'reports the bad rows)')
    duty = sub.add_parser(
        'duty', help='rate a duty cycle: life of each load case and of the whole cycle',
        description='Each row of CASES.csv is a load case (as in batch) held for a share: '
                    'exactly one of the columns time_share, hours (both at the rpm column or '
                    '--speed-rpm) or revolutions. Prints and writes (-o, csv or json) each '
                    "case's L10r, S0 and share of the damage, and the cycle's L10r and L10rh "
                    "by Miner's rule (ISO/TS 16281:2008).")
    duty.add_argument('cases', type=Path, metavar='CASES.csv')
    duty.add_argument('-o', '--output', type=Path, metavar='OUT.csv|OUT.json')
    duty.add_argument('--overwrite', action='store_true', help='replace an existing output')
    duty.add_argument('--speed-rpm', type=_finite_float, default=SHAFT_SPEED_RPM,
                      metavar='RPM', help='speed of rows without an rpm (default %(default)s)')
    _add_model_options(duty)
    _add_solve_bounds(duty)
    replay = sub.add_parser(
        'replay', help='solve every wrench of a rosbag2 file into an output bag',
        description='Read INPUT_BAG (mcap or sqlite3) with rosbags (no ROS needed), solve the '
                    'bearing for every wrench and write OUTPUT_BAG: the input topics unchanged '
                    "plus the live node's outputs but the slice loads "
                    f"({', '.join(REPLAY_TOPICS)}). The output appears only when complete. "
                    'With several INPUT_BAGs (or --workers, --scheduler), -o is a directory: '
                    'one output per input, the bags of one input directory (one turbine) in '
                    'start-time order with the damage handed on, turbines in parallel; a re-run '
                    'skips bags whose outputs are complete.')
    replay.add_argument('input', type=Path, nargs='+', metavar='INPUT_BAG')
    replay.add_argument('-o', '--output', type=Path, required=True,
                        metavar='OUTPUT_BAG|OUTDIR')
    replay.add_argument('--workers', type=int, metavar='N',
                        help='worker processes for several bags (default: the cores, '
                             f'{os.cpu_count()} here)')
    replay.add_argument('--scheduler', metavar='ADDRESS',
                        help='with several bags: run them on the Dask distributed cluster at '
                             'ADDRESS (e.g. tcp://10.0.0.5:8786; pip install '
                             '"tdirb_ros[fleet]"); every worker must see the bags and OUTDIR '
                             'at the same paths')
    replay.add_argument('--tables', action='store_true',
                        help='with several bags: write OUTDIR/<bag>_wrenches.csv for each '
                             '(the --table layout)')
    replay.add_argument('--wrench-topic', default='/shaft/wrench',
                        help='geometry_msgs/WrenchStamped topic (default %(default)s)')
    replay.add_argument('--misalignment-topic', default='/shaft/misalignment',
                        help='geometry_msgs/Vector3Stamped topic (default %(default)s)')
    replay.add_argument('--namespace', default='', help='namespace of the output topics')
    replay.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    replay.add_argument('--overwrite', action='store_true', help='replace an existing output')
    replay.add_argument('--partial', action='store_true',
                        help='on a read error keep what was solved as OUTPUT_BAG.partial')
    replay.add_argument('--speed-topic', default='/shaft/speed',
                        help='geometry_msgs/TwistStamped shaft speed, used with --speed-source '
                             'topic (default %(default)s)')
    replay.add_argument('--damage-state', type=Path, metavar='IN.json',
                        help='continue the damage of an earlier replay (its --damage-state-out)')
    replay.add_argument('--damage-state-out', type=Path, metavar='OUT.json',
                        help='write the final damage state (to continue with the next bag)')
    replay.add_argument('--table', type=Path, metavar='FILE.csv|FILE.parquet',
                        help='also write one tidy row per wrench: stamp, inputs, per-row '
                             'results, life, damage, status, level (SI, angles in rad); '
                             '.parquet needs the extra tdirb_ros[parquet] (pyarrow)')
    replay.add_argument('--life-period', type=_finite_float, default=60.0, metavar='S',
                        help='life status and life/summary every S seconds of bag time '
                             '(default %(default)s; also at the end)')
    _add_monitor_options(replay, max_solve_time=OFFLINE_MAX_SOLVE_TIME)
    _add_model_options(replay)

    summary = sub.add_parser(
        'summary', help='one line per turbine of a many-bag replay, and a fleet table',
        description='Read the <bag>_life.json files that tdirb replay wrote in OUTDIR; print '
                    'one line per turbine (time span, wrenches solved/failed, max p_max, min '
                    'S0, damage) and write a CSV with one row per bag and per turbine '
                    '(default OUTDIR/fleet_summary.csv, rewritten on each run).')
    summary.add_argument('outdir', type=Path, metavar='OUTDIR')
    summary.add_argument('-o', '--output', type=Path, metavar='FILE.csv',
                         help='the fleet table elsewhere (then refused if it exists)')
    summary.add_argument('--overwrite', action='store_true', help='replace an existing -o')

    play = sub.add_parser('play', help="publish a bag's wrench and misalignment over DDS",
                          description='Publish the wrench and misalignment topics of BAG with '
                                      'the recorded timing (loopback DDS as set in the '
                                      'environment).')
    play.add_argument('bag', type=Path, metavar='BAG')
    play.add_argument('--rate', type=_finite_float, default=1.0,
                      help='playback speed factor (default 1)')
    play.add_argument('--loop', action='store_true', help='play again and again')
    play.add_argument('--topics', nargs='+', default=['/shaft/wrench', '/shaft/misalignment'])
    play.add_argument('--wait-for-subscribers', type=_finite_float, default=2.0, metavar='S',
                      help='wait up to S seconds for a subscriber on every topic (then '
                           'briefly more, for the subscribers to see the publishers too)')

    plot = sub.add_parser(
        'plot', help='PNG plots of a load case or of a replayed bag',
        description='Without --bag: solve the load case given (same options as solve) and '
                    'write load_vs_azimuth.png, load_zone_polar.png, roller_load_profile.png. '
                    'With --bag OUTPUT_BAG (from tdirb replay): write <bag>_time_series.png.')
    plot.add_argument('-o', '--output-dir', type=Path, required=True)
    plot.add_argument('--bag', type=Path, help='a bag written by tdirb replay')
    plot.add_argument('--namespace', default='', help='output namespace used by the replay')
    _add_load_options(plot)
    _add_model_options(plot)
    _add_solve_bounds(plot)
    return parser


def _add_life_options(p: argparse.ArgumentParser) -> None:
    p.add_argument('--life', action='store_true',
                   help='add ISO/TS 16281 rating life, static safety and damage rate')
    p.add_argument('--speed-rpm', type=_finite_float, default=SHAFT_SPEED_RPM, metavar='RPM',
                   help='shaft speed for hours and damage rate (default %(default)s, the '
                        "paper's rated speed)")


def _add_load_options(p: argparse.ArgumentParser) -> None:
    for name, unit in (('fx', 'N'), ('fy', 'N'), ('fz', 'N'), ('mx', 'N m'), ('my', 'N m')):
        p.add_argument(f'--{name}', type=_finite_float, default=0.0,
                       metavar='N' if unit == 'N' else 'NM',
                       help=f'{name.upper()} on the inner ring [{unit}] (default 0)')
    for axis in 'xyz':
        p.add_argument(f'--{axis}', type=_finite_float, metavar='M',
                       help=f'prescribed displacement along {axis} [m] (F{axis} becomes a '
                            'reaction)')
    p.add_argument('--tilt-x', type=_finite_float, metavar='RAD',
                   help='prescribed tilt about x [rad] (Mx becomes a reaction)')
    p.add_argument('--tilt-y', type=_finite_float, metavar='RAD',
                   help='prescribed tilt about y [rad] (My becomes a reaction)')


def _add_monitor_options(p: argparse.ArgumentParser, **defaults) -> None:
    """One option per monitor parameter (max_iterations is a model option here)."""
    for param in MONITOR_PARAMETERS:
        if param.name == 'max_iterations':
            continue
        default = defaults.get(param.name, param.default)
        kwargs = {'choices': param.choices} if param.choices else {
            'type': {float: _finite_float, int: int, str: str}[param.kind],
            'metavar': param.unit.upper() or param.kind.__name__.upper()}
        names = ['--' + param.name.replace('_', '-')] + (
            ['--speed-rpm'] if param.name == 'shaft_speed_rpm' else [])
        p.add_argument(*names, default=default,
                       help=f'{param.describe()} (default: {_shown(default)})'.replace('%', '%%'),
                       **kwargs)


def _shown(value) -> str:
    return f'{value:g}' if isinstance(value, float) else repr(value)
