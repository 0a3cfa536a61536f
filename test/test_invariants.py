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

"""Invariants of every solve on seeded random load cases (docs/model.md: Equilibrium, Outputs)."""

import dataclasses

from conftest import case_a
import numpy as np
import pytest

from tdirb_ros.core import BearingConfig, BearingModel, LoadCase

RNG_SEED = 20261214


def _random_cases(n=10):
    rng = np.random.default_rng(RNG_SEED)
    cases = []
    for k in range(n):
        fx = rng.uniform(200e3, 1500e3)
        fy = rng.uniform(-300e3, 300e3)
        fz = rng.uniform(150e3, 700e3) * rng.choice([-1.0, 1.0])
        if k % 2 == 0:      # prescribed misalignment, as from a misalignment sensor
            tilts = {'tilt_x': rng.uniform(-2e-3, 2e-3), 'tilt_y': rng.uniform(-2e-3, 2e-3)}
            cases.append(LoadCase.from_components(fx=fx, fy=fy, fz=fz, **tilts))
        else:               # free tilt, moderate applied moments
            cases.append(LoadCase.from_components(fx=fx, fy=fy, fz=fz,
                                                  mx=rng.uniform(-50e3, 50e3),
                                                  my=rng.uniform(-50e3, 50e3)))
    return cases


@pytest.mark.parametrize('case', _random_cases(), ids=lambda c: f'{c.loads[0]:.0f}')
def test_equilibrium_invariants(paper_model, case):
    r = paper_model.solve(case)
    assert r.converged, r.status
    for name in ('inner', 'outer', 'flange', 'slice_inner', 'slice_outer', 'max_pressure'):
        assert np.all(getattr(r, name) >= 0.0), name            # no tensile contact
        assert np.all(np.isfinite(getattr(r, name))), name
    free = ~r.controlled
    np.testing.assert_array_equal(r.load[free], np.array(case.loads)[free])
    f_ref = max(np.linalg.norm(case.loads[:3]), 1e3)
    scale = np.array([1, 1, 1, 1e3 / paper_model.geometry.r_c, 1e3 / paper_model.geometry.r_c])
    # Outer-ring reaction = load vector (check C5: 1e-5 of F_ref).
    np.testing.assert_allclose(r.outer_ring_reaction * scale, r.load * scale, atol=1e-5 * f_ref)
    # Prescribed DOFs are held exactly.
    for d, p in zip(r.displacement, case.prescribed):
        if p is not None:
            assert d == p
    # Summaries agree with the arrays.
    for row in r.rows:
        i = row.row - 1
        assert row.max_load == max(r.inner[i].max(), r.outer[i].max())
        assert row.loaded_rollers + len(row.non_contact_rollers) == r.inner.shape[1]


def _warm_and_cold(model, cases):
    state = None
    for case in cases:
        warm = model.solve(case, start=state)
        cold = model.solve(case)
        state = warm.state
        assert warm.converged and cold.converged
        yield warm, cold


def test_warm_start_gives_the_same_answer_without_friction():
    # With mu = 0 the roller equilibrium derives from a convex potential and is unique:
    # warm and cold solves (both within the 1e-7 ring tolerance) agree to 1e-5 of the peak.
    # The exception is an edge roller carrying < 2e-4 of the peak (~10 N here), which one
    # solve may leave touching and the other loose (docs/model.md, Departures: not resolved by
    # the slicing).
    model = BearingModel(dataclasses.replace(BearingConfig(), friction_coefficient=0.0))
    for warm, cold in _warm_and_cold(model, _random_cases(8)):
        peak = cold.outer.max()
        edge = np.minimum(warm.outer, cold.outer) < 2e-4 * peak
        diff = np.abs(warm.outer - cold.outer)
        assert diff[~edge].max() <= 1e-5 * peak
        assert diff.max() <= 2e-4 * peak


def test_warm_start_with_friction_agrees_to_the_edge_ambiguity(paper_model):
    # With the paper's friction (full mu, fixed directions, docs/model.md) an edge roller has
    # two equilibria: loose, or jammed by the friction couple carrying up to ~1e-3 of the
    # peak; which one a solve finds depends on where it starts, and the ring settles
    # accordingly. Measured over 30 seeded cases: at most 7.6e-4 of the peak (1.9e-3 with an
    # earlier version of the solver); 3e-3 leaves room for that spread.
    for warm, cold in _warm_and_cold(paper_model, _random_cases(8)):
        np.testing.assert_allclose(warm.outer, cold.outer, rtol=0,
                                   atol=3e-3 * cold.outer.max())


