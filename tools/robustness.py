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
Seeded robustness sweeps of cold solves over every setting the tool accepts, and warm chains.

Free and prescribed tilt, as a new user would try them (``make bench`` runs 200 cases per
cell, the tests fewer).

Loads per case: Fx U(100, 1500) kN, Fy U(-300, 300) kN, Fz U(-800, 800) kN, and either a free
tilt with |M| <= 400 kN m in a random direction or a prescribed |tilt| <= 4 mrad.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import io
import math
import sys
import time
from typing import Dict, List, Optional, Tuple

import numpy as np

from tdirb_ros.core import BearingConfig, BearingModel, load_config, LoadCase, SolverOptions
from tdirb_ros.core.light import LIGHT_LOAD

SEED = 20261215
# Work bound of one solve in the sweeps, in whole-bearing evaluations: a solve that needs more
# is a failure to report. Machine-free, so that the table is the same on any machine (this
# VM's speed has varied 5x); ten times the worst cold solve wanted (300).
MAX_EVALUATIONS = 3000.0
CELLS: Tuple[Tuple[str, Dict], ...] = (
    ('defaults', {}),
    ('friction 0', {'friction_coefficient': 0.0}),
    ('crown lundberg', {'crown_profile': 'lundberg'}),
    ('crown johns_gohar', {'crown_profile': 'johns_gohar'}),
    ('crown flat', {'crown_profile': 'flat'}),
    ('slices 10', {'slices': 10}),
    ('slices 60', {'slices': 60}),
    ('clearance 10 um', {'raceway_clearance_m': 10e-6}),
    ('clearance 50 um', {'raceway_clearance_m': 50e-6}),
    ('clearance 100 um', {'raceway_clearance_m': 100e-6}),
    ('clearance 200 um', {'raceway_clearance_m': 200e-6}),
    ('preload -50 um', {'raceway_clearance_m': -50e-6}),
    ('arrangement O', {'arrangement': 'O'}),
)
# The shipped TRB-pair preset (O, 1.2 m apart) and the same in X, under the loads above.
PAIR_CELLS: Tuple[Tuple[str, Dict], ...] = (
    ('trb_pair_example (O)', {}),
    ('trb_pair_example, X', {'arrangement': 'X'}),
)
# One tapered row takes prescribed tilts only, and an axial load that presses it (|Fz|).
ONE_ROW_CELLS: Tuple[Tuple[str, Dict], ...] = (
    ('trb (one row, pressed)', {'bearing_type': 'trb'}),
)


# The N305-like CRB preset with its crown and up to 50 um of diametral play, under its own
# scale of loads (crb_cases).
CRB_CELLS: Tuple[Tuple[str, Dict], ...] = tuple(
    (f'crb_n305_example, iso_log, s_d {round(s_d * 1e6)} um',
     {'crown_profile': 'iso_log', 'diametral_clearance_m': s_d}) for s_d in (0.0, 10e-6, 50e-6))


# Light combined loads (light_cases), every DOF free: without play (also on six more seeds:
# their failures hid from the first seed), and with play, where some of them do not converge
# yet (200 cases too: at 50 the 100 um cell showed none of the 12 that 200 show); the TRB pair.
# (name, overrides, preset, seed offsets)
LIGHT_CELLS: Tuple[Tuple[str, Dict, Optional[str], range], ...] = (
    ('light loads 1 N-10 kN', {}, None, range(1)),
    ('light loads 1 N-10 kN, seeds 1-6', {}, None, range(1, 7)),
    ('light loads, clearance 10 um', {'raceway_clearance_m': 10e-6}, None, range(1)),
    ('light loads, clearance 100 um', {'raceway_clearance_m': 100e-6}, None, range(1)),
    ('light loads, clearance 200 um', {'raceway_clearance_m': 200e-6}, None, range(1)),
    ('light loads, trb_pair_example, clearance 50 um', {'raceway_clearance_m': 50e-6},
     'trb_pair_example', range(1)),
)
# Light loads as a stream brings them (light_walk), each solve warm-started from the one
# before as the node and the replay do: without play, and with the play of a worn bearing.
# (name, overrides)
LIGHT_WALK_CELLS: Tuple[Tuple[str, Dict], ...] = (
    ('light walk (warm)', {}),
    ('light walk (warm), clearance 50 um', {'raceway_clearance_m': 50e-6}),
    ('light walk (warm), clearance 100 um', {'raceway_clearance_m': 100e-6}),
)
# The walk stays light: |F| at most this (N), below LIGHT_LOAD with its moments.
LIGHT_WALK_FORCE = 0.8 * LIGHT_LOAD


