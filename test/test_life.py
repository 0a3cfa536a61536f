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

"""Life, static safety and damage: ISO/TS 16281:2008 against the reference values, Miner exact."""

import json
import math

from conftest import case_a, case_b
import numpy as np
import pytest

from tdirb_ros.cli import main
from tdirb_ros.core import BearingConfig, BearingModel, InputError
from tdirb_ros.core.life import (config_hash, DamageAccumulator, edge_factors, fc_factor,
                                 life_from_sums, LifeModel, raceway_ratings, STANDARD)

RPM = 12.1


@pytest.fixture(scope='module')
def life(paper_model):
    return LifeModel(paper_model)


def test_ratings_of_the_paper_bearing(life):
    # Reference values of the life specification (the same formulas, computed independently).
    r = life.ratings
    assert r.gamma == pytest.approx(0.071562, abs=1e-6)
    assert r.f_c == pytest.approx(79.51, abs=0.01)
    assert r.C_r == pytest.approx(13.51e6, rel=5e-4) and r.C_r_source == 'ISO 281 computed'
    assert r.C_0r == pytest.approx(41.0e6, rel=2e-3)
    assert r.Q_ci == pytest.approx(704.2e3, rel=2e-4)
    assert r.Q_ce == pytest.approx(851.8e3, rel=2e-4)
    assert r.q_ci == pytest.approx(49.99e3, rel=2e-4)
    assert r.q_ce == pytest.approx(60.46e3, rel=2e-4)


def test_raceway_ratings_match_a_published_report():
    # C = 32 500 N, Z = 13, gamma = 0.19232: Romax prints Q_ci 8165.4 N and Q_ce 13 681.3 N.
    q_ci, q_ce = raceway_ratings(32500.0, 13, 1, 1.0, 0.19232)
    assert q_ci == pytest.approx(8165.3, abs=0.2) and q_ce == pytest.approx(13681.8, abs=0.6)


def test_table_7_interpolates_and_refuses_outside_it():
    assert fc_factor(0.075) == pytest.approx(0.5 * (79.2 + 81.2))
    with pytest.raises(InputError, match='Table 7'):
        fc_factor(0.35)


def test_edge_factors():
    f = edge_factors(30)
    assert f[0] == f[-1] == pytest.approx(2.328, abs=1e-3)
    assert f[1] == pytest.approx(1.127, abs=1e-3) and f[2] == pytest.approx(1.064, abs=1e-3)
    odd = edge_factors(31)
    assert odd[15] == 1.0 and np.all(np.isfinite(odd))      # the centre lamina: exactly 1


def test_a_uniform_load_gives_the_rating_identity(life):
    # A load uniform along the roller and equal on all rollers: L = (Q_c / Q_e)^4 exactly.
    q = 1234.5
    slices = np.full((2, 40, 30), q)
    parts = life.contributions(slices, slices, np.ones(30))
    roller_load = 30 * q
    for k, q_c in ((0, life.ratings.Q_ci), (1, life.ratings.Q_ce)):
        expected = (q_c / roller_load) ** 4
        assert life_from_sums(parts[0, k].sum()) == pytest.approx(expected, rel=1e-12)


def test_the_equivalent_loads_give_the_row_lives(paper_model, life):
    # Defined as TS reports print them: L_i = (Q_ci / Q_ei)^4, and a row's life is
    # ((Q_ei / Q_ci)^4.5 + (Q_ee / Q_ce)^4.5)^(-8/9); the bearing's by the 9/8 series rule.
    out = life.evaluate(paper_model.solve(case_a(350e3)), RPM)
    r = life.ratings
    for row in out.rows:
        assert row.inner.L10r_Mrev == pytest.approx((r.Q_ci / row.Q_e_inner_N) ** 4, rel=1e-9)
        s = (row.Q_e_inner_N / r.Q_ci) ** 4.5 + (row.Q_e_outer_N / r.Q_ce) ** 4.5
        assert row.L10r_Mrev == pytest.approx(life_from_sums(s), rel=1e-9)
    series = sum(row.L10r_Mrev ** (-9.0 / 8.0) for row in out.rows) ** (-8.0 / 9.0)
    assert out.L10r_Mrev == pytest.approx(series, rel=1e-9)


@pytest.mark.parametrize('fz, p_max, s0, l10r, no_edge, hours, rate', [
    (350e3, 1008.8e6, 15.72, 2818, 2900, 3.88e6, 2.577e-7),
    (650e3, 1080.9e6, 13.69, 1384, 1427, 1.91e6, 5.244e-7)])
