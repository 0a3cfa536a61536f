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

"""More bearings on one solver: one tapered row, a pair of single tapered bearings, a CRB."""

import csv
import math

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from tdirb_ros.bag_replay import TYPESTORE
from tdirb_ros.cli import main
from tdirb_ros.core import BearingConfig, BearingModel, ConfigError, InputError, LoadCase, \
    SolverOptions, SolveStatus
from tdirb_ros.core.config import load_config, PRESETS
from tdirb_ros.core.life import life_from_sums, LifeModel
from tdirb_ros.health import ERROR
from tdirb_ros.messages import WrenchSample
from tdirb_ros.monitor import MonitorCore
from tdirb_ros.settings import MonitorSettings
from tools.bagtools import Sample, START_NS, write_bag
from tools.robustness import crb_cases, CRB_CELLS, outer_ring_imbalance, sweep

# The paper's row 1 as one row: the same stiffness law and friction as the TDIRB.
PAPER_ROW = {'bearing_type': 'trb', 'stiffness_law': 'palmgren', 'friction_coefficient': 0.2}
TIGHT = SolverOptions(tolerance=1e-11, stall_tolerance=1e-11)


@pytest.mark.parametrize('fx, fz', [(200e3, 500e3), (400e3, 800e3)])
def test_one_row_reproduces_row_1_of_the_tdirb_when_row_2_is_unloaded(paper_model, fx, fz):
    # Tilts held at zero, so the rows' axial positions do not enter; +Fz presses row 1 only.
    case = LoadCase.from_components(fx=fx, fz=fz, tilt_x=0.0, tilt_y=0.0)
    two = paper_model.solve(case, options=TIGHT)
    one = BearingModel(BearingConfig().with_overrides(PAPER_ROW)).solve(case, options=TIGHT)
    assert two.converged and one.converged
    assert two.outer[1].max() == 0.0 and two.inner[1].max() == 0.0       # row 2 unloaded
    # Each solve balances its rollers to 1e-8 F_ref (the roller tolerance): the two agree to
    # twice that (measured 0.5-0.8e-8 F_ref); pressures and displacements to 2e-7 relative
    # (measured up to 8e-8 and 3e-8).
    f_ref = math.hypot(fx, fz)
    for name in ('inner', 'outer', 'flange'):
        assert getattr(one, name).shape == (1, 40)
        assert np.abs(getattr(one, name)[0] - getattr(two, name)[0]).max() <= 2e-8 * f_ref
    assert one.max_pressure[0] == pytest.approx(two.max_pressure[0], rel=2e-7)
    assert one.displacement[:3] == pytest.approx(two.displacement[:3], rel=2e-7, abs=1e-12)


def test_a_pair_at_twice_the_row_offset_is_the_tdirb_itself(paper_model):
    pair = BearingModel(BearingConfig().with_overrides({
        'bearing_type': 'trb_pair', 'pair_spacing_m': 0.2, 'stiffness_law': 'palmgren',
        'friction_coefficient': 0.2}))
    case = LoadCase.from_components(fx=1090e3, fz=550e3, mx=0.0, my=0.0)
    a, b = pair.solve(case), paper_model.solve(case)
    assert np.array_equal(a.outer, b.outer) and np.array_equal(a.displacement, b.displacement)


def test_the_catalogue_front_end_gives_the_same_bearing_circle():
    paper = BearingModel().geometry
    catalogue = BearingModel(BearingConfig().with_overrides({
        'roller_diameter_m': paper.d_m * 1e-3, 'pitch_diameter_m': 2 * paper.r_c * 1e-3}))
    g = catalogue.geometry
    for name in ('r_c', 'd_m', 'h_d', 'r_im', 'r_om', 'l_we', 'alpha_m'):
        assert getattr(g, name) == pytest.approx(getattr(paper, name), rel=1e-12), name
    # The roller is taken as long as its effective length (the paper's is 5 % longer).
    assert g.roller_length == pytest.approx(g.l_we, rel=1e-12)


