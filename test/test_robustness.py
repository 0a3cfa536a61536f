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

"""Every solve converges or says why, within a bound: seeded sweeps, light loads, chains."""

import copy
import math
import warnings

from conftest import RUNAWAY_S
import numpy as np
import pytest

from tdirb_ros.core import BearingConfig, BearingModel, load_config, LoadCase, SolverOptions, \
    SolveStatus
from tdirb_ros.core import folds, light, newton, ring, solver
from tdirb_ros.core.attempts import AttemptLog, Bounds, in_steps
from tdirb_ros.core.units import LOAD_TO_INTERNAL
from tools.robustness import CELLS, light_cases, light_walk, ONE_ROW_CELLS, \
    outer_ring_imbalance, PAIR_CELLS, pressed, random_cases, SEED, sweep

CASES_PER_CELL = 12
# The worst cold solve of a sweep, in whole-bearing evaluations (machine-free), for every cell,
# play included (the bench's 200-case cells: at most 297).
MAX_EVALUATIONS = 300


@pytest.fixture
def earlier_strategies(monkeypatch):
    """
    Without the rigid stop (frictionless light loads with play) and the friction raise's detour.

    The tests of the later strategies were measured on cases that reached them before those
    two came first, and each takes some of those cases elsewhere; switched off here, the
    cases reach their strategy as before (it runs where the two fail).
    """
    monkeypatch.setattr(solver, 'from_rigid_stop', lambda *args: None)
    monkeypatch.setattr(light, 'DETOUR_SHARE', 0.0)


@pytest.mark.parametrize('prescribed', [False, True], ids=['free', 'prescribed'])
@pytest.mark.parametrize('name, overrides', CELLS, ids=[name for name, _ in CELLS])
def test_seeded_sweep_converges_balanced_and_bounded(name, overrides, prescribed):
    _check_sweep(overrides, random_cases(CASES_PER_CELL, prescribed))


@pytest.mark.parametrize('prescribed', [False, True], ids=['free', 'prescribed'])
@pytest.mark.parametrize('name, overrides', PAIR_CELLS, ids=[n for n, _ in PAIR_CELLS])
def test_seeded_sweep_of_the_trb_pair_preset(name, overrides, prescribed):
    _check_sweep(overrides, random_cases(CASES_PER_CELL, prescribed), 'trb_pair_example')


@pytest.mark.parametrize('name, overrides', ONE_ROW_CELLS, ids=[n for n, _ in ONE_ROW_CELLS])
def test_seeded_sweep_of_one_tapered_row(name, overrides):
    _check_sweep(overrides, pressed(random_cases(CASES_PER_CELL, True)))


def test_seeded_light_combined_loads_without_play():
    # 1 N - 10 kN in random directions with moments: from cold these took up to 1 350
    # evaluations (3 of 40 over the 2 s bound); solved at 10 kN and lowered, at most 192.
    _check_sweep({}, light_cases(2 * CASES_PER_CELL))


def test_a_lowering_step_the_fast_path_cannot_take_flows_there():
    # 5.8 kN along y, 5.3 kN along z and a moment: four of the lowering's fast steps failed,
    # and each rough nested run after them fell to ~2e-2 in two iterations and stalled there
    # (150-300 evaluations each) before the halved step converged: 1 331 in all (1 732 with
    # the rough runs' ten iterations). With the pseudo-transient flow before the rough run,
    # 134; twice that is allowed.
    model = BearingModel()
    r = model.solve(light_cases(200, SEED + 5)[39], options=SolverOptions(max_time_s=RUNAWAY_S))
    assert r.converged, r.status
    assert r.evaluations <= 2 * 134
    assert outer_ring_imbalance(model, r) <= 1e-5


@pytest.mark.parametrize('play', [0.0, 10e-6], ids=['no play', '10 um'])
def test_a_warm_walk_of_light_loads_converges_balanced_and_bounded(play):
    # A stream of light loads, each solve warm-started from the one before (measured: at
    # most 41 evaluations without play, 126 at 10 um, the first, cold, solve among them).
    _check_sweep({'raceway_clearance_m': play}, light_walk(2 * CASES_PER_CELL), warm=True)


def test_a_warm_light_load_with_play_is_carried_from_the_case_before(monkeypatch):
    # At 50 um the light walk's ring is mostly held tilted across its play, a state that
    # moves steeply with the load: the fast path's jump from the case before misses it.
    # Carried in steps, the 23 warm solves took at most 241 evaluations and 1 505 in all;
    # without that, the cold strategies took 5 621 (measured).
    overrides, cases = {'raceway_clearance_m': 50e-6}, light_walk(2 * CASES_PER_CELL)
    carried = sweep(overrides, cases, warm=True)
    assert carried.failed == 0, carried.statuses
    assert max(carried.imbalance) <= 1e-5
    assert max(carried.evaluations[1:]) <= MAX_EVALUATIONS
    monkeypatch.setattr(solver, 'carried_warm', lambda *args: None)
    cold = sweep(overrides, cases, warm=True)
    # Within twice the measured work, and under half of the work without the carry (0.27).
    assert sum(carried.evaluations[1:]) <= 2 * 1505
    assert sum(carried.evaluations[1:]) < 0.5 * sum(cold.evaluations[1:])


def _check_sweep(overrides, cases, preset=None, warm=False):
    stats = sweep(overrides, cases, preset=preset, warm=warm)
    assert stats.failed == 0, stats.statuses
    # The outer-ring check (C5) holds on every solve: 1e-5 of F_ref.
    assert max(stats.imbalance) <= 1e-5
    assert max(stats.evaluations) <= MAX_EVALUATIONS


