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
``make bench``: solver timings on this machine, written to BENCHMARKS.md.

Warm-started sweeps of the paper's case (a) (22 points, Fz 350 -> 650 kN) and case (b)
(16 points, tilt_y 1 -> 4 mrad), repeated; cold solves of the same points; a profile of where
the time goes. Medians and p95 per solve, with the machine and the command.
"""

import argparse
import cProfile
import io
import os
from pathlib import Path
import platform
import pstats
import sys
import time

import numpy as np

from tdirb_ros.atomic import atomic_path
from tdirb_ros.core import BearingModel, LoadCase
from tdirb_ros.core.ring import joint_step

from .machine import cpu_model, StealMeter

REPEATS = 5


def _sweeps():
    a = [LoadCase.from_components(fx=1090e3, fz=fz, tilt_x=0.0, tilt_y=0.0)
         for fz in np.linspace(350e3, 650e3, 22)]
    b = [LoadCase.from_components(fx=1090e3, fz=550e3, tilt_x=0.0, tilt_y=g)
         for g in np.linspace(1e-3, 4e-3, 16)]
    return {'case (a)': a, 'case (b)': b}


def _time(model, cases, warm):
    times, iters, evals, failed = [], [], [], 0
    for _ in range(REPEATS):
        state = None
        for case in cases:
            t0 = time.perf_counter()
            result = model.solve(case, start=state if warm else None)
            times.append(time.perf_counter() - t0)
            evals.append(result.evaluations)
            iters.append(result.iterations)
            failed += not result.converged
            state = result.state if result.converged else None
    t = np.array(times) * 1e3
    return (np.median(t), np.percentile(t, 95), t.max(), np.median(iters), np.median(evals),
            failed, len(times))


def _reference_costs(model):
    """Median wall time [us] of one evaluation of all rollers and of one joint step."""
    result = model.solve(_sweeps()['case (a)'][10])
    delta, w = result.state.delta, result.state.w
    contact = model.contact
    u = contact.u(delta)
    ev = contact.evaluate(contact.rollers, u - w, w)
    free = np.array([True, True, True, False, False])
    args = (model.rollers, ev, np.zeros(5), free, np.ones(5), np.ones(5))
    out = []
    for call in (lambda: contact.evaluate(contact.rollers, u - w, w),
                 lambda: joint_step(*args)):
        samples = []
        for _ in range(200):
            t0 = time.perf_counter()
            for _ in range(10):
                call()
            samples.append((time.perf_counter() - t0) / 10)
        out.append(1e6 * float(np.median(samples)))
    return out


def _profile(model, cases):
    prof = cProfile.Profile()
    prof.enable()
    state = None
    for case in cases:
        state = model.solve(case, start=state).state
    prof.disable()
    out = io.StringIO()
    stats = pstats.Stats(prof, stream=out)
    total = sum(v[2] for v in stats.stats.values())
    rows = sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:6]
    lines = []
    for (file, line, name), (_, ncalls, tottime, _, _) in rows:
        lines.append(f'| `{Path(file).name}:{name}` | {ncalls} | {100 * tottime / total:.0f} % |')
    return lines


# Peak RSS from VmHWM, the child's own address space: ru_maxrss keeps the parent's peak at the
# fork across exec (Linux), so it showed the bench's own memory after writing the long bags.
REPLAY_CHILD = """
import json, re, sys, time
from pathlib import Path
from tdirb_ros.bag_replay import replay
from tdirb_ros.core import BearingModel
s = replay(sys.argv[1], sys.argv[2], BearingModel())
hwm = re.search(r'VmHWM:\\s+(\\d+) kB', Path('/proc/self/status').read_text())
print(json.dumps({'read': s.read, 'solved': s.solved, 'failed': s.failed,
                  'elapsed': s.elapsed, 'maxrss_mb': int(hwm.group(1)) / 1024}))