@pytest.mark.parametrize('overrides, words', [
    ({'bearing_type': 'trb', 'row_offset_m': 0.2}, 'row_offset_m = 0.2 does not belong'),
    ({'bearing_type': 'trb', 'arrangement': 'O'}, "arrangement = 'O' does not belong"),
    ({'pair_spacing_m': 1.0}, 'pair_spacing_m = 1.0 does not belong'),
    ({'bearing_type': 'trb_pair'}, 'pair_spacing_m is required'),
    ({'roller_diameter_m': 0.08}, 'needs both roller_diameter_m and pitch_diameter_m'),
    ({'roller_diameter_m': 0.08, 'pitch_diameter_m': 1.1, 'roller_large_diameter_m': 0.09},
     'roller_large_diameter_m is derived'),
    ({'bearing_type': 'crb'}, 'given catalogue-style'),
    ({'bearing_type': 'crb', 'roller_diameter_m': 0.009, 'pitch_diameter_m': 0.0435,
      'flange_gap_m': 1e-5}, 'flange_gap_m = 1e-05 does not belong'),
    ({'bearing_type': 'crb', 'roller_diameter_m': 0.009, 'pitch_diameter_m': 0.0435,
      'inner_raceway_angle_deg': 5.0}, 'has no raceway or roller angles'),
    ({'inner_raceway_angle_deg': 0.0}, 'needs an angle above 0'),
    ({'diametral_clearance_m': 1e-5}, 'diametral_clearance_m = 1e-05 does not belong'),
    ({'bearing_type': 'nrb'}, 'is not one of tdirb, trb, trb_pair, crb'),
])
def test_keys_that_do_not_belong_to_the_type_are_refused(overrides, words):
    with pytest.raises(ConfigError, match=words):
        BearingConfig().with_overrides(overrides)


def test_each_type_starts_from_its_own_defaults():
    for kind, extra in (('trb', {}), ('trb_pair', {'pair_spacing_m': 1.0})):
        config = BearingConfig().with_overrides({'bearing_type': kind, **extra})
        assert (config.stiffness_law, config.friction_coefficient) == ('iso', 0.0)
        kept = BearingConfig().with_overrides({'bearing_type': kind, **extra,
                                               'friction_coefficient': 0.1})
        assert kept.friction_coefficient == 0.1
    assert BearingConfig().friction_coefficient == 0.2           # the TDIRB unchanged


@pytest.mark.parametrize('case, words', [
    (LoadCase.from_components(fx=300e3, fz=200e3, my=1e3), 'no tilt support'),
    (LoadCase.from_components(fx=300e3, fz=-200e3, tilt_x=0.0, tilt_y=0.0), 'towards \\+z'),
    (LoadCase.from_components(fx=300e3, tilt_x=0.0, tilt_y=0.0), 'Fz = 0 N'),
    # 300 kN radial: at least 300 kN x tan(12.5 deg) = 66.5 kN axial, whatever the load zone.
    (LoadCase.from_components(fx=300e3, fz=60e3, tilt_x=0.0, tilt_y=0.0), 'Fr tan\\(alpha_o'),
])
def test_a_single_row_refuses_a_dof_without_stiffness(case, words):
    model = BearingModel(BearingConfig().with_overrides({'bearing_type': 'trb'}))
    with pytest.raises(InputError, match=words):
        model.solve(case)


def test_a_single_row_solves_with_z_prescribed_or_pressed_and_stays_balanced():
    model = BearingModel(BearingConfig().with_overrides({'bearing_type': 'trb'}))
    pressed = model.solve(LoadCase.from_components(fx=300e3, fz=200e3, tilt_x=0.0,
                                                   tilt_y=1e-3))
    held = model.solve(LoadCase.from_components(fx=300e3, z=pressed.displacement[2],
                                                tilt_x=0.0, tilt_y=1e-3))
    assert pressed.converged and held.converged
    assert outer_ring_imbalance(model, pressed) <= 1e-5
    # Holding z where +Fz put it gives back that Fz (the same equilibrium).
    assert held.load[2] == pytest.approx(200e3, rel=1e-5)
    assert len(pressed.rows) == 1 and pressed.rows[0].max_load > 0.0