LIGHT = [{'fz': 1e3}, {'fx': 1e3}, {'fy': 1e3}, {'my': 1e3}, {'fz': 1.0}, {'fx': 1.0},
         {'fx': 10.0, 'fz': 5.0}, {'mx': 1.0}, {'fx': 1e3, 'tilt_x': 0.0, 'tilt_y': 0.0}]


@pytest.mark.parametrize('loads', LIGHT, ids=[str(kw) for kw in LIGHT])
def test_light_loads_converge_in_milliseconds_of_work(paper_model, loads):
    # Under the paper's friction law alone these ran into any time bound (1-8 thousand
    # evaluations); the light-load friction mobilisation gives every roller an equilibrium.
    r = paper_model.solve(LoadCase.from_components(**loads), options=SolverOptions(
        max_time_s=RUNAWAY_S))
    assert r.converged, r.status
    assert r.evaluations <= 150
    assert outer_ring_imbalance(paper_model, r) <= 1e-5


FLOATING_ROLLERS_N = 0.1
LIGHT_WITH_PLAY = [{'fz': 1e3}, {'fx': 1e3}, {'fy': 1e3}, {'my': 1e3}, {'fz': 1.0}, {'fx': 1.0}]


@pytest.mark.parametrize('play', [100e-6, 200e-6], ids=['100um', '200um'])
@pytest.mark.parametrize('loads', LIGHT_WITH_PLAY, ids=[str(kw) for kw in LIGHT_WITH_PLAY])
def test_light_loads_with_play_converge_from_a_heavier_load(loads, play):
    # From cold these ran into the time bound (1-2 thousand evaluations); the ring floats in
    # its play on a few barely touching rollers. Solved without friction first and the
    # friction raised, or at 10 kN first and the load lowered.
    model = BearingModel(BearingConfig().with_overrides({'raceway_clearance_m': play}))
    r = model.solve(LoadCase.from_components(**loads),
                    options=SolverOptions(max_time_s=RUNAWAY_S))
    assert r.converged, r.status
    # (7-44 measured, My = 1 kN m 90 and 104; before the rigid stop up to 774, where the raise
    # ended short at a fold and the lowering finished it: near folds the path follows the last
    # digits of the arithmetic.)
    assert r.evaluations <= 1000
    # The rollers floating in the play hand their vanishing regularisation k_reg w (1e-3 N/mm
    # times their rest-pose motion) to the inner ring only: measured 0.036 N at 100 um and
    # 0.072 N at 200 um, up to 7e-5 of F_ref = 1 kN; 0.1 N is allowed beside 1e-5 F_ref.
    f_ref = 1e3
    assert outer_ring_imbalance(model, r) <= 1e-5 + FLOATING_ROLLERS_N / f_ref


# Seeded combined light loads (light_cases(50)) at 100 um of play whose lowering ends at a
# fold of its friction-held branch: all three ended at the 2 s bound before the friction was
# raised from a frictionless solve (now raised first: 108, 250 and 94 evaluations; without
# the raise max_iterations, max_iterations and 2 620).
FOLDED_LIGHT_CASES = (18, 27, 24)


@pytest.mark.usefixtures('earlier_strategies')
def test_light_loads_with_play_past_a_fold_solved_by_raising_the_friction():
    # Twice the most measured while the lowering's failed steps came first (748).
    _check_light_cases_with_play(FOLDED_LIGHT_CASES, max_evaluations=1700)


# Two of those whose friction raise itself folds back short of the full friction: they
# converge only along the curve past the fold (folds.past_folds; 727 and 419 evaluations;
# `frictionless` without it, 1 263 and 927).
PAST_A_FOLD_CASES = (48, 5)


@pytest.mark.usefixtures('earlier_strategies')
def test_light_loads_with_play_whose_friction_raise_folds_go_past_the_fold():
    _check_light_cases_with_play(PAST_A_FOLD_CASES, max_evaluations=2 * 1700)


# Two light loads at 100 um of play whose continuation past the folds shrank its arc to
# nothing short of the full friction (a kink of the curve: a roller entering or leaving
# contact), then `frictionless` (1 811 and 1 539 evaluations). Jumping ahead by the fast path
# there, 1 659 and 1 315 (bound: 1.2 times the most: these run close to the solve's own
# 3 000).
KINKED_CURVE_CASES = (113, 168)


@pytest.mark.usefixtures('earlier_strategies')
def test_a_continuation_stuck_at_a_kink_of_its_curve_jumps_past_it():
    _check_light_cases_with_play(KINKED_CURVE_CASES, max_evaluations=2000)


# A light load at 100 um of play (seed SEED + 1) whose raise's corrector crosses the full
# friction. A point past the end was once kept: the curve headed back and the fast path at the
# end was tried from it unchanged (until the bound); this one ends `frictionless` that way
# (1 797 evaluations). Finished at the end from between the two points: 541.
CROSSING_CORRECTOR_CASE = (SEED + 1, 13)


@pytest.mark.usefixtures('earlier_strategies')
def test_a_corrector_that_crosses_the_end_of_the_raise_finishes_there():
    seed, index = CROSSING_CORRECTOR_CASE
    _check_light_cases_with_play((index,), max_evaluations=2 * 541, seed=seed)