"""


def _life_section(model):
    """Cost of one life evaluation against a warm solve of the same case (same run)."""
    from tdirb_ros.core.life import LifeModel
    life = LifeModel(model)
    cases = _sweeps()['case (a)']
    state = None
    warm, rated = [], []
    for _ in range(REPEATS):
        for case in cases:
            t0 = time.perf_counter()
            result = model.solve(case, start=state)
            warm.append(time.perf_counter() - t0)
            state = result.state
            t0 = time.perf_counter()
            life.evaluate(result, 12.1)
            rated.append(time.perf_counter() - t0)
    w, r = np.median(warm) * 1e3, np.median(rated) * 1e3
    return ['', '## Life evaluation (ISO/TS 16281 lamina method, per solved state)', '',
            '| case (a) sweep, warm | median ms |', '|---|---|',
            f'| solve | {w:.3f} |', f'| life evaluation of that state | {r:.3f} |', '',
            f'The life costs {100 * r / w:.0f} % of a warm solve in this run (the node and the '
            'replay rate every state).', '']


def _robustness_section(cases_per_cell=200):
    """Cold solves of seeded random cases for every setting, and warm light walks."""
    from .robustness import MAX_EVALUATIONS, table
    steal = StealMeter()
    return ['', f'## Robustness (cold solves and warm chains, {cases_per_cell} seeded cases '
            f'per cell, a bound of {MAX_EVALUATIONS:g} evaluations per solve)', '',
            'Loads: Fx U(100, 1500) kN, Fy U(+-300) kN, Fz U(+-800) kN; free tilt with |M| <= '
            '400 kN m or prescribed |tilt| <= 4 mrad, in a random direction '
            '(`python -m tools.robustness -n N`); the one-row TRB with its tilts prescribed and '
            'Fz >= 1.1 Fr tan(alpha_o), the CRB preset under |F| U(3, 20) kN and |M| <= 10 N m '
            'with every DOF but z free; the light walks are chains of light loads, each solve '
            'warm-started from the one before (none after a failure, as in the node). '
            'Evaluations in whole-bearing equivalents; the '
            'imbalance is the outer-ring check (tolerance 1e-5).', ''] \
        + table(cases_per_cell) + ['', steal.line(), '']


def _replay_section():
    """Replay throughput and peak memory, each replay in a fresh process."""
    import json
    import subprocess
    import tempfile
    from .bagtools import paper_axial_sweep, write_bag
    lines = ['', '## Offline replay (`tdirb replay`, one process per run, mcap)', '',
             '| input | wrenches | solved | failed | time s | wrench messages/s | peak RSS MB |',
             '|---|---|---|---|---|---|---|']
    bundled = Path(__file__).resolve().parents[1] / 'bags' / 'paper_axial_sweep'
    steal = StealMeter()
    with tempfile.TemporaryDirectory() as tmp:
        # Case (a)-type loads at 20 Hz, as many wrenches as misalignments: 1 000, 10 000 and
        # 100 000 wrenches (50 s, 500 s, 5 000 s).
        generated = []
        for wrenches in (1_000, 10_000, 100_000):
            bag = Path(tmp) / f'axial_sweep_{wrenches}'
            write_bag(bag, paper_axial_sweep(seconds_per_step=wrenches / 20.0 / 22))
            generated.append((f'generated {2 * wrenches:,}-message case (a) bag', bag))
        for label, bag in [('bags/paper_axial_sweep (bundled)', bundled)] + generated:
            out = Path(tmp) / f'out_{bag.name}'
            done = subprocess.run([sys.executable, '-c', REPLAY_CHILD, str(bag), str(out)],
                                  capture_output=True, text=True, check=True)
            r = json.loads(done.stdout.strip().splitlines()[-1])
            lines.append(f'| {label} | {r["read"]} | {r["solved"]} | {r["failed"]} | '
                         f'{r["elapsed"]:.1f} | {r["read"] / r["elapsed"]:.0f} | '
                         f'{r["maxrss_mb"]:.0f} |')
            print(lines[-1], file=sys.stderr)
        split = _replay_split(generated[0][1], Path(tmp))
    lines += ['', 'Target (issue 3): >= 500 wrench messages/s for case (a)-type loads; memory '
              'independent of bag length (compare the peak RSS of 1 000 and 100 000 '
              'wrenches). Issue 13 asks >= 5 000 per core.', '', split, '',
              steal.line(), '']
    return lines


def _replay_split(bag: Path, tmp: Path) -> str:
    """
    Where a replayed wrench's time goes: the same bag replayed three times in this process.

    Once as it is, once with every solve replaced by one fixed result (everything but the
    solve), once with its life evaluation fixed too (the bag, messages and diagnostics).
    """
    from tdirb_ros.bag_replay import replay
    from tdirb_ros.core import LoadCase
    from tdirb_ros.core.life import LifeModel
    model = BearingModel()
    e0 = model.evaluations
    full = replay(bag, tmp / 'split_full', model)
    evaluations = (model.evaluations - e0) / full.read
    fixed = model.solve(LoadCase((1090e3, 0.0, 500e3, 0.0, 0.0)))
    stub = BearingModel()
    stub.solve = lambda case, start=None, options=None: fixed
    no_solve = replay(bag, tmp / 'split_no_solve', stub)
    rated = LifeModel(stub).evaluate(fixed, 12.0)
    evaluate = LifeModel.evaluate
    LifeModel.evaluate = lambda self, result, rpm: rated
    try:
        rest = replay(bag, tmp / 'split_rest', stub)
    finally:
        LifeModel.evaluate = evaluate
    per = [r.elapsed / r.read * 1e6 for r in (full, no_solve, rest)]
    solve_us, life_us, rest_us = per[0] - per[1], per[1] - per[2], per[2]
    eval_us, step_us = _reference_costs(model)
    return (f'Where a wrench of the generated 2,000-message bag goes (same bag replayed three '
            f'times in one process: as it is, every solve replaced by one fixed result, and '
            f'its life too): {per[0]:.0f} us per wrench = solve {solve_us:.0f} us '
            f'({evaluations:.2f} evaluations of all rollers per solve; one evaluation '
            f'{eval_us:.0f} us and one joint step {step_us:.0f} us in this run) + life and '
            f'damage {life_us:.0f} us + reading, pairing, statuses, encoding and writing '
            f'{rest_us:.0f} us. 5 000 wrenches/s is 200 us per wrench: the numerics of a solve '
            f'alone (evaluations and joint steps) take about '
            f'{evaluations * (eval_us + step_us):.0f} us.')


def _fleet_section():
    """Many bags: the same four bags (two turbines) with 1 and 2 worker processes."""
    import subprocess
    import tempfile
    from .bagtools import paper_axial_sweep, write_bag
    lines = ['', '## Many bags (`tdirb replay BAG... -o OUTDIR --workers N`, 2 turbines x '
             '2 bags)', '', '| workers | bags | wall s | speed-up over 1 worker |',
             '|---|---|---|---|']
    steal = StealMeter()
    with tempfile.TemporaryDirectory() as tmp:
        walls, bag_sets = {}, {}
        # 2 x 2 bags of 1 000 and of 10 000 wrenches (as many misalignments), case (a)-type.
        for wrenches in (1_000, 10_000):
            samples = paper_axial_sweep(seconds_per_step=2 * wrenches / 20.0 / 22)
            bags = bag_sets[wrenches] = [Path(tmp) / str(wrenches) / f'wt0{t}' / f'wt0{t}_part{k}'
                                         for t in (1, 2) for k in (1, 2)]
            for k, bag in enumerate(bags):
                half = len(samples) // 2
                write_bag(bag, samples[:half] if k % 2 == 0 else samples[half:])
            for workers in (1, 2):
                t0 = time.perf_counter()
                subprocess.run([sys.executable, '-m', 'tdirb_ros.cli', 'replay',
                                *map(str, bags), '-o', str(Path(tmp) / f'out{wrenches}_{workers}'),
                                '--workers', str(workers)],
                               capture_output=True, text=True, check=True)
                walls[wrenches, workers] = time.perf_counter() - t0
                lines.append(f'| {workers} | {len(bags)} x {wrenches:,} wrenches | '
                             f'{walls[wrenches, workers]:.1f} | '
                             f'{walls[wrenches, 1] / walls[wrenches, workers]:.2f} |')
                print(lines[-1], file=sys.stderr)
        small = bag_sets[1_000]
        dask = _dask_wall(small, Path(tmp) / 'out_dask')
        if dask is not None:
            lines.append(f'| Dask LocalCluster, 2 workers | {len(small)} x 1,000 wrenches | '
                         f'{dask:.1f} | {walls[1_000, 1] / dask:.2f} |')
    lines += ['', 'Goal (issue 13): >= 1.8x with 2 workers on this 2-core machine. Each run is '
              'one CLI process (start-up and worker spawn included: a fixed cost that weighs '
              'less on longer bags).']
    if dask is not None:
        per_bag = (dask - walls[1_000, 2]) / len(small)
        lines.append('On a Dask cluster (LocalCluster on 127.0.0.1, started before and not '
                     f'timed, as an existing cluster would be): {per_bag:+.2f} s per bag '
                     'against 2 local worker processes.')
    lines += ['', steal.line(), '']
    return lines


def _dask_wall(bags, out):
    """Wall time of the CLI run of ``bags`` on a 2-worker LocalCluster, or None without Dask."""
    import subprocess
    try:
        import distributed
    except ImportError:
        return None
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host='127.0.0.1', dashboard_address=None) as cluster:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, '-m', 'tdirb_ros.cli', 'replay', *map(str, bags),
                        '-o', str(out), '--scheduler', cluster.scheduler_address],
                       capture_output=True, text=True, check=True)
        return time.perf_counter() - t0


# The hand-written part of BENCHMARKS.md: what was measured across runs and sessions. A run
# rewrites everything above it and keeps it as it is.
HISTORY_HEADING = '## Speed history'


def _kept_history(path: Path) -> str:
    try:
        text = path.read_text()
    except OSError:
        return ''
    at = text.find('\n' + HISTORY_HEADING)
    return text[at:] if at >= 0 else ''


def _held_dispatch() -> str:
    """Return the numpy and OpenBLAS kernels the environment holds (machine.hold_cpu_dispatch)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__
    except ImportError:                     # (numpy 1.x keeps it in numpy.core)
        __cpu_features__ = {}
    best = [f for f in ('X86_V4', 'X86_V3', 'X86_V2') if __cpu_features__.get(f)]
    return (f'numpy {best[0] if best else platform.machine()} (NPY_DISABLE_CPU_FEATURES='
            f'{os.environ.get("NPY_DISABLE_CPU_FEATURES", "")!r}), OpenBLAS '
            f'{os.environ.get("OPENBLAS_CORETYPE", "auto")}')