def test_life_of_a_single_row_is_rated_as_one_row():
    one = BearingModel(BearingConfig().with_overrides(PAPER_ROW))
    two = BearingModel()
    life_one, life_two = LifeModel(one), LifeModel(two)
    # ISO 281: C_r grows with i^(7/9) for i rows of the same rollers.
    assert life_two.ratings.C_r / life_one.ratings.C_r == pytest.approx(2 ** (7 / 9), rel=1e-12)
    result = one.solve(LoadCase.from_components(fx=300e3, fz=400e3, tilt_x=0.0, tilt_y=0.0))
    life = life_one.evaluate(result, 12.1)
    assert len(life.rows) == 1 and math.isfinite(life.L10r_Mrev) and life.S0 > 0.0


def test_the_node_core_reports_a_refused_dof_as_an_error_naming_it():
    model = BearingModel(BearingConfig().with_overrides({'bearing_type': 'trb'}))
    core = MonitorCore(model, MonitorSettings(tilt_source='wrench'))
    outcome = core.process(WrenchSample(0, 'bearing', (300e3, 0.0, 200e3, 0.0, 0.0), 0.0, None),
                           None)
    statuses = outcome.statuses
    assert outcome.result is None and [s.level for s in statuses] == [ERROR, ERROR]
    assert 'no tilt support' in statuses[-1].message


@pytest.mark.parametrize('name', sorted(PRESETS))
def test_every_preset_loads_and_solves(name):
    model = BearingModel(load_config(PRESETS[name]))
    case = LoadCase.from_components(fx=5e3, fy=1e3) if model.config.bearing_type == 'crb' \
        else LoadCase.from_components(fx=300e3, fz=200e3, tilt_x=0.0, tilt_y=0.0)
    result = model.solve(case)
    assert result.converged, result.status
    assert outer_ring_imbalance(model, result) <= 1e-5


# ------------------------------------------------------------------ cylindrical roller bearing
def _crb(**overrides):
    return BearingModel(load_config('crb_n305_example', overrides))


def iso_two_dof(config, fx, my):
    """
    Solve the ISO/TS 16281 2-DOF model of a single-row CRB (written here: the independent check).

    Unknowns: radial displacement d [mm] along x and tilt g [rad] about y. With each roller
    halfway between equally profiled rings, slice k of roller j (azimuth psi_j, position s_k
    along the roller, +z) has the total approach (d + g s_k) cos psi_j - s_d/2 - 2 h(s_k) and
    carries c_s <approach>^(10/9), c_s = 35948 L_we^(8/9) / n_s; Fx = sum q cos psi and
    My = sum q s_k cos psi (N, N mm). Returns (d, g, slice loads (Z, n_s) [N]).
    """
    model = BearingModel(config)
    g_ = model.geometry
    z, n_s, l_we = config.rollers_per_row, config.slices, g_.l_we
    psi = 2.0 * np.pi * np.arange(z) / z
    s_k = -0.5 * l_we + (np.arange(n_s) + 0.5) * l_we / n_s
    drop = 2.0 * g_.h_k                                   # the profile at both contacts
    play = 0.5 * (config.diametral_clearance_m or 0.0) * 1e3
    c_s = 35948.0 * l_we ** (8.0 / 9.0) / n_s
    cos = np.cos(psi)[:, None]

    def loads(x):
        approach = (x[0] + x[1] * s_k) * cos - play - drop
        q = c_s * np.maximum(approach, 0.0) ** (10.0 / 9.0)
        k = c_s * 10.0 / 9.0 * np.maximum(approach, 0.0) ** (1.0 / 9.0)
        residual = np.array([(q * cos).sum() - fx, (q * s_k * cos).sum() - my * 1e3])
        jac = np.array([[(k * cos * cos).sum(), (k * cos * cos * s_k).sum()],
                        [(k * cos * cos * s_k).sum(), (k * cos * cos * s_k ** 2).sum()]])
        return residual, jac, q

    x = np.array([play + 0.01, 0.0])
    for _ in range(200):
        residual, jac, q = loads(x)
        if np.abs(residual).max() < 1e-10 * fx:
            return x[0], x[1], q
        step = np.linalg.solve(jac, -residual)
        x = x + step * min(1.0, 0.005 / max(abs(step[0]), 1e-300))     # 5 um at a time
    raise AssertionError('the 2-DOF check itself did not converge')