def test_restarting_at_a_solution_stays_there(paper_model):
    # A warm start from a converged state is already an equilibrium: loads move by at most
    # 1e-6 of the peak, plus the "barely touching" floor (docs/model.md, Convergence: rollers below
    # 10 tol_r = 1e-7 F_ref may be dropped when a stalled solve takes one more step).
    for case in _random_cases(4):
        first = paper_model.solve(case)
        again = paper_model.solve(case, start=first.state)
        assert again.converged
        f_ref = max(np.linalg.norm(case.loads[:3]), 1e3)
        np.testing.assert_allclose(again.outer, first.outer, rtol=0,
                                   atol=1e-6 * first.outer.max() + 1e-7 * f_ref)


def test_more_radial_load_raises_the_peak(paper_model):
    peaks = [paper_model.solve(LoadCase.from_components(fx=fx, fz=400e3, tilt_x=0.0,
                                                        tilt_y=0.0)).outer.max()
             for fx in (600e3, 900e3, 1200e3)]
    assert peaks[0] < peaks[1] < peaks[2]


def test_zero_load_is_the_unloaded_bearing(paper_model):
    r = paper_model.solve(LoadCase())
    assert r.converged and r.iterations <= 1      # one tightening pass at most
    assert np.all(r.outer == 0.0) and np.all(r.displacement == 0.0)


def test_iteration_cap_is_a_result_not_an_exception(paper_model):
    from tdirb_ros.core import SolverOptions
    r = paper_model.solve(LoadCase.from_components(fx=1090e3, fz=550e3, tilt_x=0.0,
                                                   tilt_y=3e-3),
                          options=SolverOptions(max_iterations=1))
    assert not r.converged and r.status == 'max_iterations' and r.iterations >= 1


@pytest.mark.parametrize('bad', [{'fx': float('nan')}, {'fz': float('inf')}, {'fx': 1e12},
                                 {'tilt_y': 0.5}, {'fx': '10'}])
def test_bad_load_cases_are_refused(bad):
    from tdirb_ros.core import InputError
    with pytest.raises(InputError) as info:
        LoadCase.from_components(**bad)
    assert list(bad)[0] in str(info.value)


def test_warm_stream_keeps_the_outer_ring_balance(paper_model):
    # The fast warm path may leave edge rollers (< 1e-4 F_ref) slightly unbalanced; the sum
    # is capped at 2e-6 F_ref, so the outer-ring check (C5, 1e-5 F_ref) must still hold
    # on every message of a sensor-like stream (the first 150 of the bundled case (a) bag).
    from tools.bagtools import paper_axial_sweep
    state = None
    r_c = paper_model.geometry.r_c
    scale = np.array([1, 1, 1, 1e3 / r_c, 1e3 / r_c])
    for sample in paper_axial_sweep()[:150]:
        case = LoadCase(sample.wrench[:5], (None, None, None) + sample.tilt)
        r = paper_model.solve(case, start=state)
        assert r.converged, r.status
        state = r.state
        f_ref = max(np.linalg.norm(case.loads[:3]), 1e3)
        assert np.max(np.abs((r.outer_ring_reaction - r.load) * scale)) <= 1e-5 * f_ref


@pytest.mark.parametrize('tolerance', [1e-12, 1e-9, 1e-4])
def test_the_tolerance_bounds_the_reported_residual(paper_model, tolerance):
    # SolverOptions.tolerance once had no effect on the fast path (a literal 1e-7 there), so
    # tolerance=1e-12 returned "converged" at a residual of 6.4e-9. Cold and warm both.
    from tdirb_ros.core import SolverOptions, SolveStatus
    options = SolverOptions(tolerance=tolerance)
    cold = paper_model.solve(case_a(350e3), options=options)
    warm = paper_model.solve(case_a(360e3), start=cold.state, options=options)
    for r in (cold, warm):
        assert r.status is SolveStatus.CONVERGED, r.status
        assert r.residual < tolerance


def test_a_looser_tolerance_does_less_work(paper_model):
    from tdirb_ros.core import SolverOptions
    tight = paper_model.solve(case_a(350e3), options=SolverOptions(tolerance=1e-12))
    loose = paper_model.solve(case_a(350e3), options=SolverOptions(tolerance=1e-3))
    assert loose.converged and loose.evaluations < tight.evaluations


def test_status_words_and_messages():
    from tdirb_ros.core import SolveStatus
    assert {s for s in SolveStatus if s.converged} == {SolveStatus.CONVERGED,
                                                       SolveStatus.CONVERGED_STALLED}
    for status in SolveStatus:
        assert f'{status}' == status.value            # the JSON / diagnostics word
        assert status.message.startswith('converged' if status.converged else 'not converged')
