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

"""The monitor logic without a ROS graph: parameters, pairing, tilt policy, health levels."""

from pathlib import Path

from conftest import RUNAWAY_S
import numpy as np
import pytest
from tdirb_ros.health import ERROR, OK, row_statuses, WARN
from tdirb_ros.messages import MisalignmentSample, WrenchSample
from tdirb_ros.monitor import MonitorCore
from tdirb_ros.pairing import Pairer
from tdirb_ros.settings import BY_NAME, MonitorSettings, PARAMETERS
import yaml

MS = 1_000_000                      # ns
WRENCH = (1090e3, 0.0, 350e3, 0.0, 0.0)


def _wrench(stamp_ms, loads=WRENCH, frame='bearing', error=None):
    return WrenchSample(stamp_ms * MS, frame, loads, 0.0, error)


def _tilt(stamp_ms, tilt_y=1e-3, error=None):
    return MisalignmentSample(stamp_ms * MS, 'bearing', 0.0, tilt_y, 0.0, error)


# ------------------------------------------------------------------ parameters, one source
def test_the_params_yaml_lists_exactly_the_declared_parameters_with_their_defaults():
    path = Path(__file__).resolve().parents[1] / 'config' / 'tdirb_params.yaml'
    shipped = yaml.safe_load(path.read_text())['/**']['ros__parameters']
    assert list(shipped) == [p.name for p in PARAMETERS]
    for p in PARAMETERS:
        assert shipped[p.name] == p.default, p.name


def test_settings_have_one_field_per_monitor_parameter_with_its_default():
    settings = MonitorSettings()
    for p in PARAMETERS:
        if p.scope == 'monitor':
            assert getattr(settings, p.name) == p.default
        else:
            assert not hasattr(settings, p.name)


@pytest.mark.parametrize('bad', [{'tilt_source': 'bogus'}, {'sync_tolerance': -1.0},
                                 {'max_iterations': 60.5}, {'pressure_warn_pa': 5e9},
                                 {'max_solve_time': float('nan')}, {'frame_id': 3}])
def test_bad_settings_are_refused_naming_the_parameter(bad):
    with pytest.raises(ValueError, match=list(bad)[0]):
        MonitorSettings(**bad)


def test_an_integer_is_a_fine_double():
    assert BY_NAME['sync_tolerance'].problem(1) is None
    assert BY_NAME['max_iterations'].problem(2.0) is not None


# ------------------------------------------------------------------ pairing
def test_a_sample_at_or_after_the_wrench_pairs_at_once():
    pairer = Pairer(MonitorSettings())
    pairer.add_misalignment(_tilt(10))
    pairer.add_wrench(_wrench(10), now=0.0)
    assert [(w.stamp_ns, m.stamp_ns) for w, m in pairer.ready(now=0.0)] == [(10 * MS, 10 * MS)]


def test_an_earlier_sample_pairs_once_the_wrench_waited_sync_tolerance():
    pairer = Pairer(MonitorSettings(sync_tolerance=0.025))
    pairer.add_misalignment(_tilt(0))
    pairer.add_wrench(_wrench(10), now=0.0)
    assert list(pairer.ready(now=0.01)) == []          # one stamped after it may still come
    assert [m.stamp_ns for _, m in pairer.ready(now=0.025)] == [0]


def test_a_slow_tilt_sensor_gives_every_wrench_its_newest_sample(core_for):
    # Misalignment at 5 Hz, wrenches at 20 Hz: each wrench takes the newest fresh sample
    # (once 150 of 200 wrenches were solved with free tilts while a 45 ms old sample existed).
    pairer, core = Pairer(MonitorSettings()), core_for()
    sources = []
    for k in range(40):
        t_ms = 50 * k
        if t_ms % 200 == 0:
            pairer.add_misalignment(_tilt(t_ms))
        pairer.add_wrench(_wrench(t_ms + 1), now=t_ms * 1e-3)
        for wrench, sample in pairer.ready(now=t_ms * 1e-3 + 0.03):
            outcome = core.process(wrench, sample)
            sources.append((outcome.tilt_source, outcome.misalignment_age))
    assert len(sources) == 40 and all(source == 'misalignment' for source, _ in sources)
    assert max(age for _, age in sources) <= 0.2


def test_stamps_that_jump_back_restart_the_pairing():
    pairer = Pairer(MonitorSettings())
    for k in range(30):
        pairer.add_misalignment(_tilt(100 * k))
        pairer.add_wrench(_wrench(100 * k + 1), now=k * 0.1)
        list(pairer.ready(now=k * 0.1 + 0.03))
    assert pairer.restarts == 0
    pairer.add_misalignment(_tilt(0))               # the bag starts over (--loop)
    pairer.add_wrench(_wrench(1), now=3.0)
    [(wrench, sample)] = pairer.ready(now=3.03)
    assert pairer.restarts == 1 and sample.stamp_ns == 0


