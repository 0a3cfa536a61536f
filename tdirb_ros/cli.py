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

"""
Command line: ``tdirb solve`` (one case) and ``tdirb batch`` (a CSV of cases), SI throughout.

Exit codes: 0 every case converged, 1 some case did not converge, 2 bad input (one line on
stderr naming what and where).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import signal
import sys
from typing import Optional, Sequence

from .arguments import build_parser, EXIT_BAD_INPUT, EXIT_NOT_CONVERGED, EXIT_OK
from .atomic import atomic_path
from .bag_replay import replay, ReplayError, terminal_progress
from .core import (BearingModel, ConfigError, InputError, load_config, LoadCase,
                   parse_overrides, SolveResult, SolverOptions)
from .core.life import LifeModel
from .damage import (life_summary_files, load_state, save_state, StateFileError,
                     write_life_summary)
from .report import format_life, format_table, format_turbine
from .settings import BY_NAME, monitor_settings, MonitorSettings
from .tables import (duty_cycle, DUTY_SHARES, LIFE_COLUMNS, life_row, parquet_module,
                     read_cases, RowTable, SUMMARY_COLUMNS, summary_row, TABLE_SUFFIXES,
                     TableError, write_duty)


class UsageError(Exception):
    """Bad input for the CLI: reported as one line, exit code 2."""


def _monitor_settings(args) -> MonitorSettings:
    try:
        return monitor_settings(vars(args))
    except ValueError as err:
        raise UsageError(str(err)) from err


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the ``tdirb`` command line; return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:           # argparse already printed one line of usage error
        return EXIT_OK if stop.code == 0 else EXIT_BAD_INPUT
    signal.signal(signal.SIGTERM, _interrupt)     # a stop is a stop: temporaries are removed
    if hasattr(signal, 'SIGHUP'):
        signal.signal(signal.SIGHUP, _interrupt)
    try:
        if args.command == 'play':
            return _run_play(args)
        if args.command == 'summary':
            return _run_summary(args)
        if getattr(args, 'slices', False) and not args.json:
            raise UsageError('--slices adds slice loads to the JSON: use it with --json')
        model = _model(args)
        if args.command == 'solve':
            return _run_solve(model, args)
        if args.command == 'replay':
            return _run_replay(model, args)
        if args.command == 'plot':
            return _run_plot(model, args)
        if args.command == 'duty':
            return _run_duty(model, args)
        return _run_batch(model, args)
    except (UsageError, ConfigError, InputError, ReplayError, TableError) as err:
        print(f'tdirb {args.command}: error: {err}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:        # unreadable input, unwritable output: name the file
        where = f'{err.filename}: ' if err.filename else ''
        print(f'tdirb {args.command}: error: {where}{err.strerror or err}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f'tdirb {args.command}: interrupted', file=sys.stderr)
        return 130


def _interrupt(signum, frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _check_iterations(args) -> None:
    """One rule for --max-iterations everywhere: the node parameter's range."""
    problem = BY_NAME['max_iterations'].problem(args.max_iterations)
    if problem:
        raise UsageError(problem.replace('max_iterations', '--max-iterations'))


def _model(args) -> BearingModel:
    return BearingModel(load_config(args.config, parse_overrides(args.set)))


# --------------------------------------------------------------------------- solve
def _solve_args(model: BearingModel, args) -> SolveResult:
    case = LoadCase.from_components(args.fx, args.fy, args.fz, args.mx, args.my, x=args.x,
                                    y=args.y, z=args.z, tilt_x=args.tilt_x, tilt_y=args.tilt_y)
    return model.solve(case, options=_solver_options(args))


def _solver_options(args) -> SolverOptions:
    if not args.max_solve_time > 0.0:
        raise UsageError(f'--max-solve-time must be positive, not {args.max_solve_time:g}')
    if not args.max_solve_evaluations >= 0.0:
        raise UsageError('--max-solve-evaluations must be 0 (none) or more, not '
                         f'{args.max_solve_evaluations:g}')
    _check_iterations(args)
    return SolverOptions.budgeted(args.max_iterations, args.max_solve_time,
                                  args.max_solve_evaluations)


def _run_solve(model: BearingModel, args) -> int:
    result = _solve_args(model, args)
    life = LifeModel(model).evaluate(result, args.speed_rpm) if args.life else None
    if args.json:
        out = result.to_dict(slices=args.slices)
        if life is not None:
            out['life'] = life.to_dict()
        json.dump(out, sys.stdout, allow_nan=False)
        sys.stdout.write('\n')
    else:
        sys.stdout.write(format_table(result))
        if life is not None:
            sys.stdout.write(format_life(life))
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