@pytest.mark.usefixtures('earlier_strategies')
def test_a_continuation_that_ends_near_the_full_friction_gets_a_brief_nested_newton():
    # A combined light load at 200 um of play whose continuation gets within 1e-2 decades of
    # the full friction, the fast path failing from every point: a nested Newton of at most
    # 20 iterations there converges (stalled below the stall tolerance, 1 165 evaluations;
    # `frictionless` without it, 1 053).
    _check_light_cases_with_play((5,), max_evaluations=2 * 1165, config=BearingConfig()
                                 .with_overrides({'raceway_clearance_m': 200e-6}))


@pytest.mark.usefixtures('earlier_strategies')
def test_a_raise_whose_first_step_fails_is_begun_again_by_the_nested_newton():
    # An 18 N combined load at 10 um of play: the fast path from the frictionless state,
    # friction at 1e-3 of its own, stalls at 8e-5 and the lowering ends short; with that first
    # step searched (the nested Newton, after the lowering) the raise converges (814
    # evaluations; `frictionless` without, 613).
    _solve_light_cases((23,), 2 * 814, BearingConfig().with_overrides(
        {'raceway_clearance_m': 10e-6}))


# Two combined light loads at 100 um of play (9.6 N and 32 N) whose frictionless state floats
# on a few barely loaded rollers, the ring's softest mode ~1e-7 of its stiffest: Newton's step
# along it overshoots however it is searched, and the raise, the lowering and both curves past
# their folds ran to the bench's bound or ended `frictionless` (3 062 and 2 987 evaluations).
# The pseudo-transient flow from the frictionless state converges (257 and 296).
FLOATING_RING_CASES = (52, 106)


@pytest.mark.usefixtures('earlier_strategies')
def test_a_ring_floating_on_barely_loaded_rollers_flows_to_its_friction_held_state():
    _check_light_cases_with_play(FLOATING_RING_CASES, max_evaluations=2 * 296)


# A combined light load at 200 um of play (6.8 N) that ended `frictionless` (2 188
# evaluations): its frictionless twin's lowering stalled at a step the fast path could not
# take; with the flow for such steps (with play, without friction) the twin's state is
# reached and the friction taken from it (480).
FRICTIONLESS_LOWERING_CASE = 186


@pytest.mark.usefixtures('earlier_strategies')
def test_a_frictionless_lowering_with_play_flows_past_a_step_the_fast_path_misses():
    _check_light_cases_with_play((FRICTIONLESS_LOWERING_CASE,), max_evaluations=2 * 480,
                                 config=BearingConfig().with_overrides(
                                     {'raceway_clearance_m': 200e-6}))


@pytest.mark.usefixtures('earlier_strategies')
def test_a_light_load_on_the_frictionless_pair_with_play_flows_where_the_fast_path_fails():
    # The TRB-pair preset (frictionless) at 50 um of play: the lowering's fast steps fail
    # and were halved down to where they pass (591 evaluations); the flow takes them (158).
    config = load_config('trb_pair_example', {'raceway_clearance_m': 50e-6})
    _check_light_cases_with_play((18,), max_evaluations=2 * 158, config=config)


@pytest.mark.usefixtures('earlier_strategies')
def test_a_flow_that_ends_below_the_stall_tolerance_has_stalled():
    # A 4.6 N load at 200 um of play whose flow from the frictionless state ends at 4.6e-6
    # of F_ref (1 kN; the ring held by rollers of millinewtons), the fast path failing from
    # there: `converged_stalled` (462 evaluations), as a nested Newton's stall; without,
    # the later strategies ran to the bound.
    model = BearingModel(BearingConfig().with_overrides({'raceway_clearance_m': 200e-6}))
    r = model.solve(light_cases(41)[40], options=SolverOptions(max_time_s=RUNAWAY_S))
    assert r.status is SolveStatus.CONVERGED_STALLED, r.status
    assert r.evaluations <= 2 * 462
    assert outer_ring_imbalance(model, r) <= 1e-5 + FLOATING_ROLLERS_N / 1e3


@pytest.mark.parametrize('play, most', [(100e-6, 609), (200e-6, 773)], ids=['100um', '200um'])
def test_frictionless_light_loads_with_play_start_at_their_rigid_stop(play, most, monkeypatch):
    # 20 seeded light loads without friction, from the rigid stop in their play: every one
    # within the sweeps' bound, in all 609 and 773 evaluations (medians 27 and 28); from the
    # heavier start lowered, 2 066 and 3 298 (medians 100 and 123).
    model = BearingModel(BearingConfig().with_overrides(
        {'raceway_clearance_m': play, 'friction_coefficient': 0.0}))

    def work():
        results = [model.solve(case, options=SolverOptions(max_time_s=RUNAWAY_S))
                   for case in light_cases(20)]
        assert all(r.converged for r in results)
        return [r.evaluations for r in results]

    with_stop = work()
    assert max(with_stop) <= MAX_EVALUATIONS and sum(with_stop) <= 2 * most
    monkeypatch.setattr(solver, 'from_rigid_stop', lambda *args: None)
    assert sum(with_stop) <= 0.5 * sum(work())


# Light loads whose friction raise ended `frictionless` (2 832 and 1 944 evaluations) and which
# converge with its detour (457 and 666).
DETOURED_CASES = ((100e-6, 50, 457), (200e-6, 199, 666))


@pytest.mark.parametrize('play, index, evaluations', DETOURED_CASES)
def test_a_friction_raise_on_its_detour_converges(play, index, evaluations):
    _check_light_cases_with_play((index,), max_evaluations=2 * evaluations,
                                 config=BearingConfig().with_overrides(
                                     {'raceway_clearance_m': play}))