def test_a_wrench_waits_for_a_trailing_sample_then_takes_the_nearest():
    pairer = Pairer(MonitorSettings())
    pairer.add_misalignment(_tilt(0))
    pairer.add_wrench(_wrench(40), now=0.0)          # 40 ms after the last sample
    assert list(pairer.ready(now=0.01)) == []         # a nearer one may still come
    pairer.add_misalignment(_tilt(45))
    [(wrench, sample)] = pairer.ready(now=0.02)
    assert sample.stamp_ns == 45 * MS


def test_a_wrench_waits_no_longer_than_max_pairing_wait_and_then_not_at_all():
    pairer = Pairer(MonitorSettings(max_pairing_wait=0.1))
    pairer.add_wrench(_wrench(0), now=0.0)
    assert list(pairer.ready(now=0.05)) == []
    assert [m for _, m in pairer.ready(now=0.1)] == [None]
    pairer.add_wrench(_wrench(50), now=0.2)             # no tilt sensor: no more waiting
    assert [m for _, m in pairer.ready(now=0.2)] == [None]


def test_tilt_source_wrench_decides_at_once_and_the_queue_is_bounded():
    pairer = Pairer(MonitorSettings(tilt_source='wrench'), max_pending=3)
    dropped = sum(pairer.add_wrench(_wrench(k), now=0.0) for k in range(5))
    assert dropped == 2 == pairer.dropped
    assert [w.stamp_ns for w, _ in pairer.ready(now=0.0)] == [2 * MS, 3 * MS, 4 * MS]


# ------------------------------------------------------------------ tilt policy
@pytest.fixture(scope='module')
def core_for(paper_model):
    def make(**settings):
        # (time for a cold solve on a slow machine: these tests expect results)
        return MonitorCore(paper_model, MonitorSettings(**{'max_solve_time': RUNAWAY_S,
                                                           **settings}))
    return make


def _solver(outcome):
    status = outcome.statuses[-1]
    return status, dict(status.values)


def test_auto_prescribes_a_paired_tilt_and_frees_it_without(core_for):
    core = core_for()
    paired = core.process(_wrench(10), _tilt(0, tilt_y=2e-3))
    assert paired.tilt_source == 'misalignment' and paired.result.controlled[4]
    assert paired.result.displacement[4] == pytest.approx(2e-3)
    alone = core.process(_wrench(20), None)
    status, values = _solver(alone)
    assert alone.tilt_source == 'wrench' and not alone.result.controlled[4]
    assert status.level == WARN and 'no misalignment' in status.message
    assert (values['Received'], values['Solved'], values['Failed']) == ('0', '2', '0')


def test_tilt_source_misalignment_without_a_sample_is_an_error(core_for):
    core = core_for(tilt_source='misalignment')
    outcome = core.process(_wrench(10), _tilt(500))
    status, _ = _solver(outcome)
    assert outcome.result is None and status.level == ERROR
    assert 'tilt_source=misalignment' in status.message and core.failed == 1


def test_tilt_source_wrench_ignores_the_sample(core_for):
    outcome = core_for(tilt_source='wrench').process(_wrench(10), _tilt(10))
    assert outcome.tilt_source == 'wrench' and not outcome.result.controlled[4]


@pytest.mark.parametrize('wrench, expected', [
    (_wrench(0, frame='elsewhere'), "wrench frame_id 'elsewhere'"),
    (_wrench(0, error='wrench.force.x is not finite (nan)'), 'wrench.force.x is not finite')])
def test_bad_wrenches_give_an_error_status_naming_why(core_for, wrench, expected):
    core = core_for(frame_id='bearing')
    status, _ = _solver(core.process(wrench, None))
    assert status.level == ERROR and expected in status.message


def test_a_bad_paired_sample_is_an_error_and_resets_the_warm_start(core_for):
    core = core_for()
    core.process(_wrench(0), _tilt(0))
    assert core.state is not None
    status, _ = _solver(core.process(_wrench(10), _tilt(10, error='vector.y is not finite')))
    assert status.level == ERROR and 'vector.y' in status.message and core.state is None


# ------------------------------------------------------------------ health levels
def test_the_level_rules_of_the_row_statuses(case_a_results):
    result = case_a_results[350e3]            # peak about 1.1 GPa, arcs about 153 / 207 deg
    peak = max(r.max_pressure for r in result.rows)
    arcs = [r.non_contact_arc * 180 / 3.141592653589793 for r in result.rows]

    def levels(**settings):
        return [s.level for s in row_statuses(result, MonitorSettings(**settings))]

    assert levels() == [OK, OK]
    expected = [WARN if r.max_pressure > peak * 0.99 else OK for r in result.rows]
    assert levels(pressure_warn_pa=peak * 0.99) == expected
    assert ERROR in levels(pressure_warn_pa=peak * 0.5, pressure_error_pa=peak * 0.99)
    assert levels(non_contact_warn_deg=min(arcs) - 1.0) == [WARN, WARN]
    statuses = row_statuses(result, MonitorSettings(non_contact_warn_deg=min(arcs) - 1.0))
    assert all('non-contact arc' in s.message for s in statuses)