# --------------------------------------------------------------------------- replay, play, plot
def _run_replay(model: BearingModel, args) -> int:
    if len(args.input) > 1 or args.workers is not None or args.scheduler is not None:
        return _run_fleet(model, args)
    if args.tables:
        raise UsageError('--tables is for several bags; for one bag use --table FILE.csv')
    args.input = args.input[0]
    settings = _monitor_settings(args)
    progress = None
    if sys.stderr.isatty():
        try:
            from rosbags.rosbag2 import Reader
            with Reader(args.input) as reader:
                total = sum(c.msgcount for c in reader.connections
                            if c.topic == args.wrench_topic)
            progress = terminal_progress(total)
        except Exception:          # the replay itself reports an unreadable bag
            progress = None
    state = None
    if args.damage_state is not None:
        try:
            state, _ = load_state(args.damage_state, model, settings)
        except StateFileError as err:
            raise UsageError(str(err)) from err
        if not args.damage_state.exists():
            raise UsageError(f'damage state {args.damage_state} does not exist')
    life_files = life_summary_files(args.output)
    for path in life_files + ([args.damage_state_out] if args.damage_state_out else []):
        if path.exists() and not args.overwrite and path != args.damage_state:
            raise UsageError(f'{path} exists (use --overwrite to replace it)')
    summary = replay(args.input, args.output, model, settings, wrench_topic=args.wrench_topic,
                     misalignment_topic=args.misalignment_topic, namespace=args.namespace,
                     storage=args.storage, overwrite=args.overwrite, partial=args.partial,
                     progress=progress, speed_topic=args.speed_topic, damage_state=state,
                     life_period_s=args.life_period, table=args.table)
    if progress:
        sys.stderr.write('\n')
    life = summary.life
    write_life_summary(life_files, life, summary.record(args.input))
    if args.damage_state_out is not None:
        save_state(args.damage_state_out, life.state)
    print(f'tdirb replay: {summary.line()} -> {args.output}; damage {life.state.damage:.4g} '
          f'over {life.state.revolutions:.0f} revolutions (summary {life_files[0].name})',
          file=sys.stderr)
    return EXIT_OK if summary.failed == 0 else EXIT_NOT_CONVERGED


def _run_fleet(model: BearingModel, args) -> int:
    from .fleet import plan, replay_fleet, replay_on_cluster
    for option in ('damage_state', 'damage_state_out', 'table'):
        if getattr(args, option) is not None:
            flag = '--' + option.replace('_', '-')
            raise UsageError(f'{flag} is for one bag; with several bags each output gets '
                             'its damage state and (with --tables) its table beside it')
    if args.partial:
        raise UsageError('--partial is for one bag')
    if args.scheduler is not None and args.workers is not None:
        raise UsageError('--workers is for local processes; with --scheduler the cluster '
                         'has its own workers')
    workers = (os.cpu_count() or 1) if args.workers is None else args.workers
    if workers < 1:
        raise UsageError(f'--workers must be at least 1, not {workers}')
    missing = [str(bag) for bag in args.input if not bag.exists()]
    if missing:
        raise UsageError(f'input bag {missing[0]} does not exist')
    if args.output.exists() and not args.output.is_dir():
        raise UsageError(f'-o {args.output} is a file; with several bags it is a directory')
    args.output.mkdir(parents=True, exist_ok=True)
    settings = _monitor_settings(args)
    options = {'wrench_topic': args.wrench_topic, 'misalignment_topic': args.misalignment_topic,
               'namespace': args.namespace, 'storage': args.storage,
               'speed_topic': args.speed_topic, 'life_period_s': args.life_period}

    groups = plan([bag.resolve() for bag in args.input], args.output.resolve())
    bar = terminal_progress(sum(map(len, groups)), unit='bags', every=1)
    finished = []
    if bar:
        bar(0)

    def show(report):
        # One bar for the whole run (on a terminal), each bag's line printed above it.
        print(('\r\x1b[K' if bar else '') + f'tdirb replay: {report.outcome} {report.bag}: '
              f'{report.text}', file=sys.stderr)
        finished.append(report)
        if bar:
            bar(len(finished))
    common = {'overwrite': args.overwrite, 'tables': args.tables, 'options': options,
              'report': show}
    if args.scheduler is not None:
        reports = replay_on_cluster(groups, model, settings, scheduler=args.scheduler,
                                    **common)
    else:
        reports = replay_fleet(groups, model, settings, workers=workers, **common)
    if bar:
        print(file=sys.stderr)
    counts = {k: sum(r.outcome == k for r in reports) for k in ('done', 'skipped', 'failed')}
    print(f'tdirb replay: {len(reports)} bags: {counts["done"]} done, {counts["skipped"]} '
          f'skipped (complete), {counts["failed"]} failed -> {args.output}', file=sys.stderr)
    if counts['failed']:
        return EXIT_BAD_INPUT
    return EXIT_NOT_CONVERGED if any(r.wrenches_failed for r in reports) else EXIT_OK