@pytest.mark.parametrize('overrides, fx, my', [
    ({}, 1e3, 0.0),                                   # the published case: one roller loaded
    ({}, 10e3, 0.0),
    ({}, 10e3, 5.0),
    ({}, 6e3, -3.0),
    ({'crown_profile': 'iso_log', 'diametral_clearance_m': 0.0}, 15e3, 8.0),
])
def test_a_crb_reproduces_the_iso_two_dof_model(overrides, fx, my):
    model = _crb(**overrides)
    d, g, q = iso_two_dof(model.config, fx, my)
    r = model.solve(LoadCase.from_components(fx=fx, my=my, y=0.0, tilt_x=0.0), options=TIGHT)
    assert r.converged, r.status
    peak = r.outer.max()
    assert np.abs(r.inner[0] - q.sum(axis=1)).max() <= 1e-5 * peak
    assert np.abs(r.outer[0] - q.sum(axis=1)).max() <= 1e-5 * peak
    assert r.displacement[0] * 1e3 == pytest.approx(d, rel=1e-5)
    assert r.displacement[4] == pytest.approx(g, rel=1e-5, abs=1e-12)
    loaded = r.outer[0] > 0.0
    half = 0.5 * g * np.cos(r.azimuth)             # each roller takes half the ring's tilt
    assert np.abs(r.roller_tilt[0][loaded] - half[loaded]).max() <= 1e-5 * max(abs(g), 1e-9)
    assert r.displacement[2] == 0.0 and r.controlled[2]          # z held: no rib


def test_a_crb_mirrors_under_plus_and_minus_my():
    model = _crb()
    plus = model.solve(LoadCase.from_components(fx=8e3, my=4.0, y=0.0, tilt_x=0.0))
    minus = model.solve(LoadCase.from_components(fx=8e3, my=-4.0, y=0.0, tilt_x=0.0))
    assert plus.converged and minus.converged
    assert minus.displacement[4] == pytest.approx(-plus.displacement[4], rel=1e-6)
    np.testing.assert_allclose(minus.slice_outer, plus.slice_outer[:, :, ::-1], rtol=1e-6,
                               atol=1e-9 * plus.outer.max())


@pytest.mark.parametrize('degrees', [60.0, 120.0, -60.0, 180.0])
def test_the_load_direction_follows_atan2_of_the_load(degrees):
    angle = math.radians(degrees)
    r = _crb().solve(LoadCase.from_components(fx=5e3 * math.cos(angle),
                                              fy=5e3 * math.sin(angle)))
    assert r.converged, r.status
    assert math.degrees(r.rows[0].max_load_azimuth) == pytest.approx(degrees % 360.0, abs=1e-9)


def test_a_crb_refuses_an_axial_load_and_says_when_a_free_dof_has_no_stiffness():
    model = _crb()
    with pytest.raises(InputError, match='no axial load'):
        model.solve(LoadCase.from_components(fx=1e3, fz=10.0))
    # The published case with y and tilt_x free: one roller loaded holds neither.
    free = model.solve(LoadCase.from_components(fx=1e3))
    assert free.status is SolveStatus.NO_STIFFNESS and not free.converged


@pytest.mark.parametrize('name, overrides', CRB_CELLS, ids=[n for n, _ in CRB_CELLS])
def test_crb_seeded_sweep_converges_balanced_and_bounded(name, overrides):
    stats = sweep(overrides, crb_cases(20), preset='crb_n305_example')
    assert stats.failed == 0, stats.statuses
    assert max(stats.imbalance) <= 1e-5 and max(stats.evaluations) <= 300


def test_life_of_a_crb_holds_the_rating_identities_at_one_row():
    model = _crb(crown_profile='none', diametral_clearance_m=0.0)
    life = LifeModel(model)
    assert life.rows == 1 and life.ratings.C_r == 31500.0            # the catalogue value
    # A load uniform along the roller and equal on all rollers: L = (Q_c / Q_e)^4 exactly.
    q = 56.7
    slices = np.full((1, 6, 40), q)
    parts = life.contributions(slices, slices, np.ones(40))
    for k, q_c in ((0, life.ratings.Q_ci), (1, life.ratings.Q_ce)):
        expected = (q_c / (40 * q)) ** 4
        assert life_from_sums(parts[0, k].sum()) == pytest.approx(expected, rel=1e-12)
    # The printed equivalents give the raceway and row lives (as the TS reports print them).
    out = life.evaluate(model.solve(LoadCase.from_components(fx=8e3, my=2.0, y=0.0,
                                                             tilt_x=0.0)), 1500.0)
    (row,) = out.rows
    r = life.ratings
    assert row.inner.L10r_Mrev == pytest.approx((r.Q_ci / row.Q_e_inner_N) ** 4, rel=1e-9)
    s = (row.Q_e_inner_N / r.Q_ci) ** 4.5 + (row.Q_e_outer_N / r.Q_ce) ** 4.5
    assert row.L10r_Mrev == pytest.approx(life_from_sums(s), rel=1e-9)
    assert out.L10r_Mrev == pytest.approx(row.L10r_Mrev, rel=1e-12)


