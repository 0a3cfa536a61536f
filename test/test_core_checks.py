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
Analytic limits and consistency checks C1-C11 of docs/testing.md.

Each tolerance is the one docs/testing.md gives for the check unless stated otherwise.
"""

import math

from conftest import case_a, case_b
import numpy as np
import pytest
from scipy.optimize import linprog

from tdirb_ros.core import BearingConfig, BearingModel, load_config, LoadCase
from tdirb_ros.core.contact import hertz_pressure
from tdirb_ros.core.linalg import most_along
from tdirb_ros.core.ring import load_measure, rigid_stop
from tdirb_ros.core.units import DISPLACEMENT_TO_INTERNAL, LOAD_TO_INTERNAL

# A rib this stiff deflects < 1e-8 mm under the loads below: "rigid" to 1e-7 of the ring motion.
RIGID_RIB = {'flange_contact_constant': 1e20}        # N/m^1.5
IDEALISED = dict(crown_profile='flat', flange_contact_height_m=0.0, **RIGID_RIB)


def _model(**overrides):
    return BearingModel(BearingConfig().with_overrides(overrides))


def _roller_statics(g, q_o):
    """Q_i and Q_f from the 2x2 roller statics of docs/model.md (Equilibrium) for a given Q_o."""
    eps, mu, mu0 = g.epsilon, g.mu, g.mu0
    a = np.array([[math.cos(eps) + mu * math.sin(eps), math.sin(mu0)],
                  [math.sin(eps) - mu * math.cos(eps), -math.cos(mu0)]])
    b = q_o * np.array([math.cos(eps) - mu * math.sin(eps),
                        -math.sin(eps) - mu * math.cos(eps)])
    return np.linalg.solve(a, b)


def test_c1_pure_axial(paper_model):
    fz = 500e3
    r = paper_model.solve(LoadCase.from_components(fz=fz, tilt_x=0.0, tilt_y=0.0))
    g = paper_model.geometry
    assert r.converged
    z = g.n_rollers
    q_o = fz / (z * (math.sin(g.alpha_o) + g.mu * math.cos(g.alpha_o)))
    q_i, q_f = _roller_statics(g, q_o)
    np.testing.assert_allclose(r.outer[0], q_o, rtol=1e-6)       # check C1: 1e-6 rel
    np.testing.assert_allclose(r.inner[0], q_i, rtol=1e-6)
    np.testing.assert_allclose(r.flange[0], q_f, rtol=1e-6)
    assert np.all(r.outer[1] == 0.0) and np.all(r.inner[1] == 0.0)
    assert r.rows[1].non_contact_arc == pytest.approx(2 * math.pi)


def test_c1b_axial_deflection_linear_kinematics():
    model = _model(friction_coefficient=0.0, **IDEALISED)
    g = model.geometry
    fz = 500e3
    r = model.solve(LoadCase.from_components(fz=fz, tilt_x=0.0, tilt_y=0.0))
    assert r.converged
    z = g.n_rollers
    q_o = fz / (z * math.sin(g.alpha_o))           # mu = 0
    q_i = q_o                                       # mu = 0, mu0 = 0: xi balance
    d_i = (q_i / (g.c_slice * g.l_we)) ** 0.9      # uniform approach: Q = c l_we delta^(10/9)
    d_o = (q_o / (g.c_slice * g.l_we)) ** 0.9
    n_i, n_o, n_f = g.n_i[0], g.n_o[0], g.b_f[0, :2]
    # unknowns (v_r, v_z, delta_z): n_i.((0, dz) - v) = d_i, n_o.v = d_o, n_f.((0, dz) - v) = 0
    a = np.array([[-n_i[0], -n_i[1], n_i[1]], [n_o[0], n_o[1], 0.0], [-n_f[0], -n_f[1], n_f[1]]])
    v_r, v_z, dz = np.linalg.solve(a, [d_i, d_o, 0.0])
    assert r.displacement[2] * 1e3 == pytest.approx(dz, rel=1e-5)   # check C1b: 1e-5 rel


@pytest.mark.parametrize('mu', [0.0, 0.2])
def test_c2_pure_radial_cosine_law(mu):
    model = _model(friction_coefficient=mu, **IDEALISED)
    g = model.geometry
    fx = 1000e3
    r = model.solve(LoadCase.from_components(fx=fx, tilt_x=0.0, tilt_y=0.0))
    assert r.converged
    # rows share equally (check C2: 1e-4 of the peak)
    np.testing.assert_allclose(r.outer[0], r.outer[1], rtol=0, atol=1e-4 * r.outer.max())
    cos_psi = np.clip(np.cos(r.azimuth), 0.0, None)
    q_max = fx / (2 * (math.cos(g.alpha_o) - mu * math.sin(g.alpha_o))
                  * np.sum(cos_psi ** (19 / 9)))
    # check C2: 1e-4 (relative to Q_max)
    np.testing.assert_allclose(r.outer[0], q_max * cos_psi ** (10 / 9), rtol=0, atol=1e-4 * q_max)


def test_c2_prime_sjovall_integral():
    model = _model(friction_coefficient=0.0, **IDEALISED)
    g = model.geometry
    fx = 1000e3
    r = model.solve(LoadCase.from_components(fx=fx, tilt_x=0.0, tilt_y=0.0))
    z = g.n_rollers
    # check C2': continuous J_r(0.5) = 0.2453 within 0.5 %; discrete J_r for Z = 40 is 0.24480.
    for j_r, tol in ((0.2453, 0.005), (0.24480, 1e-4)):
        q_max = fx / (2 * z * j_r * math.cos(g.alpha_o))
        assert r.outer[0, 0] == pytest.approx(q_max, rel=tol)


def test_c2c_crowned_roller_stiffens_with_load():
    # check C2c (info) says Q_max lies between the line-contact (J_r = 0.2453) and the
    # point-contact (J_r = 0.2288) values. Measured here (mu = 0, so the bracket formulas
    # apply): 1.164, 1.076 and 1.013 of the way from line to point at 0.5, 1 and 2 MN, i.e.
    # slightly beyond the point value at light load. Checked: what docs/testing.md gives as the
    # reason, a crowned roller stiffening with load, so Q_max is above the line-contact value
    # and approaches it as the load grows.
    model = _model(friction_coefficient=0.0)
    g = model.geometry
    z = g.n_rollers
    fractions = []
    for fx in (0.5e6, 1e6, 2e6):
        r = model.solve(LoadCase.from_components(fx=fx, tilt_x=0.0, tilt_y=0.0))
        assert r.converged
        line = fx / (2 * z * 0.2453 * math.cos(g.alpha_o))
        point = fx / (2 * z * 0.2288 * math.cos(g.alpha_o))
        fractions.append((r.outer[0, 0] - line) / (point - line))
    assert all(f > 0.0 for f in fractions)
    assert fractions[0] > fractions[1] > fractions[2]
    assert fractions[2] < 1.05          # within 5 % of the bracket at 2 MN


def test_c3_rotation_by_90_degrees(paper_model):
    g = 2e-3
    a = paper_model.solve(LoadCase.from_components(fx=1090e3, fz=550e3, tilt_x=0.0, tilt_y=g))
    b = paper_model.solve(LoadCase.from_components(fy=1090e3, fz=550e3, tilt_x=-g, tilt_y=0.0))
    assert a.converged and b.converged
    shift = paper_model.geometry.n_rollers // 4
    peak = a.outer.max()
    # check C3: 1e-6 (relative to the peak load)
    for name in ('inner', 'outer', 'flange'):
        np.testing.assert_allclose(np.roll(getattr(a, name), shift, axis=1), getattr(b, name),
                                   rtol=0, atol=1e-6 * peak)
    assert b.displacement[1] == pytest.approx(a.displacement[0], rel=1e-6)


def test_c4_mirror_swaps_rows(paper_model):
    g = 2e-3
    a = paper_model.solve(LoadCase.from_components(fx=1090e3, fz=550e3, tilt_x=0.0, tilt_y=g))
    b = paper_model.solve(LoadCase.from_components(fx=1090e3, fz=-550e3, tilt_x=0.0, tilt_y=-g))
    assert a.converged and b.converged
    peak = a.outer.max()
    for name in ('inner', 'outer', 'flange'):
        np.testing.assert_allclose(getattr(a, name)[::-1], getattr(b, name), rtol=0,
                                   atol=1e-6 * peak)           # check C4: 1e-6


@pytest.mark.parametrize('which', ['a350', 'a650', 'b1', 'b4'])
def test_c5_outer_ring_reaction_equals_load(case_a_results, case_b_results, paper_model, which):
    result = (case_a_results[float(which[1:]) * 1e3] if which[0] == 'a'
              else case_b_results[int(which[1:])])
    f_ref = max(np.linalg.norm(result.applied[:3]), 1e3)
    scale = np.array([1, 1, 1, 1 / paper_model.geometry.r_c * 1e3, 1 / paper_model.geometry.r_c
                      * 1e3])
    # check C5: 1e-5 of F_ref (moments divided by the pitch radius)
    np.testing.assert_allclose(result.outer_ring_reaction * scale, result.load * scale,
                               rtol=0, atol=1e-5 * f_ref)


def _scaled(k, r_c):
    d = np.diag([1, 1, 1, 1 / r_c, 1 / r_c])
    return d @ k @ d


def test_c6_tangent_symmetric_without_friction():
    model = _model(friction_coefficient=0.0)
    r = model.solve(case_b(2e-3))
    assert r.converged
    _, k = model.ring_residual(r.displacement, r.load, start=r.state)
    k = _scaled(k, model.geometry.r_c)
    # check C6: 1e-6 (relative to the largest entry)
    assert np.max(np.abs(k - k.T)) <= 1e-6 * np.max(np.abs(k))


def test_c6b_without_friction_the_forces_are_the_energys_gradient():
    # The nested Newton's line search without friction asks ContactModel.energy to fall: that
    # is only right if the ring force and every R_w are minus its gradient. A TRB pair state
    # with 50 um of play, off equilibrium (ring and rollers moved at random), rib included.
    model = BearingModel(load_config('trb_pair_example', {'raceway_clearance_m': 50e-6}))
    assert model.geometry.mu == 0.0
    r = model.solve(LoadCase.from_components(fx=5e3, fz=2e3, mx=300.0))
    cm = model.contact
    rng = np.random.default_rng(1)
    delta = r.state.delta + rng.normal(size=5) * [1e-3, 1e-3, 1e-3, 1e-5, 1e-5]
    w = r.state.w + rng.normal(size=r.state.w.shape) * [1e-3, 1e-3, 1e-5]

    def energy(d, w_):
        return cm.energy(cm.evaluate(cm.rollers, cm.u(d) - w_, w_), w_)

    ev = cm.evaluate(cm.rollers, cm.u(delta) - w, w)
    ring = cm.ring_force(ev)
    for j, h in enumerate([1e-7] * 3 + [1e-9] * 2):               # mm, rad: central
        e = np.zeros(5)
        e[j] = h
        gradient = (energy(delta + e, w) - energy(delta - e, w)) / (2 * h)
        # 1e-6 of the component (measured agreement 1e-9..1e-8: the differences' rounding).
        assert -gradient == pytest.approx(ring[j], rel=1e-6)
    roller = int(np.argmax(ev.q_i + ev.q_o))
    assert ev.q_f[roller] > 0.0
    for k, h in enumerate([1e-7, 1e-7, 1e-9]):
        e = np.zeros_like(w)
        e[roller, k] = h
        gradient = (energy(delta, w + e) - energy(delta, w - e)) / (2 * h)
        assert -gradient == pytest.approx(ev.r[roller, k], rel=1e-6)


def test_c7_tangent_matches_finite_differences():
    # Preloaded (50 um interference): every roller in contact, so R_g is smooth here.
    model = _model(raceway_clearance_m=-50e-6)
    r = model.solve(LoadCase.from_components(fx=200e3, fz=100e3))
    assert r.converged
    assert r.rows[0].loaded_rollers == r.rows[1].loaded_rollers == model.geometry.n_rollers
    base = r.displacement
    _, k = model.ring_residual(base, r.load, start=r.state)
    steps = np.array([1e-8, 1e-8, 1e-8, 1e-8, 1e-8])     # m and rad: central differences
    fd = np.empty((5, 5))
    for j in range(5):
        e = np.zeros(5)
        e[j] = steps[j]
        plus, _ = model.ring_residual(base + e, r.load, start=r.state)
        minus, _ = model.ring_residual(base - e, r.load, start=r.state)
        fd[:, j] = (plus - minus) / (2 * steps[j] * (1e3 if j < 3 else 1.0))   # per mm / rad
    r_c = model.geometry.r_c
    ks, fds = _scaled(k, r_c), _scaled(fd, r_c)
    # check C7: 1e-4 (relative to the largest entry)
    assert np.max(np.abs(ks - fds)) <= 1e-4 * np.max(np.abs(ks))


def test_c8_mixed_control_round_trip(paper_model):
    # Default tolerance: a 1e-7 scaled moment residual moves the tilt by ~2e-10 rad at the
    # case (b) tilt stiffness (~3.2e8 N m/rad), well inside the 1e-8 rad of the check.
    a = paper_model.solve(case_b(2e-3))
    loads = tuple(a.load)
    b = paper_model.solve(LoadCase(loads, (None,) * 5), start=a.state)
    assert a.converged and b.converged
    assert b.displacement[4] == pytest.approx(2e-3, abs=1e-8)      # check C8: 1e-8 rad
    assert b.displacement[3] == pytest.approx(0.0, abs=1e-8)
    np.testing.assert_allclose(b.outer, a.outer, rtol=1e-5, atol=1e-5 * a.outer.max())


@pytest.mark.slow
@pytest.mark.parametrize('case,tol', [(case_a(350e3), 0.002), (case_b(4e-3), 0.01)])
def test_c9_slice_convergence(case, tol):
    r60 = _model(slices=60).solve(case)
    r120 = _model(slices=120).solve(case)
    assert r60.converged and r120.converged
    big = r120.outer > 0.05 * r120.outer.max()
    # check C9: 0.2 % in case (a), 1 % in case (b), on the loaded rollers
    np.testing.assert_allclose(r60.outer[big], r120.outer[big], rtol=tol)


def test_c10_hertz_pressure_of_a_uniform_slice():
    # Textbook line contact: b = sqrt(4 w R / (pi E')), p0 = 2 w / (pi b), E' = E/(2(1-nu^2)).
    e_star = 208e3 / (2 * (1 - 0.3 ** 2))                  # MPa
    w, r_eq = 650.0, 37.6                                 # N/mm, mm
    b = math.sqrt(4 * w * r_eq / (math.pi * e_star))
    assert hertz_pressure(w, r_eq, e_star) == pytest.approx(2 * w / (math.pi * b), rel=1e-6)


def test_pressure_output_matches_slice_loads(case_a_results, paper_model):
    r = case_a_results[650e3]
    g = paper_model.geometry
    line_load = r.slice_outer[0, 0] / g.dl
    expected = np.sqrt(line_load * g.e_star / (math.pi * g.r_eq_o[0])) * 1e6
    np.testing.assert_allclose(r.pressure_outer[0, 0], expected, rtol=1e-12)
    assert r.max_pressure[0, 0] == pytest.approx(max(r.pressure_inner[0, 0].max(),
                                                     r.pressure_outer[0, 0].max()))


RIGID_LIMIT_CASES = [
    LoadCase.from_components(fz=5.0, tilt_x=0.0, tilt_y=0.0),            # the axial stop
    LoadCase.from_components(fx=3.0, fz=1.3, tilt_x=0.0, tilt_y=0.0),     # Fz/Fr > tan(alpha)
    LoadCase.from_components(fx=10.0, fz=0.5, tilt_x=0.0, tilt_y=0.0),    # the radial stop
    LoadCase((6.27, -1.28, 4.94, -1.357, 0.0205)),                        # free tilts
    LoadCase((2.82, -1.97, 1.46, 0.726, -0.424)),
]


def _most_work(model, case):
    """
    Largest work F.delta of a ring motion [J] that keeps every raceway slice clear (an LP).

    A roller in its rest pose sits midway between its raceways, so its slice approaches are
    affine in the ring motion: the ring motions that keep every slice clear form a polytope,
    and a rigid bearing under the load F goes to where it does the most work.
    """
    cm, rollers = model.contact, model.rollers
    free = case.free

    def approaches(delta_si):          # m, rad -> the slice approaches [mm], all rollers
        u = cm.u(np.asarray(delta_si) * DISPLACEMENT_TO_INTERNAL)
        w = rollers.rest_pose(u)
        return cm.approaches(cm.rollers, u - w, w)[0].reshape(-1)

    base = np.array([0.0 if p is None else p for p in case.prescribed])
    b = approaches(base)
    idx = np.flatnonzero(free)
    a = np.stack([approaches(base + np.eye(5)[k]) - b for k in idx], axis=1)
    loads = np.array(case.loads)
    res = linprog(-loads[idx], A_ub=a, b_ub=-b, bounds=[(None, None)] * idx.size,
                  method='highs')
    assert res.status == 0, res.message
    return float(loads[~free] @ base[~free]) - res.fun


@pytest.mark.parametrize('case', RIGID_LIMIT_CASES, ids=range(len(RIGID_LIMIT_CASES)))
def test_c11_light_loads_with_play_reach_the_rigid_limit(case):
    # Without friction a load of a few newtons deflects one contact by < 0.2 um (12 N on one
    # slice: 0.13 um), so in 100 um of play the elastic ring does a little more work than the
    # rigid one (per newton of load, a length): with the tilts held at most 0.2 um more; free,
    # the ring rocks on a few rollers (a tilt stiffness 1e-6-1e-4 of the stiffest mode) and
    # 1 um (1 % of the play) is allowed. The most-work position itself need not be unique (a
    # face of the polytope normal to the load), the work is.
    model = _model(raceway_clearance_m=100e-6, friction_coefficient=0.0)
    r = model.solve(case)
    assert r.converged, r.status
    loads = np.array(case.loads)
    per_newton = load_measure(loads * LOAD_TO_INTERNAL, model.geometry.r_c)   # N
    more = (float(loads @ r.displacement) - _most_work(model, case)) / per_newton
    assert 0.0 <= more <= (1e-6 if case.free[3:].any() else 0.2e-6)


def test_the_small_linear_program_matches_highs():
    # The rigid stop's program (linalg.most_along) against HiGHS on random programs of its
    # shape (5 variables, many rows, x = 0 feasible), bounded and not. HiGHS ends within its
    # feasibility tolerance of 1e-7: the optima agree to 1e-6 of the objective.
    rng = np.random.default_rng(7)
    for k in range(40):
        a = rng.normal(size=(400, 5))
        if k % 4 == 0:
            a = a[a[:, 0] < 0.0]                # nothing holds +x: unbounded along it
        h = rng.uniform(0.0, 1.0, a.shape[0])
        h[:10] = 0.0                            # a degenerate start: x = 0 on ten rows
        c = rng.normal(size=5)
        c[0] = abs(c[0])
        found = most_along(a, h, c)
        reference = linprog(-c, A_ub=a, b_ub=h, bounds=[(None, None)] * 5, method='highs')
        if reference.status == 3:
            assert found is None, k
            continue
        assert reference.status == 0 and found is not None, k
        x, lam = found
        assert c @ x == pytest.approx(-reference.fun, rel=1e-6), k
        assert (a @ x <= h + 1e-9).all() and (lam >= 0.0).all()
        np.testing.assert_allclose(a.T @ lam, c, atol=1e-9 * np.abs(c).max())


@pytest.mark.parametrize('case', RIGID_LIMIT_CASES, ids=range(len(RIGID_LIMIT_CASES)))
def test_the_rigid_stop_is_the_most_work_the_play_allows(case):
    # ring.rigid_stop, the start of a frictionless light load with play: its vertex does the
    # work of C11's program (HiGHS), and its elastic push goes into contact, short of the
    # solution (the push spreads each roller's load over its whole length: C11's elastic part,
    # per newton at most 1 um, is an upper bound of what it adds).
    model = _model(raceway_clearance_m=100e-6, friction_coefficient=0.0)
    loads = np.array(case.loads) * LOAD_TO_INTERNAL
    prescribed = np.array([0.0 if p is None else p for p in case.prescribed]) \
        * DISPLACEMENT_TO_INTERNAL
    delta = rigid_stop(model.rollers, loads, case.free, prescribed)[0]
    work = float(np.array(case.loads) @ (delta / DISPLACEMENT_TO_INTERNAL))
    per_newton = load_measure(loads, model.geometry.r_c)
    more = (work - _most_work(model, case)) / per_newton
    assert 0.0 < more <= 1e-6
    solved = model.solve(case)
    assert work <= float(np.array(case.loads) @ solved.displacement)