def _run_summary(args) -> int:
    from .fleet import summarize, SUMMARY_NAME, write_summary
    if not args.outdir.is_dir():
        raise UsageError(f'{args.outdir} is not a directory')
    target = args.output or args.outdir / SUMMARY_NAME
    if args.output is not None and target.exists() and not args.overwrite:
        raise UsageError(f'{target} exists (use --overwrite to replace it)')
    rows = summarize(args.outdir)
    if not rows:
        raise UsageError(f'{args.outdir}: no <bag>_life.json of tdirb replay here')
    for row in rows:
        if row['scope'] == 'turbine':
            print(format_turbine(row))
    write_summary(target, rows)
    print(f'tdirb summary: {sum(r["scope"] == "bag" for r in rows)} bags -> {target}',
          file=sys.stderr)
    return EXIT_OK


def _run_play(args) -> int:
    from .play import play                 # rclpy is imported only for this command
    try:
        play(args.bag, args.topics, rate=args.rate, loop=args.loop,
             wait_for_subscribers=args.wait_for_subscribers,
             log=lambda text: print(text, file=sys.stderr))
    except (ValueError, OSError) as err:
        raise UsageError(str(err)) from err
    return EXIT_OK


def _run_plot(model: BearingModel, args) -> int:
    from .plots import plot_bag, plot_solve    # matplotlib only for this command
    if args.bag is not None:
        try:
            paths = plot_bag(args.bag, args.output_dir, args.namespace)
        except (ValueError, OSError) as err:
            raise UsageError(str(err)) from err
        converged = True
    else:
        result = _solve_args(model, args)
        paths = plot_solve(result, args.output_dir, title=_case_title(args),
                           bearing=model.config.name)
        converged = result.converged
    for path in paths:
        print(f'wrote {path}')
    return EXIT_OK if converged else EXIT_NOT_CONVERGED


def _case_title(args) -> str:
    given = (('x', args.x, 'mm'), ('y', args.y, 'mm'), ('z', args.z, 'mm'),
             ('tilt_x', args.tilt_x, 'mrad'), ('tilt_y', args.tilt_y, 'mrad'))
    held = ', '.join(f'{n} {v * 1e3:g} {unit}' for n, v, unit in given if v is not None)
    return (f'Fx {args.fx / 1e3:g} kN, Fy {args.fy / 1e3:g} kN, Fz {args.fz / 1e3:g} kN'
            + (f', {held} prescribed' if held else ''))


# --------------------------------------------------------------------------- batch
def _progress(done: int, stream=sys.stderr) -> None:
    stream.write(f'\rtdirb batch: {done} cases solved')
    stream.flush()