@pytest.mark.parametrize('preset, wrench, tilt', [
    ('crb_n305_example', (6e3, 1.5e3, 0.0, 2.0, -1.0, 0.0), None),
    ('trb_pair_example', (400e3, 0.0, 150e3, 0.0, 60e3, 0.0), None),
    ('paper_tdirb', (1090e3, 0.0, 350e3, 0.0, 0.0, 0.0), (0.0, 1e-3)),
])
def test_replay_takes_any_preset_with_one_table_row_and_status_per_row(tmp_path, preset,
                                                                       wrench, tilt):
    samples = [Sample(START_NS + k * 50_000_000, wrench, tilt) for k in range(10)]
    write_bag(tmp_path / 'in', samples)
    table = tmp_path / 'wrenches.csv'
    assert main(['replay', str(tmp_path / 'in'), '-o', str(tmp_path / 'out'), '--config',
                 preset, '--table', str(table)]) == 0
    with open(table, newline='') as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 10 and all(r['converged'] == 'True' for r in rows)
    n_rows = BearingModel(load_config(preset)).geometry.n_rows
    # The layout keeps both row columns; a one-row bearing leaves row 2's empty.
    assert all((r['row2_max_load_n'] == '') == (n_rows == 1) for r in rows)
    with Reader(tmp_path / 'out') as reader:
        conns = [c for c in reader.connections if c.topic == '/diagnostics']
        names = {s.name.rsplit(': ', 1)[-1] for _, _, raw in reader.messages(connections=conns)
                 for s in TYPESTORE.deserialize_cdr(raw, conns[0].msgtype).status}
    assert {f'row {k}' for k in range(1, n_rows + 1)} <= names and f'row {n_rows + 1}' not in names


def test_a_crown_table_is_interpolated_to_the_slices_from_yaml_or_csv(tmp_path):
    # The ISO log crown of the N305 rollers tabulated at the slice centres gives it back (to
    # rounding); a straight taper is linear between its two points.
    reference = _crb(crown_profile='iso_log').geometry
    s = reference.s_k * 1e-3
    points = [[float(a), float(b)] for a, b in zip(s, reference.h_k * 1e-3)]
    table = _crb(crown_profile='table', crown_table=points).geometry
    assert np.abs(table.h_k - reference.h_k).max() <= 1e-15
    edge = 0.5 * reference.l_we * 1e-3
    taper = _crb(crown_profile='table', crown_table=[[-edge, 0.0], [edge, 2e-6]]).geometry
    np.testing.assert_allclose(taper.h_k * 1e-3, 1e-6 * (1.0 + s / edge), rtol=1e-12)
    (tmp_path / 'crown.csv').write_text('s_m,drop_m\n' + '\n'.join(f'{a!r},{b!r}'
                                                                   for a, b in points))
    (tmp_path / 'crb.yaml').write_text(PRESETS['crb_n305_example'].read_text().replace(
        "crown_profile: 'none'", "crown_profile: 'table'\ncrown_table: crown.csv"))
    assert np.array_equal(BearingModel(load_config(tmp_path / 'crb.yaml')).geometry.h_k,
                          table.h_k)


@pytest.mark.parametrize('table, words', [
    ([[-0.001, 0.0], [0.001, 0.0]], 'but the slice centres reach'),
    ([[0.01, 0.0], [-0.01, 0.0]], 'must increase strictly'),
    ([[-0.01, 0.0], [0.01, 'x']], 'pairs \\[s, drop\\] of numbers'),
    ([[-0.01, 0.0], [0.01, 0.1]], 'drops must lie in'),
])
def test_a_bad_crown_table_is_refused(table, words):
    with pytest.raises(ConfigError, match=words):
        _crb(crown_profile='table', crown_table=table)