def test_the_friction_raise_detours_between_its_ends_only(paper_model):
    # At both ends of the raise the loads are the case's, to the bit; halfway they are off by
    # the detour.
    loads = np.array([300.0, -40.0, 120.0, 5e3, -2e3])
    family = light.raise_family(paper_model, loads, 500.0)
    total = light.FRICTION_RAISE_DECADES
    assert np.array_equal(family(0.0)[0], loads) and np.array_equal(family(total)[0], loads)
    ring_scale = ring.scales(paper_model.rollers, loads, np.ones(5, dtype=bool)).ring
    np.testing.assert_allclose(family(0.5 * total)[0] - loads,
                               light.DETOUR_SHARE * ring_scale * light.DETOUR_DIRECTION,
                               rtol=1e-12)


@pytest.mark.parametrize('component', ['mx', 'my'])
def test_a_light_moment_at_200_um_of_play_converges(component):
    # 1 N m about either tilt axis: the frictionless state floats on ~46 rollers, most under
    # 1e-4 N. From its rigid stop the flow ends stalled below the stall tolerance (137 and 138
    # evaluations), and the friction is taken from there: converged_stalled, 274 and 293.
    _check_light_moment(component, 2 * 293)


@pytest.mark.parametrize('component', ['mx', 'my'])
@pytest.mark.usefixtures('earlier_strategies')
def test_a_light_moment_at_200_um_of_play_converges_from_the_heavier_start(component):
    # The same where the rigid stop does not settle it: from the 10 kN start Mx took 1 039
    # evaluations and My ended `frictionless` (1 424); from the heavier start with play
    # (light.start_load) 99 and 97.
    _check_light_moment(component, 2 * 99)


def _check_light_moment(component, max_evaluations):
    model = BearingModel(BearingConfig().with_overrides({'raceway_clearance_m': 200e-6}))
    r = model.solve(LoadCase.from_components(**{component: 1.0}),
                    options=SolverOptions(max_time_s=RUNAWAY_S))
    assert r.converged, r.status
    assert r.evaluations <= max_evaluations
    assert outer_ring_imbalance(model, r) <= 1e-5 + FLOATING_ROLLERS_N / 1e3


# Light loads on the frictionless TRB pair with 50 um of play whose lowering creeps: the
# nested Newton with exactly balanced rollers descends the energy (17, 15, 30 and 6: 255, 378,
# 392 and 326 evaluations; without it 2 720, 964, 1 167 and 636). Without the rollers' ray
# steps (rollers.RAY_BELOW_N) 17 took 2 670 and 15 ended at max_iterations (3 451).
FRICTIONLESS_PLAY_CASES = (17, 15, 30, 6)


def _pair_with_play():
    return load_config('trb_pair_example', {'raceway_clearance_m': 50e-6})


@pytest.mark.usefixtures('earlier_strategies')
def test_a_nested_newton_stalled_above_the_stall_tolerance_goes_on():
    # A frictionless light load at 200 um of play whose nested Newton's residual stops falling
    # for a while above the stall tolerance, then converges (586 evaluations). Stopped there
    # after ten iterations for the next strategy, it ran to the 3 000-evaluation bound.
    _solve_light_cases((15,), 2 * 586, BearingConfig().with_overrides(
        {'raceway_clearance_m': 200e-6, 'friction_coefficient': 0.0}))


def test_a_nested_newton_out_of_iterations_below_the_stall_tolerance_has_stalled():
    # A 1.7 N light load whose lowering's brief nested runs end their ten iterations at 1.6e-7:
    # converged_stalled there, 186 evaluations; going on halving the step, 478.
    _solve_light_cases((135,), 2 * 186, BearingConfig())


STUCK_ROLLER_CASES = ((2, 76, 32), (2, 89, 28), (0, 14, 140))


@pytest.mark.parametrize('seed, index, evaluations', STUCK_ROLLER_CASES)
def test_a_fast_path_stalled_on_a_crawling_roller_searches_its_tilt(seed, index, evaluations):
    # Light loads whose fast path stalls on rollers beyond the budget, their couple in reach
    # by the span test: held and their tilt searched, they converge; left to crawl
    # (newton.MAX_BALANCES 0), 585, 276 and 348 evaluations (on another CPU once 1 529 to
    # 3 076, not converged).
    _solve_light_cases((index,), 2 * evaluations, BearingConfig(), SEED + seed)


@pytest.mark.usefixtures('earlier_strategies')
def test_frictionless_light_loads_with_play_descend_the_energy():
    _check_light_cases_with_play(FRICTIONLESS_PLAY_CASES, max_evaluations=2 * 392,
                                 config=_pair_with_play())