def main(argv=None) -> int:
    """Run the benchmarks and write the report."""
    parser = argparse.ArgumentParser(prog='python -m tools.bench', description=__doc__)
    parser.add_argument('--output', type=Path, default=Path('BENCHMARKS.md'))
    args = parser.parse_args(argv)
    steal = StealMeter()
    model = BearingModel()
    model.solve(_sweeps()['case (a)'][0])      # warm up imports and caches
    eval_us, step_us = _reference_costs(model)
    lines = [
        '# Benchmarks',
        '',
        'Written by `make bench` (`python -m tools.bench --output BENCHMARKS.md`); every '
        'figure below was measured by that command on the machine named here. Times are per '
        'solve, wall clock, one process.',
        '',
        f'- machine: {cpu_model()}, {os.cpu_count()} cores, {platform.system()} '
        f'{platform.release()}',
        f'- Python {platform.python_version()}, numpy {np.__version__}; CPU dispatch held at '
        f'{_held_dispatch()}',
        f'- date: {time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}',
        f'- repeats: {REPEATS} passes over each sweep',
        f'- speed of this machine during the run: one evaluation of all 80 rollers '
        f'{eval_us:.0f} us, one joint Newton step {step_us:.0f} us (this VM is noisy: the same '
        'evaluation has measured 49-333 us in different runs; compare these, and '
        'the machine-free evaluation counts below, before comparing times)',
        '',
        '## Solver (paper bearing, Z = 40 x 2 rows, 30 slices)',
        '',
        '| sweep | start | median ms | p95 ms | max ms | median outer iterations | '
        'median evaluations | not converged | solves |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    for name, cases in _sweeps().items():
        for warm in (True, False):
            med, p95, worst, its, evals, failed, n = _time(model, cases, warm)
            lines.append(f'| {name} | {"warm" if warm else "cold"} | {med:.2f} | {p95:.2f} | '
                         f'{worst:.1f} | {its:.0f} | {evals:.1f} | {failed} | {n} |')
            print(lines[-1], file=sys.stderr)
    lines += [
        '',
        'Targets (issue 2): warm median <= 1 ms (case a), <= 3 ms (case b); cold <= 20 ms. '
        '"Evaluations" counts evaluations of the roller contacts in whole-bearing '
        'equivalents (a line search on 3 rollers counts 3/80).',
        '',
        steal.line(),
        '',
        '## Where the time goes (warm case (b) sweep, cProfile, share of total own time)',
        '',
        '| function | calls | own time |',
        '|---|---|---|',
    ]
    lines += _profile(BearingModel(), _sweeps()['case (b)'])
    lines += [
        '',
        'One iteration of the warm (fast) path is one evaluation of all 80 rollers '
        '(`approaches`, `contact_law`, `assemble` in contact.py: three batched matmuls and the '
        'power laws on 80 x 61 contacts) and one joint step (`joint_step`: a batched adjugate '
        '3x3 inverse and the condensed 5x5 solve); `fast_newton` is the bookkeeping around '
        'them. A typical warm solve is 2-4 such iterations plus `build_result`. Solves the '
        'fast path cannot finish fall back to the nested Newton (`equilibrate` in rollers.py, '
        'line searches on single '
        'rollers); in the case (b) sweep those are the 0.2 mrad steps across which rollers '
        'leave or enter contact.',
        '',
    ]
    lines += _life_section(model)
    lines += _robustness_section()
    lines += _replay_section()
    lines += _fleet_section()
    from .bench_node import node_section
    lines += node_section()
    text = '\n'.join(lines) + _kept_history(args.output)
    with atomic_path(args.output) as tmp:
        tmp.write_text(text)
    print(f'wrote {args.output}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