def light_walk(n: int, seed: int = SEED) -> List[LoadCase]:
    """
    Return ``n`` seeded light loads in a chain, every DOF free: a random walk.

    From F = (3, -1, 1) kN and M = (100, 0) N m, each step adds 200 N per force and 30 N m per
    moment (standard deviations), |F| held to LIGHT_WALK_FORCE and |M| to 1 kN m per component.
    """
    rng = np.random.default_rng(seed + 3)
    loads, cases = np.array([3e3, -1e3, 1e3, 100.0, 0.0]), []
    for _ in range(n):
        loads += rng.normal(size=5) * [200.0, 200.0, 200.0, 30.0, 30.0]
        loads[:3] *= min(1.0, LIGHT_WALK_FORCE / float(np.linalg.norm(loads[:3])))
        loads[3:] = np.clip(loads[3:], -1e3, 1e3)
        cases.append(LoadCase(tuple(float(v) for v in loads)))
    return cases


def light_cases(n: int, seed: int = SEED) -> List[LoadCase]:
    """
    Return ``n`` seeded light cases: |F| log-uniform in [1 N, 10 kN] in a random direction.

    Seven in ten also carry a moment in a random direction of up to 0.3 m times |F|.
    """
    rng = np.random.default_rng(seed + 2)
    cases = []
    for _ in range(n):
        direction = rng.normal(size=3)
        force = 10.0 ** rng.uniform(0.0, 4.0) * direction / np.linalg.norm(direction)
        moment = rng.normal(size=2) * float(np.linalg.norm(force)) * 0.3 * rng.uniform()
        if rng.uniform() < 0.3:
            moment[:] = 0.0
        cases.append(LoadCase(tuple(float(v) for v in (*force, *moment))))
    return cases