def test_a_ray_step_moves_each_roller_along_its_own_step(monkeypatch):
    # The roller Newton hands ray_steps the rollers still pending after the full step, a
    # subset of those it stepped: each must be judged and moved along its own row of the
    # step, so a batch gives every roller what it gets alone. Recorded from case 15 of the
    # frictionless-play cases, whose solve ray-steps (and once dotted a roller's residual
    # with another roller's step).
    from tdirb_ros.core.rollers import RAY_TOLERANCE, RollerSolver
    calls, ray_steps = [], RollerSolver.ray_steps

    def record(self, rs, *args):
        calls.append((rs,) + copy.deepcopy(args))   # the roller Newton changes them later
        return ray_steps(self, rs, *args)

    monkeypatch.setattr(RollerSolver, 'ray_steps', record)
    model = BearingModel(_pair_with_play())
    model.solve(light_cases(FRICTIONLESS_PLAY_CASES[1] + 1)[FRICTIONLESS_PLAY_CASES[1]],
                options=SolverOptions(max_time_s=RUNAWAY_S))
    monkeypatch.undo()
    solver, subsets = model.rollers, 0
    for rs, u, w, ev, idx, pending, step, alpha, locked, load, r_full in calls:
        p_idx = np.nonzero(pending)[0]
        if p_idx.size == idx.size:
            continue
        subsets += 1
        w_all, ev_all, pending_all, alpha_all = copy.deepcopy((w, ev, pending, alpha))
        solver.ray_steps(rs, u, w_all, ev_all, idx, pending_all, step, alpha_all, locked, load,
                         r_full)
        for k, j in enumerate(p_idx):
            w_one, ev_one = copy.deepcopy((w, ev))
            pending_one, alpha_one = np.ones(1, dtype=bool), alpha[j:j + 1].copy()
            solver.ray_steps(rs, u, w_one, ev_one, idx[j:j + 1], pending_one, step[j:j + 1],
                             alpha_one, locked, load, r_full[k:k + 1])
            # A batch bisects until its last roller is within RAY_TOLERANCE, so a roller may
            # be refined further than alone, within its own bracket.
            assert pending_all[j] == pending_one[0], (k, j)
            assert abs(alpha_all[j] - alpha_one[0]) <= RAY_TOLERANCE * alpha_one[0], (k, j)
            assert np.allclose(w_all[idx[j]], w_one[idx[j]], rtol=0.0,
                               atol=RAY_TOLERANCE * np.abs(step[j]).max()), (k, j)
    assert subsets > 0


# Case 37's continuation corrector was once thrown hundreds of decades of friction off (an
# overflow warning in the family's 10^t): its moves are now kept within reach of the arc. It
# has ended past the folds (2 317, 1 059, 1 182, 1 121 and now 775 evaluations), frictionless
# (3 011, another numpy build) and by the lowering alone (78): near folds the path follows
# the last digits, so the cases that go past a fold are run under the same watch.
THROWN_CORRECTOR_CASES = (37,) + PAST_A_FOLD_CASES


# Cold solves that stalled on an AMD CPU (each at the 2 s bound, 1 288 and 607 evaluations;
# converged on an Intel one: the path follows the last digits): an edge roller of ~1 kN whose
# couple is out of reach crawled in every roller solve of the nested Newton, the ring
# residual too noisy for its line search. With its tilt held (newton.CRAWL_LOCK_BELOW) 100 and
# 70 evaluations. The third, crown flat, took 1 100 with the tilts held from a ring residual of
# 1e-2 only: its rough run stopped at 9e-3 and the nested Newton crawled to the end; held from
# 3e-2, the rough run gets to 1.4e-5 and the fast path finishes (47).
CRAWLING_ROLLER_CASES = (('lundberg', 66), ('flat', 99), ('flat', 26))


@pytest.mark.parametrize('crown, index', CRAWLING_ROLLER_CASES,
                         ids=[f'{crown}-{index}' for crown, index in CRAWLING_ROLLER_CASES])
def test_a_crawling_edge_roller_does_not_stall_the_nested_newton(crown, index):
    _check_sweep({'crown_profile': crown}, [random_cases(index + 1, False)[index]])


def test_a_frozen_roller_does_not_turn_the_nested_newtons_step_uphill():
    # Flat crown, 1.36 MN radial, tilts prescribed: at a ring residual of 5.7e-4 one roller of
    # 331 N frozen at the slicing limit made every step rise in the residual from its first
    # halving; eight iterations took the smallest step, 334 evaluations in all. The step that
    # leaves its residual be converges in two (68 in all).
    model = BearingModel(BearingConfig().with_overrides({'crown_profile': 'flat'}))
    r = model.solve(random_cases(86, True)[85])
    assert r.status is SolveStatus.CONVERGED and r.evaluations <= 100
    assert outer_ring_imbalance(model, r) <= 1e-5


def test_the_continuation_knows_how_the_rollers_answer_the_friction_raise(paper_model):
    # The bordered system's parameter column is the total rate of the ring residual with
    # every roller rebalanced. It once held only the ring's direct share (0.6 off): the
    # corrector then converged linearly, its arcs shrank to nothing and the continuation
    # ended short of the friction (7 of 50 light loads at 100 um of play; 2 with it).
    model = paper_model
    case = LoadCase.from_components(fx=3e3, fz=1e3)     # light: friction mobilised
    r = model.solve(case, options=SolverOptions(max_time_s=RUNAWAY_S))
    assert r.converged
    loads, sc, q_m, family = _raise_family(model, case)
    assert q_m > 0.0
    end = light.FRICTION_RAISE_DECADES  # the case's own friction

    def balanced(t):                   # the ring residual with the rollers rebalanced at t
        point = folds._Point(r.state.delta.copy(), r.state.w.copy(), t)
        tight = sc._replace(roller_tolerance=1e-3 * sc.roller_tolerance)
        return folds._balanced(model.rollers, family, point, tight, np.zeros(2, dtype=int))

    idx = np.flatnonzero(case.free)
    matrix, _ = folds._bordered(model.rollers, family, balanced(end), sc, idx)
    h = 1e-5                           # decades; the rate is smooth in t at this state
    rate = (balanced(end + h).r_g - balanced(end - h).r_g)[idx] / (2.0 * h)
    assert np.linalg.norm(rate) > 0.0
    # 1e-5: 50x the 2e-7 measured (the column's forward difference over
    # folds.PARAMETER_STEP against this central one); the direct share alone was 0.93 off.
    assert np.linalg.norm(matrix[:, -1] - rate) <= 1e-5 * np.linalg.norm(rate)