def _run_batch(model: BearingModel, args) -> int:
    suffix = args.output.suffix.lower()
    if suffix not in TABLE_SUFFIXES + ('.jsonl',):
        raise UsageError(f'output must end in .csv, .parquet or .jsonl, not '
                         f'{args.output.name!r}')
    if suffix == '.parquet':
        parquet_module()                  # refused before any solve when pyarrow is missing
    directory = args.output.parent if str(args.output.parent) else Path('.')
    if not directory.is_dir():
        raise UsageError(f'output directory {directory} does not exist')
    if not os.access(directory, os.W_OK):
        raise UsageError(f'output directory {directory} is not writable')
    if args.output.is_dir():
        raise UsageError(f'output {args.output} is a directory: name a .csv, .parquet or '
                         '.jsonl file')
    if args.output.exists() and args.cases.exists() and args.output.samefile(args.cases):
        raise UsageError(f'output {args.output} is the input: choose another output')
    if args.output.exists() and not args.overwrite:
        raise UsageError(f'output {args.output} exists (use --overwrite to replace it)')
    show_progress = sys.stderr.isatty()
    n_bad_input = n_not_converged = n_cases = 0
    life_model = LifeModel(model) if args.life else None
    columns = SUMMARY_COLUMNS[:-1] + (LIFE_COLUMNS if args.life else ()) + ('error',)
    with atomic_path(args.output) as tmp:
        table = RowTable(tmp, suffix, columns) if suffix in TABLE_SUFFIXES else None
        out = open(tmp, 'w', newline='') if table is None else None
        state = None
        options = _solver_options(args)
        for item in read_cases(args.cases, args.keep_going):
            n_cases += 1
            result = None
            if item.error is None:
                result = model.solve(item.case, start=state, options=options)
                # Warm-start the next case only from an equilibrium (a failure resets it).
                state = result.state if result.converged else None
                n_not_converged += not result.converged
            else:
                n_bad_input += 1
                state = None
            life = life_model.evaluate(result, args.speed_rpm) \
                if life_model is not None and result is not None else None
            if table is not None:
                row = summary_row(item.index, item.stamp, result, item.error or '')
                if life is not None:
                    row.update(life_row(life))
                table.write(row)
            else:
                record = {'case': item.index, 'line': item.line, 'stamp': item.stamp}
                if result is None:
                    record.update(converged=False, status='input_error', error=item.error)
                else:
                    record.update(result.to_dict())
                if life is not None:
                    record['life'] = life.to_dict()
                out.write(json.dumps(record, allow_nan=False) + '\n')
            if show_progress:
                _progress(n_cases)
        if show_progress:
            sys.stderr.write('\n')
        if table is not None:
            table.close()
        else:
            out.flush()
            os.fsync(out.fileno())
            out.close()
    print(f'tdirb batch: {n_cases} cases, {n_cases - n_bad_input - n_not_converged} converged, '
          f'{n_not_converged} not converged, {n_bad_input} bad input -> {args.output}',
          file=sys.stderr)
    if n_bad_input:
        return EXIT_BAD_INPUT
    return EXIT_NOT_CONVERGED if n_not_converged else EXIT_OK


# --------------------------------------------------------------------------- duty
def _run_duty(model: BearingModel, args) -> int:
    duty = duty_cycle(model, read_cases(args.cases, keep_going=False, extra=DUTY_SHARES),
                      args.speed_rpm, _solver_options(args))
    records = []
    for r in duty['cases']:
        life, result = r['life'], r['result']
        records.append({'case': r['item'].index, 'stamp': r['item'].stamp or '',
                        'converged': result.converged, 'status': str(result.status),
                        'share_of_revolutions': r['share'], 'rpm': r['rpm'],
                        'L10r_Mrev': life.L10r_Mrev, 'L10r_no_edge_Mrev': life.L10r_no_edge_Mrev,
                        'S0': life.S0, 'p_max_pa': life.p_max_pa,
                        'damage_share': r['damage_share']})
    total = {'standard': 'ISO/TS 16281:2008', 'C_r_N': duty['C_r_N'],
             'C_r_source': duty['C_r_source'], 'L10r_Mrev': duty['L10r_Mrev'],
             'L10rh_h': duty['L10rh_h'], 'mean_rpm': duty['mean_rpm']}
    print(f'{"case":>5} {"share %":>8} {"L10r Mrev":>11} {"S0":>7} {"p_max MPa":>10} '
          f'{"damage %":>9}  status')
    for rec in records:
        print(f'{rec["case"]:5d} {100 * rec["share_of_revolutions"]:8.2f} '
              f'{rec["L10r_Mrev"]:11.4g} {rec["S0"]:7.3g} {rec["p_max_pa"] / 1e6:10.0f} '
              f'{100 * rec["damage_share"]:9.2f}  {rec["status"]}')
    hours = 'n/a (give hours or time shares)' if total['L10rh_h'] is None \
        else f'{total["L10rh_h"]:.4g} h'
    print(f'duty cycle (Miner): L10r {total["L10r_Mrev"]:.4g} Mrev, L10rh {hours}; '
          f'C_r {total["C_r_N"] / 1e6:.3f} MN ({total["C_r_source"]})')
    if args.output is not None:
        write_duty(args.output, records, total, args.overwrite)
    return EXIT_OK if all(r['converged'] for r in records) else EXIT_NOT_CONVERGED


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