def test_a_pairs_axial_end_play_is_the_float_between_its_bearings():
    # Centred, the shaft floats e_a/2 either way before a bearing's rollers touch; beyond,
    # each bearing deflects as it would without play.
    held = {'tilt_x': 0.0, 'tilt_y': 0.0, 'x': 0.0, 'y': 0.0}
    tight = BearingModel(load_config('trb_pair_example'))
    play = BearingModel(load_config('trb_pair_example', {'axial_end_play_m': 200e-6}))
    for fz in (1e3, -1e3):
        deflection = tight.solve(LoadCase.from_components(fz=fz, **held)).displacement[2]
        moved = play.solve(LoadCase.from_components(fz=fz, **held)).displacement[2]
        assert moved == pytest.approx(deflection + math.copysign(100e-6, fz), rel=1e-6)
    with pytest.raises(ConfigError, match='not both'):
        load_config('trb_pair_example', {'axial_end_play_m': 1e-4, 'raceway_clearance_m': 1e-5})
    with pytest.raises(ConfigError, match='axial_end_play_m = 0.0001 does not belong'):
        BearingConfig().with_overrides({'axial_end_play_m': 1e-4})


def test_a_double_row_crb_carries_a_moment_its_rows_share():
    one = _crb(diametral_clearance_m=0.0, crown_profile='iso_log')
    two = _crb(diametral_clearance_m=0.0, crown_profile='iso_log', rows=2, row_offset_m=0.01)
    assert two.geometry.n_rows == 2 and LifeModel(two).rows == 2
    # A radial load alone: each row takes half, as one row takes half the load.
    a = two.solve(LoadCase.from_components(fx=10e3, fy=2e3))
    b = one.solve(LoadCase.from_components(fx=5e3, fy=1e3))
    assert a.converged and b.converged
    np.testing.assert_allclose(a.outer, np.vstack([b.outer, b.outer]), rtol=1e-6,
                               atol=1e-6 * b.outer.max())
    # A moment loads the rows unequally, mirrored by its sign.
    plus = two.solve(LoadCase.from_components(fx=10e3, my=30.0))
    minus = two.solve(LoadCase.from_components(fx=10e3, my=-30.0))
    assert plus.rows[0].max_load > plus.rows[1].max_load
    assert minus.rows[0].max_load == pytest.approx(plus.rows[1].max_load, rel=1e-6)
    with pytest.raises(ConfigError, match='overlap'):
        _crb(rows=2, row_offset_m=0.005)
    with pytest.raises(ConfigError, match='has 1'):
        BearingConfig().with_overrides({'bearing_type': 'trb', 'rows': 2})


def test_a_single_trb_takes_the_end_play_of_its_pair():
    # Each bearing of a pair with end play e_a has the per-contact play of that pair.
    pair = BearingModel(BearingConfig().with_overrides({
        'bearing_type': 'trb_pair', 'pair_spacing_m': 0.8, 'axial_end_play_m': 200e-6}))
    single = BearingModel(BearingConfig().with_overrides({'bearing_type': 'trb',
                                                          'axial_end_play_m': 200e-6}))
    assert single.geometry.clearance == pytest.approx(pair.geometry.clearance, rel=1e-12)


def test_plot_and_duty_take_a_one_row_preset(tmp_path, capsys):
    out = tmp_path / 'plots'
    assert main(['plot', '--config', 'crb_n305_example', '--fx', '5e3', '--fy', '1e3',
                 '-o', str(out)]) == 0
    assert {p.name for p in out.iterdir()} >= {'load_vs_azimuth.png', 'load_zone_polar.png'}
    duty = tmp_path / 'duty.csv'
    duty.write_text('fx,fy,time_share\n5e3,1e3,0.7\n12e3,0,0.3\n')
    assert main(['duty', str(duty), '--config', 'crb_n305_example', '--speed-rpm', '1500',
                 '-o', str(tmp_path / 'duty_out.csv')]) == 0
    with open(tmp_path / 'duty_out.csv', newline='') as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2
    assert all(r['converged'] == 'True' and float(r['L10r_Mrev']) > 0.0 for r in rows)