def test_a_continuation_from_off_its_curve_ends_at_once(paper_model):
    # Its corrector needs a start on the curve: from one off it (here the cold start of a
    # light load; the frictionless state, 2e-3 off once the friction is in, was once passed)
    # every arc failed, down to the smallest, for nothing (from this one: 9 corrector and 44
    # roller iterations).
    model = paper_model
    case = LoadCase.from_components(fx=3e3, fz=1e3)
    loads, _, _, family = _raise_family(model, case)
    delta, w = ring.cold_start(model.rollers, loads, case.free, np.zeros(5))
    start = ring.Attempt(delta, w, SolveStatus.CONVERGED, 0, 0, 0.0, None)
    options = SolverOptions(max_time_s=RUNAWAY_S)
    out = folds.past_folds(model.rollers, family, case.free, start, 0.0,
                           light.FRICTION_RAISE_DECADES, options,
                           Bounds(options, lambda: model.contact.evaluations))
    assert out.status is SolveStatus.FAST_FAILED
    assert out.residual >= folds.CORRECTOR_TOLERANCE
    assert out.iterations == 0 and out.roller_iterations == 0


def _raise_family(model, case):
    # The friction raise of a light ``case``: (loads, scales, Q_m, its family) in core units.
    loads = np.array(case.loads) * LOAD_TO_INTERNAL
    sc = ring.scales(model.rollers, loads, case.free)
    q_m = model.contact.light_load_mobilisation(sc.f_ref)
    return loads, sc, q_m, light.raise_family(model, loads, q_m)


def test_a_continuation_past_folds_keeps_its_corrector_in_reach():
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        _check_converged_or_frictionless(THROWN_CORRECTOR_CASES, max_evaluations=2 * 3011)


# Light loads with play whose continuations past the folds once stopped at their evaluation
# bound (folds.MAX_EVALUATIONS) and ended with the frictionless equilibrium, said so (3 192
# and 3 141 evaluations); with the rollers' response in the bordered system they reach the
# friction (now 1 110 and 1 003). Near folds the path follows the last digits (of the CPU's
# vector arithmetic too), so either end is allowed; the bound and the frictionless state are
# not left to chance.
FRICTIONLESS_FALLBACK_CASES = (35, 38)


@pytest.mark.usefixtures('earlier_strategies')
def test_light_loads_with_play_out_of_the_frictions_reach_end_at_once():
    _check_converged_or_frictionless(FRICTIONLESS_FALLBACK_CASES, max_evaluations=2 * 3192)


def _check_converged_or_frictionless(indices, max_evaluations):
    model, plain, cases = _fallback_models()
    options = SolverOptions(max_time_s=RUNAWAY_S)
    for i in indices:
        r = model.solve(cases[i], options=options)
        assert r.converged or r.status is SolveStatus.FRICTIONLESS, (i, r.status)
        assert r.evaluations <= max_evaluations, (i, r.evaluations)
        if not r.converged:
            _check_frictionless_state(plain, cases[i], r, options)


@pytest.mark.usefixtures('earlier_strategies')
def test_a_friction_raise_that_ends_short_returns_the_frictionless_state(monkeypatch):
    # The raise made to end short by construction: in whole decades only, and its
    # continuation past the folds ending where it starts.
    def ends_short(rollers, family, free, start, *args):
        return start._replace(status=SolveStatus.FAST_FAILED)

    monkeypatch.setattr(light, 'MIN_DECADE_STEP', 1.0)
    monkeypatch.setattr(light, 'past_folds', ends_short)
    model, plain, cases = _fallback_models()
    options = SolverOptions(max_time_s=RUNAWAY_S)
    for i in FRICTIONLESS_FALLBACK_CASES:
        r = model.solve(cases[i], options=options)
        assert r.status is SolveStatus.FRICTIONLESS and not r.converged, (i, r.status)
        assert 'without raceway friction' in r.status.message
        _check_frictionless_state(plain, cases[i], r, options)


def _fallback_models():
    config = BearingConfig().with_overrides({'raceway_clearance_m': 100e-6})
    return BearingModel(config), BearingModel(config.with_overrides(
        {'friction_coefficient': 0.0})), light_cases(50)


def _check_frictionless_state(plain, case, r, options):
    # The frictionless model's own solve: the same state (one solver, one path).
    reference = plain.solve(case, options=options)
    assert reference.converged
    np.testing.assert_array_equal(r.displacement, reference.displacement)
    np.testing.assert_array_equal(r.inner, reference.inner)
    assert r.residual == reference.residual
    f_ref = max(np.linalg.norm(case.loads[:3]), 1e3)
    assert outer_ring_imbalance(plain, r) <= 1e-5 + FLOATING_ROLLERS_N / f_ref


@pytest.mark.usefixtures('earlier_strategies')
def test_a_lowering_that_ends_at_a_fold_goes_on_past_it():
    # (286, 408, 116) N at 100 um of play: the raise ends at a fold at 1.98 of its 3 decades
    # and its curve past it heads back, and the lowering ends at a fold 0.7 decades above the
    # load: `frictionless` (946 evaluations). Along the lowering's curve past its fold it
    # converges (2 517: 1 571 along the curve).
    _check_light_cases_with_play((136,), max_evaluations=2 * 2517)