def crb_cases(n: int, seed: int = SEED) -> List[LoadCase]:
    """Return ``n`` seeded CRB cases: |F| U(3, 20) kN and |M| U(0, 10) N m, random directions."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        angle, force = rng.uniform(0.0, 2.0 * math.pi), rng.uniform(3e3, 20e3)
        turn, moment = rng.uniform(0.0, 2.0 * math.pi), rng.uniform(0.0, 10.0)
        cases.append(LoadCase.from_components(
            fx=force * math.cos(angle), fy=force * math.sin(angle),
            mx=moment * math.cos(turn), my=moment * math.sin(turn)))
    return cases


def pressed(cases: List[LoadCase],
            alpha_o_deg: float = BearingConfig().outer_raceway_angle_deg) -> List[LoadCase]:
    """
    Return ``cases`` with Fz made what a single tapered row can carry: at least 1.1 Fr tan a_o.

    Each roller hands its load to the cup along the cup angle, so Fz >= Fr tan(alpha_o)
    however the load is shared; 10 % above that keeps a load zone of more than one roller.
    """
    out = []
    for c in cases:
        least = 1.1 * math.hypot(*c.loads[:2]) * math.tan(math.radians(alpha_o_deg))
        out.append(LoadCase(c.loads[:2] + (max(abs(c.loads[2]), least),) + c.loads[3:],
                            c.prescribed))
    return out


def random_cases(n: int, prescribed: bool, seed: int = SEED) -> List[LoadCase]:
    """Return ``n`` seeded load cases (see the module docstring)."""
    rng = np.random.default_rng(seed + int(prescribed))
    cases = []
    for _ in range(n):
        fx, fy, fz = rng.uniform(100e3, 1500e3), rng.uniform(-300e3, 300e3), \
            rng.uniform(-800e3, 800e3)
        angle = rng.uniform(0.0, 2.0 * math.pi)
        if prescribed:
            tilt = rng.uniform(0.0, 4e-3)
            cases.append(LoadCase.from_components(fx=fx, fy=fy, fz=fz,
                                                  tilt_x=tilt * math.cos(angle),
                                                  tilt_y=tilt * math.sin(angle)))
        else:
            moment = rng.uniform(0.0, 400e3)
            cases.append(LoadCase.from_components(fx=fx, fy=fy, fz=fz,
                                                  mx=moment * math.cos(angle),
                                                  my=moment * math.sin(angle)))
    return cases


@dataclass
class CellStats:
    """What one cell of a sweep measured."""

    statuses: List[str] = field(default_factory=list)
    evaluations: List[float] = field(default_factory=list)
    times: List[float] = field(default_factory=list)
    imbalance: List[float] = field(default_factory=list)   # outer-ring check / F_ref

    @property
    def failed(self) -> int:
        """Return how many solves did not converge."""
        return sum(not s.startswith('converged') for s in self.statuses)


def outer_ring_imbalance(model: BearingModel, result) -> float:
    """Return max |outer-ring reaction - load| over F_ref (moments over the pitch radius)."""
    r_c = model.geometry.r_c * 1e-3
    scale = np.array([1.0, 1.0, 1.0, 1.0 / r_c, 1.0 / r_c])
    f_ref = max(float(np.linalg.norm(result.load[:3])),
                float(np.hypot(*result.load[3:])) / r_c, 1e3)
    return float(np.max(np.abs((result.outer_ring_reaction - result.load) * scale))) / f_ref


def sweep(overrides: Dict, cases: List[LoadCase], preset: Optional[str] = None,
          warm: bool = False) -> CellStats:
    """
    Solve every case on a model with ``overrides`` (of ``preset``); return the stats.

    Cold, or with ``warm`` each from the state of the case before (none after a failure: as
    the node does).
    """
    model = BearingModel(load_config(preset, overrides))
    stats = CellStats()
    options = SolverOptions(max_evaluations=MAX_EVALUATIONS)
    state = None
    for case in cases:
        result = model.solve(case, start=state, options=options)
        state = result.state if warm and result.converged else None
        stats.statuses.append(str(result.status))
        stats.evaluations.append(result.evaluations)
        stats.times.append(result.solve_time)
        if result.converged:
            stats.imbalance.append(outer_ring_imbalance(model, result))
    return stats


def table(n: int, out=sys.stderr) -> List[str]:
    """Return the markdown robustness table of every cell, ``n`` cases per cell and tilt mode."""
    lines = ['| setting | tilt | cases | not converged | median / p99 / max evaluations | '
             'median / max time ms | worst outer-ring imbalance / F_ref |',
             '|---|---|---|---|---|---|---|']
    runs = [(name, overrides, prescribed, random_cases(n, prescribed), None)
            for name, overrides in CELLS for prescribed in (False, True)]
    runs += [(name, overrides, prescribed, random_cases(n, prescribed), 'trb_pair_example')
             for name, overrides in PAIR_CELLS for prescribed in (False, True)]
    runs += [(name, overrides, True, pressed(random_cases(n, True)), None)
             for name, overrides in ONE_ROW_CELLS]
    runs += [(name, overrides, False, crb_cases(n), 'crb_n305_example')
             for name, overrides in CRB_CELLS]
    runs += [(name, overrides, False, [case for offset in seeds
                                       for case in light_cases(n, SEED + offset)],
              preset) for name, overrides, preset, seeds in LIGHT_CELLS]
    walks = [name for name, _ in LIGHT_WALK_CELLS]             # (solved warm)
    runs += [(name, overrides, False, light_walk(n), None) for name, overrides in LIGHT_WALK_CELLS]
    for name, overrides, prescribed, cases, preset in runs:
        stats = sweep(overrides, cases, preset=preset, warm=name in walks)
        ev, t = np.array(stats.evaluations), np.array(stats.times) * 1e3
        reasons = sorted({s for s in stats.statuses if not s.startswith('converged')})
        failed = f'{stats.failed}' + (f' ({", ".join(reasons)})' if reasons else '')
        lines.append(f'| {name} | {"prescribed" if prescribed else "free"} | {len(cases)} | '
                     f'{failed} | {np.median(ev):.0f} / {np.percentile(ev, 99):.0f} / '
                     f'{ev.max():.0f} | {np.median(t):.1f} / {t.max():.0f} | '
                     f'{max(stats.imbalance, default=0.0):.1e} |')
        print(lines[-1], file=out, flush=True)
    return lines


def main(argv=None) -> int:
    """Print the robustness table."""
    parser = argparse.ArgumentParser(prog='python -m tools.robustness', description=__doc__)
    parser.add_argument('-n', type=int, default=200, help='cases per cell (default 200)')
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    print('\n'.join(table(args.n, out=io.StringIO())))
    print(f'({time.perf_counter() - t0:.0f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