def test_case_a_against_the_reference(paper_model, life, fz, p_max, s0, l10r, no_edge, hours,
                                      rate):
    # Tolerances of the life specification: L10r 2 %, p_max 0.5 %, S0 1 %, damage rate 2 %.
    out = life.evaluate(paper_model.solve(case_a(fz)), RPM)
    assert out.rows[0].inner.p_max_pa == pytest.approx(p_max, rel=5e-3)
    assert out.S0 == pytest.approx(s0, rel=1e-2)
    assert out.L10r_Mrev == pytest.approx(l10r, rel=2e-2)
    assert out.L10r_no_edge_Mrev == pytest.approx(no_edge, rel=2e-2)
    assert out.L10rh_h == pytest.approx(hours, rel=2e-2)
    assert out.damage_rate_per_h == pytest.approx(rate, rel=2e-2)
    assert out.eq60_valid and not out.end_lamina_loaded and out.standard == STANDARD


def test_case_b_against_the_reference(paper_model, life):
    # Information in the specification (eq. 60 invalid from 2 mrad); same tolerances.
    reference = {1: (1091e6, 13.4, 1407, 1478), 2: (1496e6, 7.15, 175, 198),
                 3: (1977e6, 4.09, 12.2, 21.9), 4: (2423e6, 2.73, 1.32, 4.23)}
    state = None
    for mrad, (p_max, s0, l10r, no_edge) in reference.items():
        result = paper_model.solve(case_b(mrad * 1e-3), start=state)
        state = result.state
        out = life.evaluate(result, RPM)
        assert out.p_max_pa == pytest.approx(p_max, rel=1e-2)
        assert out.S0 == pytest.approx(s0, rel=2e-2)
        assert out.L10r_Mrev == pytest.approx(l10r, rel=3e-2)
        assert out.L10r_no_edge_Mrev == pytest.approx(no_edge, rel=3e-2)
        assert out.eq60_valid == (mrad < 2)


def test_no_load_is_an_infinite_life_and_no_damage(paper_model, life):
    from tdirb_ros.core import LoadCase
    out = life.evaluate(paper_model.solve(LoadCase()), RPM)
    assert math.isinf(out.L10r_Mrev) and out.damage_rate_per_h == 0.0 and math.isinf(out.S0)
    assert out.to_dict()['L10r_Mrev'] is None


def test_a_catalogue_rating_replaces_the_computed_one(paper_model):
    model = BearingModel(BearingConfig().with_overrides({'dynamic_rating_n': 13.51e6 * 1.05}))
    base = LifeModel(paper_model).evaluate(paper_model.solve(case_a(350e3)), RPM)
    rated = LifeModel(model).evaluate(model.solve(case_a(350e3)), RPM)
    assert rated.C_r_source == 'catalogue'
    assert rated.L10r_Mrev / base.L10r_Mrev == pytest.approx(1.05 ** 4, rel=5e-3)


# ------------------------------------------------------------------ Miner
def test_miner_is_exact_for_a_constant_state():
    acc = DamageAccumulator()
    for k in range(3601):
        acc.add(k * 1_000_000_000, 1e-9, 2.0 * math.pi, True)
    assert acc.damage == pytest.approx(3600e-9, rel=1e-12)
    assert acc.revolutions == pytest.approx(3600.0, rel=1e-12)


def test_miner_step_and_duty_agree(paper_model, life, tmp_path, capsys):
    # 1 h at 1 Hz: 30 min at Fz 350 kN, then 30 min at 650 kN, 12.1 rpm: D = 3.910e-7.
    omega = RPM * 2.0 * math.pi / 60.0
    rates = {fz: life.evaluate(paper_model.solve(case_a(fz)), RPM).damage_rate_per_h / 3600.0
             for fz in (350e3, 650e3)}
    acc = DamageAccumulator()
    for k in range(3601):
        acc.add(k * 1_000_000_000, rates[350e3 if k < 1800 else 650e3], omega, True)
    exact = 1800.0 * (rates[350e3] + rates[650e3])
    assert acc.damage == pytest.approx(3.910e-7, rel=2e-2)
    assert acc.damage == pytest.approx(exact, rel=1e-3)       # one trapezoid across the step
    assert acc.revolutions == pytest.approx(726.0, rel=1e-9)
    cases = tmp_path / 'duty.csv'
    cases.write_text('fx,fz,tilt_x,tilt_y,hours\n1090e3,350e3,0,0,0.5\n1090e3,650e3,0,0,0.5\n')
    out = tmp_path / 'duty.json'
    assert main(['duty', str(cases), '-o', str(out)]) == 0
    duty = json.loads(out.read_text())
    # The duty cycle's L10r is the same Miner sum: D over the hour = revolutions / L10r.
    assert 726.0 / (duty['L10r_Mrev'] * 1e6) == pytest.approx(exact, rel=1e-9)
    assert sum(c['damage_share'] for c in duty['cases']) == pytest.approx(1.0)