def _solve_light_cases(indices, max_evaluations, config, seed=SEED):
    # light_cases(seed)[indices] solved cold: each converges within max_evaluations.
    model = BearingModel(config)
    cases, results = light_cases(max(indices) + 1, seed), []
    for i in indices:
        r = model.solve(cases[i], options=SolverOptions(max_time_s=RUNAWAY_S))
        assert r.converged, (i, r.status)
        assert r.evaluations <= max_evaluations, (i, r.evaluations)
        results.append(r)
    return model, cases, results


def _check_light_cases_with_play(indices, max_evaluations, config=None, seed=SEED):
    config = config or BearingConfig().with_overrides({'raceway_clearance_m': 100e-6})
    model, cases, results = _solve_light_cases(indices, max_evaluations, config, seed)
    for i, r in zip(indices, results):
        f_ref = max(np.linalg.norm(cases[i].loads[:3]), 1e3)
        assert outer_ring_imbalance(model, r) <= 1e-5 + FLOATING_ROLLERS_N / f_ref, i
    return results


def test_zero_load_from_a_warm_start_is_the_unloaded_bearing(paper_model):
    # A warm chain down to zero once kept 29 rollers per row at ~89 N (a self-stressed state
    # of the friction law); a cold solve gives 0.
    state = None
    for f in np.linspace(500e3, 0.0, 11):
        r = paper_model.solve(LoadCase.from_components(fx=f, fz=0.3 * f), start=state)
        assert r.converged
        state = r.state
    assert r.outer.max() == 0.0 and r.inner.max() == 0.0 and r.iterations <= 1


def test_light_load_results_are_continuous_across_the_light_load(paper_model):
    # The mobilisation fades out linearly to the light load (10 kN): solves just below and
    # just above it agree to first order in the load step.
    light = paper_model.config.light_load_n
    below = paper_model.solve(LoadCase.from_components(fx=light * 0.999))
    above = paper_model.solve(LoadCase.from_components(fx=light * 1.001))
    assert below.converged and above.converged
    assert abs(above.outer.max() - below.outer.max()) <= 0.01 * above.outer.max()


EXAMPLES = [  # issue 10's reproducible examples: stuck or stalled before
    ({}, (177843.6, 157723.6, -797569.9, 331679.5, 218899.0), None),
    ({'friction_coefficient': 0.0}, (717241.5, -209878.6, -451313.8, -188075.0, 30596.5), None),
    ({'friction_coefficient': 0.0}, (257e3, -295e3, -552e3, 176e3, -72e3), None),
    ({}, (346910.9, 186225.3, -182779.8, -193339.6, 176414.7), None),
    ({}, (377668.0, -200503.3, 308509.6, 0.0, 0.0), (2.26e-3, -2.05e-3)),
]


@pytest.mark.parametrize('overrides, loads, tilts', EXAMPLES)
def test_the_reported_examples_converge(overrides, loads, tilts):
    model = BearingModel(BearingConfig().with_overrides(overrides))
    r = model.solve(LoadCase(loads, (None, None, None) + (tilts or (None, None))))
    assert r.status is SolveStatus.CONVERGED and r.evaluations <= 60


def test_a_tilted_cold_start_has_its_rollers_tilted_and_seated(paper_model):
    loads = np.array([800e3, 0.0, 300e3, 0.0, 0.0]) * LOAD_TO_INTERNAL
    free = np.array([True] * 3 + [False] * 2)
    delta, w = ring.cold_start(paper_model.rollers, loads, free, np.array([0, 0, 0, 2e-3, -1e-3]))
    cm, rollers = paper_model.contact, paper_model.rollers
    u = cm.u(delta)
    ev = cm.evaluate(cm.rollers, u - w, w)
    loaded = (ev.q_i > 0.0) & (ev.q_o > 0.0)
    assert loaded.sum() >= 10
    assert w[~loaded] == pytest.approx(rollers.rest_pose(u)[~loaded])
    # Seated: the rib carries what it carries on a balanced roller of that outer load (to 1 %:
    # the seat is solved for the outer load before it, and moving the roller along its axis
    # changes that load by 0.4 % here).
    assert ev.q_f[loaded] == pytest.approx(rollers.flange_ratio[loaded] * ev.q_o[loaded], rel=1e-2)
    # What it is for: the prescribed-tilt sweep's first 20 cases take a median of 12.4
    # evaluations (20.6 with the rollers at w = 0).
    counts = [paper_model.solve(c).evaluations for c in random_cases(20, True)]
    assert np.median(counts) <= 15


HELD_TILTS = [  # a light roller whose moment balances only between two slices
    ({}, (337681.1113863534, 149197.34414497757, -69663.07357422647, -77402.26017098861,
          340047.05394677405), None),
    ({'crown_profile': 'lundberg'}, (260056.8459940001, -164008.0138762091, 528181.7817707295,
                                     0.0, 0.0), (-0.0004292297356084444, 0.0029977304193172924)),
    ({'crown_profile': 'flat'}, (426635.4893978342, -63103.435933540255, -362055.94177316077,
                                 0.0, 0.0), (0.0007597493151055915, -0.000436869457290816)),
    ({'slices': 10}, (438021.1, 51716.6, 53355.4, 0.0, 0.0), (2.5096e-3, 6.170e-4)),
]


