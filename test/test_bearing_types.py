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

"""More bearings on one solver: a single tapered row, a pair of single tapered bearings."""

import math

import numpy as np
import pytest

from tdirb_ros.core import BearingConfig, BearingModel, ConfigError, InputError, LoadCase, \
    SolverOptions
from tdirb_ros.core.config import load_config, PRESETS
from tdirb_ros.core.life import LifeModel
from tdirb_ros.health import ERROR
from tdirb_ros.messages import WrenchSample
from tdirb_ros.monitor import MonitorCore
from tdirb_ros.settings import MonitorSettings
from tools.robustness import outer_ring_imbalance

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
    ({'bearing_type': 'trb', 'row_offset_m': 0.2}, 'row_offset_m does not belong'),
    ({'bearing_type': 'trb', 'arrangement': 'O'}, 'arrangement does not belong'),
    ({'pair_spacing_m': 1.0}, 'pair_spacing_m does not belong'),
    ({'bearing_type': 'trb_pair'}, 'pair_spacing_m is required'),
    ({'roller_diameter_m': 0.08}, 'needs both roller_diameter_m and pitch_diameter_m'),
    ({'roller_diameter_m': 0.08, 'pitch_diameter_m': 1.1, 'roller_large_diameter_m': 0.09},
     'roller_large_diameter_m is derived'),
    ({'bearing_type': 'crb'}, 'is not one of tdirb, trb, trb_pair'),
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
    result = model.solve(LoadCase.from_components(fx=300e3, fz=200e3, tilt_x=0.0, tilt_y=0.0))
    assert result.converged, result.status
    assert outer_ring_imbalance(model, result) <= 1e-5