def test_the_misalignment_frame_is_checked_like_the_wrench_frame(core_for):
    core = core_for(frame_id='bearing')
    sample = MisalignmentSample(0, 'nacelle', 0.0, 1e-3, 0.0, None)
    status, _ = _solver(core.process(_wrench(0), sample))
    assert status.level == ERROR and "misalignment frame_id 'nacelle'" in status.message


def test_a_tilt_beyond_the_first_order_kinematics_warns_naming_the_limit(core_for):
    status, values = _solver(core_for().process(_wrench(0), _tilt(0, tilt_y=8e-3)))
    assert status.level == WARN and '5 mrad' in status.message and 'first-order' in status.message
    status, _ = _solver(core_for().process(_wrench(0), _tilt(0, tilt_y=3e-3)))
    assert status.level == OK


def test_leaving_warn_waits_for_the_hold(case_a_results):
    from tdirb_ros.health import LevelHold, row_statuses
    result = case_a_results[350e3]
    warn = MonitorSettings(pressure_warn_pa=1e8)            # every row WARN
    ok = MonitorSettings()
    hold = LevelHold()
    t = 0
    assert [s.level for s in hold.apply(row_statuses(result, warn), t, 2.0)] == [WARN, WARN]
    for t in (500 * MS, 1500 * MS):                          # OK for less than 2 s: held
        held = hold.apply(row_statuses(result, ok), t, 2.0)
        assert [s.level for s in held] == [WARN, WARN] and 'held' in held[0].message
    assert [s.level for s in hold.apply(row_statuses(result, ok), 2600 * MS, 2.0)] == [OK, OK]


def test_a_duplicated_wrench_gets_the_same_answer(core_for):
    core = core_for(tilt_source='wrench')
    first = core.process(_wrench(0), None).result
    again = core.process(_wrench(0), None).result          # same stamp, same loads
    assert np.max(np.abs(again.outer - first.outer)) <= 1e-6 * first.outer.max()


def test_the_life_status_of_a_stream(paper_model):
    from tdirb_ros.damage import StreamLife
    life = StreamLife(paper_model, MonitorSettings())
    status = life.status('/m', 'hw')                   # nothing seen yet: no error
    assert status.level == OK and dict(status.values)['damage'] == '0'
    core = MonitorCore(paper_model, MonitorSettings(tilt_source='wrench',
                                                    max_solve_time=RUNAWAY_S))
    for k in range(5):
        core.process(_wrench(50 * k), None)
    values = dict(core.life.status('/m', 'hw').values)
    assert float(values['damage']) > 0.0 and float(values['revolutions']) > 0.0
    assert values['standard'] == 'ISO/TS 16281:2008' and values['Cr_source'] == \
        'ISO 281 computed'
    row = dict(core.process(_wrench(250), None).statuses[0].values)
    assert {'p_max inner (MPa)', 'S0', 'L10r (Mrev)', 'Damage rate (1/h)'} <= set(row)


def test_bad_or_stale_speed_counts_no_damage_and_keeps_what_was_counted(paper_model):
    from tdirb_ros.messages import speed_sample
    from types import SimpleNamespace as NS

    def twist(stamp_ms, omega):
        return speed_sample(NS(header=NS(stamp=NS(sec=0, nanosec=stamp_ms * MS), frame_id=''),
                               twist=NS(angular=NS(x=0.0, y=0.0, z=omega))))

    core = MonitorCore(paper_model, MonitorSettings(tilt_source='wrench', speed_source='topic',
                                                    speed_timeout=0.2, max_solve_time=RUNAWAY_S))
    core.life.add_speed(twist(0, 1.27))
    for k in range(3):
        core.process(_wrench(50 * k), None)
    counted = core.life.state.damage
    assert counted > 0.0
    bad = twist(150, float('nan'))
    assert 'twist.angular.z is not finite' in bad.error
    core.life.add_speed(bad)                               # refused: never stored
    core.life.add_speed(twist(160, 1e4))                   # absurd: refused too
    for k in range(3, 12):                                 # the last good sample goes stale
        core.process(_wrench(50 * k), None)
    status = core.life.status('/m', 'hw')
    assert core.life.state.damage < counted * 3.0 and core.life.state.unmonitored_s > 0.0
    assert status.level == WARN and 'speed' in status.message