@pytest.mark.parametrize('overrides, loads, tilts', HELD_TILTS)
def test_held_tilts_are_balanced_by_the_tilt_search(overrides, loads, tilts, monkeypatch):
    model = BearingModel(BearingConfig().with_overrides(overrides))
    case = LoadCase(loads, (None, None, None) + (tilts or (None, None)))
    r = model.solve(case)
    assert r.status is SolveStatus.CONVERGED and r.evaluations <= 100
    assert outer_ring_imbalance(model, r) <= 1e-5
    # Without the search these end with a held moment beyond the budget: the case needs it.
    monkeypatch.setattr(newton, 'MAX_BALANCES', 0)
    assert model.solve(case).status is SolveStatus.UNRESOLVED_ROLLERS


def test_the_first_example_matches_an_independent_solver():
    # The independent solver: peak Q_o about 170.6 kN at tilts about (2.0, 1.2) mrad.
    r = BearingModel().solve(LoadCase(EXAMPLES[0][1]))
    assert r.outer.max() == pytest.approx(170.6e3, rel=2e-3)
    assert r.displacement[3:] == pytest.approx([2.0e-3, 1.2e-3], abs=0.1e-3)


def _walk(n, seed, prescribed):
    rng = np.random.default_rng(seed)
    x, tilt, out = np.array([800e3, 0.0, 300e3, 0.0, 0.0]), np.zeros(2), []
    for _ in range(n):
        x += rng.normal(0.0, 1.0, 5) * [20e3, 10e3, 30e3, 10e3, 10e3]
        x = np.clip(x, [50e3, -800e3, -800e3, -400e3, -400e3],
                    [1500e3, 800e3, 800e3, 400e3, 400e3])
        tilt = np.clip(tilt + rng.normal(0.0, 1e-4, 2), -4e-3, 4e-3)
        out.append(LoadCase(tuple(x[:3]) + (0.0, 0.0), (None,) * 3 + tuple(tilt))
                   if prescribed else LoadCase(tuple(x)))
    return out


@pytest.mark.parametrize('chain', ['axial reversal', 'walk free', 'walk prescribed'])
def test_warm_chains_converge(paper_model, chain):
    if chain == 'axial reversal':
        cases = [LoadCase.from_components(fx=500e3, fz=fz) for fz in np.linspace(8e5, -8e5, 41)]
    else:
        cases = _walk(80, 5, prescribed=chain.endswith('prescribed'))
    state = None
    for case in cases:
        r = paper_model.solve(case, start=state)
        assert r.converged, (case, r.status)
        assert r.evaluations <= MAX_EVALUATIONS
        state = r.state


def test_without_friction_warm_and_cold_agree_to_1e_5_of_the_peak():
    model = BearingModel(BearingConfig().with_overrides({'friction_coefficient': 0.0}))
    state = None
    for case in _walk(40, 11, prescribed=False):
        warm = model.solve(case, start=state)
        cold = model.solve(case)
        state = warm.state
        for a, b in ((warm.inner, cold.inner), (warm.outer, cold.outer)):
            assert np.max(np.abs(a - b)) <= 1e-5 * cold.outer.max()


def test_a_solve_out_of_time_returns_its_best_state_saying_so(paper_model):
    case = LoadCase.from_components(fx=1090e3, fz=550e3, tilt_x=0.0, tilt_y=4e-3)
    r = paper_model.solve(case, options=SolverOptions(max_time_s=1e-9))
    assert r.status is SolveStatus.TIME_LIMIT and not r.converged
    assert math.isfinite(r.residual) and r.residual > 0.0


def test_a_solve_out_of_work_ends_at_the_same_state_on_any_machine():
    # A light load with play past a fold takes hundreds of evaluations (the twin's among
    # them); a work bound of 50 ends it there, where the wall clock would end it wherever the
    # machine is.
    model = BearingModel(BearingConfig().with_overrides({'raceway_clearance_m': 100e-6}))
    index = PAST_A_FOLD_CASES[-1]
    case = light_cases(index + 1)[index]
    first, again = (model.solve(case, options=SolverOptions(max_evaluations=50.0))
                    for _ in range(2))
    assert first.status is SolveStatus.EVALUATION_LIMIT and not first.converged
    assert 'evaluation limit' in first.status.message
    assert first.evaluations > 50.0 and math.isfinite(first.residual)
    assert (again.evaluations, again.residual) == (first.evaluations, first.residual)
    np.testing.assert_array_equal(again.displacement, first.displacement)


def test_a_failed_continuation_step_is_never_tried_again_unchanged():
    # A step cut short by the total (here 0.044 of 1) once failed five times over, unchanged.
    tried = []

    def attempt(prev, done, to):
        tried.append((done, to))
        status = SolveStatus.CONVERGED if to - done <= 0.02 else SolveStatus.FAST_FAILED
        return ring.Attempt(prev.delta, prev.w, status, 1, 1, 0.0, None)

    start = ring.Attempt(np.zeros(5), np.zeros((1, 3)), SolveStatus.CONVERGED, 0, 0, 0.0,
                         None)
    log = AttemptLog(np.zeros(5), np.ones(5, dtype=bool))
    out, reached = in_steps(start, 0.044, 1.0 / 64.0, attempt, log,
                            Bounds(SolverOptions(), lambda: 0.0))
    assert reached == pytest.approx(0.044)
    assert len(tried) == len(set(tried))
    assert tried[:3] == [(0.0, 0.044), (0.0, 0.03125), (0.0, 0.015625)]