def test_gaps_hold_and_time_running_backwards():
    acc = DamageAccumulator(max_gap_s=60.0)
    acc.add(0, 1e-9, 1.0, True)
    acc.add(601_000_000_000, 1e-9, 1.0, True)                  # a 601 s gap: unmonitored
    assert acc.damage == 0.0 and acc.unmonitored_s == pytest.approx(601.0)
    held = DamageAccumulator(max_gap_s=60.0, gap_policy='hold')
    held.add(0, 1e-9, 1.0, True)
    held.add(601_000_000_000, 1e-9, 1.0, True)
    assert held.damage == pytest.approx(601e-9) and held.held_s == pytest.approx(601.0)
    with pytest.raises(InputError, match='backwards'):
        held.add(500_000_000_000, 1e-9, 1.0, True)
    assert held.damage == pytest.approx(601e-9)                # the state is kept
    slow = DamageAccumulator(min_speed=0.01)
    slow.add(0, 1e-9, 0.001, True)
    slow.add(10_000_000_000, 1e-9, 0.001, True)
    assert slow.damage == 0.0 and slow.revolutions == 0.0
    invalid = DamageAccumulator()
    invalid.add(0, 1e-9, 1.0, True)
    invalid.add(1_000_000_000, float('nan'), 1.0, True)       # bad speed/rate: invalid
    assert invalid.damage == 0.0 and invalid.unmonitored_s == pytest.approx(1.0)


def test_the_damage_state_round_trips_and_refuses_another_bearing(paper_model):
    h = config_hash(paper_model.config)
    acc = DamageAccumulator(config_hash=h)
    acc.add(0, 1e-9, 1.0, True)
    acc.add(1_000_000_000, 1e-9, 1.0, True)
    text = acc.to_json('0.1.0')
    data = json.loads(text)
    assert data['damage'] == pytest.approx(1e-9) and data['standard'] == STANDARD
    again = DamageAccumulator.from_json(text, h)
    assert again.damage == acc.damage and again.revolutions == acc.revolutions
    other = config_hash(BearingConfig().with_overrides({'slices': 40}))
    with pytest.raises(InputError, match='another bearing configuration'):
        DamageAccumulator.from_json(text, other)
    for bad in ('{not json', '[]', '{"damage": 1}'):
        with pytest.raises(InputError, match='not a damage state'):
            DamageAccumulator.from_json(bad, h)


def test_solve_with_life_prints_and_writes_the_documented_keys(capsys):
    assert main(['solve', '--fx', '1090e3', '--fz', '350e3', '--tilt-x', '0', '--tilt-y', '0',
                 '--life', '--json']) == 0
    out = json.loads(capsys.readouterr().out)['life']
    keys = {'standard', 'C_r_N', 'C_r_source', 'C_0r_N', 'speed_rpm', 'L10r_Mrev',
            'L10r_no_edge_Mrev', 'L10rh_h', 'damage_rate_per_h', 'P_ref_N', 'S0', 'stress_ratio',
            'p_max_pa', 'eq60_valid', 'end_lamina_loaded', 'laminae_above_fatigue', 'rows'}
    assert keys <= set(out)
    row = out['rows'][0]
    assert {'row', 'L10r_Mrev', 'Q_e_inner_N', 'Q_e_outer_N', 'inner', 'outer'} <= set(row)
    assert {'p_max_pa', 'S0', 'L10r_Mrev', 'roller', 'azimuth_deg', 'slice'} <= set(row['inner'])
    assert main(['solve', '--fx', '1090e3', '--fz', '350e3', '--tilt-x', '0', '--tilt-y', '0',
                 '--life']) == 0
    assert 'L10r 2818 Mrev' in capsys.readouterr().out


def test_a_damage_state_continued_through_its_file_is_exact():
    rates = [1e-9 * (1.0 + 0.5 * math.sin(k / 7.0)) for k in range(200)]
    whole = DamageAccumulator()
    for k, rate in enumerate(rates):
        whole.add(k * 100_000_000, rate, 1.3, True)
    first = DamageAccumulator()
    for k, rate in enumerate(rates[:90]):
        first.add(k * 100_000_000, rate, 1.3, True)
    second = DamageAccumulator.from_json(first.to_json('0'), '')
    for k, rate in enumerate(rates[90:], start=90):
        second.add(k * 100_000_000, rate, 1.3, True)
    assert second.damage == pytest.approx(whole.damage, rel=1e-15)
    assert second.revolutions == pytest.approx(whole.revolutions, rel=1e-15)


def test_the_readme_duty_example_ships_and_runs(tmp_path, capsys):
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    assert 'tdirb duty examples/duty.csv' in (root / 'README.md').read_text()
    assert main(['duty', str(root / 'examples' / 'duty.csv'), '-o',
                 str(tmp_path / 'duty.csv')]) == 0
    assert 'duty cycle (Miner): L10r' in capsys.readouterr().out
