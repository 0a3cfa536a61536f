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
Launch-free tests of the live node (the rclpy test style).

Node and probe in one process, one executor, a private ``rclpy.Context`` and a namespace per
test.
"""

import itertools
import json
import math
import os
import signal
import subprocess
import sys
import time

from conftest import RUNAWAY_S
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from tdirb_ros.core import LoadCase
from tdirb_ros.node import BearingMonitorNode

RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST)
_NS = itertools.count()
T0_NS = 1_767_225_600 * 1_000_000_000


class Probe:
    """Publishes shaft inputs into a namespace and records the node's outputs."""

    def __init__(self, ctx, ns):
        self.node = rclpy.create_node(f'probe_{ns}', context=ctx)
        self.ns = ns
        self.wrench = self.node.create_publisher(WrenchStamped, f'/{ns}/shaft/wrench', RELIABLE)
        self.tilt = self.node.create_publisher(Vector3Stamped, f'/{ns}/shaft/misalignment',
                                               RELIABLE)
        self.outer, self.inner, self.pressure, self.diag = [], [], [], []
        self.scalars = []
        for topic, store in (('roller_loads/outer', self.outer),
                             ('roller_loads/inner', self.inner),
                             ('contact_pressure', self.pressure),
                             ('bearing_monitor/scalars', self.scalars)):
            self.node.create_subscription(Float64MultiArray, f'/{ns}/{topic}', store.append,
                                          RELIABLE)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diag.append,
                                      RELIABLE)

    def send_wrench(self, stamp_ns, fx=1090e3, fy=0.0, fz=550e3, mx=0.0, my=0.0, mz=0.0,
                    frame='bearing'):
        msg = WrenchStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.header.frame_id = frame
        f, t = msg.wrench.force, msg.wrench.torque
        f.x, f.y, f.z, t.x, t.y, t.z = fx, fy, fz, mx, my, mz
        self.wrench.publish(msg)

    def send_tilt(self, stamp_ns, tx, ty):
        msg = Vector3Stamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.vector.x, msg.vector.y = tx, ty
        self.tilt.publish(msg)


@pytest.fixture
def ros():
    ctx = Context()
    rclpy.init(context=ctx)
    made = []

    def make(**params):
        # Most tests look at the statuses of each wrench; the windowed /diagnostics of the
        # default diagnostics_period has tests of its own. The tests expect results: a cold
        # solve gets the time it needs on a slow or loaded machine (the default 50 ms budget
        # would rightly end it time_limit).
        params = {'diagnostics_period': 0.0, 'max_solve_time': RUNAWAY_S, **params}
        ns = f'tdirb_test_{os.getpid()}_{next(_NS)}'
        node = BearingMonitorNode(context=ctx, namespace=ns, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        probe = Probe(ctx, ns)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        executor.add_node(probe.node)
        made.append((executor, node, probe))
        # Wait until the probe's publishers are matched (discovery), bounded.
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and (probe.wrench.get_subscription_count() == 0
                                               or probe.tilt.get_subscription_count() == 0):
            executor.spin_once(timeout_sec=0.01)
        return executor, node, probe
    yield make
    for executor, node, probe in made:
        executor.shutdown()
        node.destroy_node()
        probe.node.destroy_node()
    ctx.try_shutdown()


def spin_until(executor, predicate, timeout=10.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.01)
    return predicate()


def ours(probe, node):
    """Diagnostics of this test's node (the probe also hears other nodes' /diagnostics)."""
    name = node.get_fully_qualified_name() + ': '
    return [d for d in probe.diag if d.status and d.status[-1].name.startswith(name)]


def values(status):
    return {kv.key: kv.value for kv in status.values}


def test_outputs_equal_the_core_solve(ros, paper_model):
    executor, node, probe = ros()
    probe.send_tilt(T0_NS + 5_000_000, 0.0, 2e-3)
    spin_until(executor, lambda: node.pairer.samples, 5.0)
    probe.send_wrench(T0_NS, mx=1e3, my=2e3, mz=3.9e6)
    assert spin_until(executor, lambda: probe.outer and ours(probe, node))
    expected = paper_model.solve(LoadCase((1090e3, 0, 550e3, 1e3, 2e3), (None,) * 3
                                          + (0.0, 2e-3)))
    msg = probe.outer[0]
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [('row', 2, 80),
                                                                     ('roller', 40, 40)]
    # Same solve as the core (cold here too): equal to solver tolerance.
    np.testing.assert_allclose(np.array(msg.data).reshape(2, 40), expected.outer,
                               atol=1e-6 * expected.outer.max())
    diag = ours(probe, node)[0]
    assert diag.header.stamp.sec * 10**9 + diag.header.stamp.nanosec == T0_NS
    names = [s.name for s in diag.status]
    fqn = node.get_fully_qualified_name()
    assert names == [f'{fqn}: row 1', f'{fqn}: row 2', f'{fqn}: solver']
    assert {s.hardware_id for s in diag.status} == {node.get_namespace()}
    row2 = values(diag.status[1])
    assert float(row2['Max contact load (N)']) == pytest.approx(expected.rows[1].max_load,
                                                                rel=1e-4)
    assert float(row2['Non-contact arc (rad)']) == pytest.approx(
        expected.rows[1].non_contact_arc, abs=1e-4)
    solver = values(diag.status[2])
    assert solver['Tilt source'] == 'misalignment' and solver['Converged'] == 'True'
    assert float(solver['Misalignment age (s)']) == pytest.approx(-0.005)
    assert float(solver['Moment My, measured (N m)']) == 2e3
    assert float(solver['Moment My, model (N m)']) == pytest.approx(expected.load[4], rel=1e-4)
    assert float(solver['Drive torque Mz, not modelled (N m)']) == 3.9e6
    assert all(s.level == b'\x00' for s in diag.status)


def test_a_wrench_waits_for_a_trailing_misalignment(ros):
    executor, node, probe = ros(max_pairing_wait=5.0)   # (wall clock: no race with the test)
    probe.send_tilt(T0_NS, 0.0, 1e-3)            # the tilt sensor is known to exist
    assert spin_until(executor, lambda: node.pairer.samples, 5.0)
    probe.send_wrench(T0_NS + 50_000_000)
    assert spin_until(executor, lambda: node.pairer.pending, 5.0)
    assert not probe.outer                        # no sample near its stamp yet: it waits
    probe.send_tilt(T0_NS + 50_000_000, 0.0, 2e-3)
    assert spin_until(executor, lambda: ours(probe, node))
    solver = values(ours(probe, node)[0].status[2])
    assert solver['Tilt source'] == 'misalignment'
    assert float(solver['Tilt y (rad)']) == pytest.approx(2e-3)
    assert float(solver['Misalignment age (s)']) == pytest.approx(0.0)


def test_tilt_source_wrench_applies_the_moments(ros, paper_model):
    executor, node, probe = ros(tilt_source='wrench')
    probe.send_tilt(T0_NS, 0.0, 2e-3)
    probe.send_wrench(T0_NS, my=246e3)
    assert spin_until(executor, lambda: probe.outer)
    expected = paper_model.solve(LoadCase((1090e3, 0, 550e3, 0, 246e3)))
    np.testing.assert_allclose(np.array(probe.outer[0].data).reshape(2, 40), expected.outer,
                               atol=1e-6 * expected.outer.max())
    assert spin_until(executor, lambda: ours(probe, node))
    assert values(ours(probe, node)[0].status[2])['Tilt source'] == 'wrench'


def test_no_misalignment_means_free_tilts_with_a_warning(ros):
    executor, node, probe = ros(max_pairing_wait=0.05)
    probe.send_wrench(T0_NS)
    assert spin_until(executor, lambda: ours(probe, node))
    solver = ours(probe, node)[0].status[2]
    assert solver.level == b'\x01' and 'no misalignment' in solver.message


@pytest.mark.parametrize('params,level,words', [
    ({'pressure_warn_pa': 1e8}, b'\x01', 'above 100 MPa'),
    ({'pressure_warn_pa': 1e8, 'pressure_error_pa': 5e8}, b'\x02', 'above 500 MPa'),
    ({'non_contact_warn_deg': 10.0}, b'\x01', 'non-contact arc'),
])
def test_levels_follow_the_thresholds(ros, params, level, words):
    executor, node, probe = ros(tilt_source='wrench', **params)
    probe.send_wrench(T0_NS)
    assert spin_until(executor, lambda: ours(probe, node))
    worst = max(ours(probe, node)[0].status[:2], key=lambda s: s.level)
    assert worst.level == level and words in worst.message


@pytest.mark.parametrize('field,kwargs', [('wrench.force.x', {'fx': math.nan}),
                                          ('wrench.torque.y', {'my': math.inf}),
                                          ('wrench.force.z', {'fz': 1e12})])
def test_bad_input_is_an_error_and_the_next_is_solved(ros, field, kwargs):
    executor, node, probe = ros(tilt_source='wrench')
    probe.send_wrench(T0_NS, **kwargs)
    assert spin_until(executor, lambda: ours(probe, node))
    first = ours(probe, node)[0]
    # Both rows say "no result" at ERROR too, so that an aggregator drops their last OK.
    assert [s.level for s in first.status] == [b'\x02'] * 3
    assert all('no result' in s.message for s in first.status[:2])
    assert field in first.status[2].message
    assert probe.outer == []
    probe.send_wrench(T0_NS + 50_000_000)
    assert spin_until(executor, lambda: probe.outer)
    assert node.core.solved == 1 and node.core.failed == 1


def test_wrong_frame_is_refused(ros):
    executor, node, probe = ros(tilt_source='wrench', frame_id='bearing')
    probe.send_wrench(T0_NS, frame='nacelle')
    assert spin_until(executor, lambda: ours(probe, node))
    status = ours(probe, node)[0].status[-1]
    assert status.level == b'\x02' and "'nacelle'" in status.message


def test_stale_when_no_wrench_arrives(ros):
    executor, node, probe = ros(tilt_source='wrench', input_timeout=0.2)
    probe.send_wrench(T0_NS)
    assert spin_until(executor, lambda: probe.outer)
    assert spin_until(executor, lambda: any(
        d.status[0].level == b'\x03' for d in ours(probe, node)), 5.0)
    stale = [d for d in ours(probe, node) if d.status[0].level == b'\x03'][0]
    assert all(s.level == b'\x03' for s in stale.status) and 'no wrench for' in \
        stale.status[0].message
    assert len(probe.outer) == 1                   # old results are not republished


def test_parameters_are_validated(ros):
    executor, node, probe = ros()
    bad = [Parameter('pressure_warn_pa', value=5e9),          # above pressure_error_pa
           Parameter('tilt_source', value='bogus'),
           Parameter('sync_tolerance', value=-1.0),
           Parameter('bearing_config', value='/tmp/x.yaml'),  # read-only
           Parameter('model_overrides', value=['slices=40'])]  # read-only
    for p in bad:
        assert not node.set_parameters([p])[0].successful, p.name
    assert node.set_parameters([Parameter('pressure_warn_pa', value=2e9)])[0].successful
    assert node.settings.pressure_warn_pa == 2e9


@pytest.mark.parametrize('params', [{'model_overrides': ['slices=1']},
                                    {'model_overrides': ['frictoin=0.1']},
                                    {'bearing_config': '/nonexistent/bearing.yaml'},
                                    {'sync_tolerance': -1.0}])
def test_bad_construction_parameters_raise(params):
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        with pytest.raises(InvalidParameterValueException):
            BearingMonitorNode(context=ctx, parameter_overrides=[
                Parameter(k, value=v) for k, v in params.items()])
    finally:
        ctx.try_shutdown()


def test_burst_every_message_is_accounted_for(ros):
    executor, node, probe = ros(tilt_source='wrench')
    for k in range(1000):
        probe.send_wrench(T0_NS + k * 1_000_000, fz=400e3 + 100.0 * k,
                          fx=math.nan if k % 250 == 7 else 1090e3)
    quiet = {'t': time.monotonic(), 'n': -1}

    def settled():
        total = node.core.solved + node.core.failed + node.core.dropped
        if total != quiet['n']:
            quiet['t'], quiet['n'] = time.monotonic(), total
        return node.core.received > 0 and total == node.core.received and not node.pairer.pending \
            and time.monotonic() - quiet['t'] > 0.5
    assert spin_until(executor, settled, 60.0)
    # What DDS delivered (at least its queue depth, 100) is all accounted for.
    assert node.core.received >= 100
    assert node.core.solved + node.core.failed + node.core.dropped == node.core.received, (
        node.core.received, node.core.solved, node.core.failed, node.core.dropped)
    # Every solved or failed message produced one diagnostics message.
    assert spin_until(executor, lambda: len(ours(probe, node)) ==
                      node.core.solved + node.core.failed, 5.0)


def _queue_wrenches(node, fz_values):
    """Hand wrenches 1 ms apart to the node as the drain of a backlog does (no solve yet)."""
    for k, fz in enumerate(fz_values):
        msg = WrenchStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(T0_NS + k * 10**6, 10**9)
        msg.wrench.force.x, msg.wrench.force.z = 1090e3, fz
        node._enqueue_wrench(msg)


def test_backlog_solves_the_newest_and_counts_the_rest_as_dropped(ros):
    executor, node, probe = ros(tilt_source='wrench', max_backlog=1)
    _queue_wrenches(node, 400e3 + 100.0 * np.arange(200))    # before it can solve one
    assert len(node.pairer.pending) == 64        # bounded queue: 136 dropped on arrival
    node._solve_ready()                          # one solve: the newest of the decided
    assert (node.core.solved, node.core.dropped, node.core.received) == (1, 199, 200)
    assert spin_until(executor, lambda: probe.outer)
    assert np.array(probe.outer[0].data).max() > 0.0


def test_a_short_backlog_is_solved_in_order(ros):
    executor, node, probe = ros(tilt_source='wrench', max_backlog=5)
    _queue_wrenches(node, 400e3 + 10e3 * np.arange(8))       # before it can solve one
    node._solve_ready()              # the newest 5 in stamp order, the oldest 3 dropped
    assert (node.core.solved, node.core.dropped, node.core.received) == (5, 3, 8)
    assert spin_until(executor, lambda: len(probe.outer) == 5)
    # In order: the total outer-ring load grows with Fz from one message to the next.
    totals = [sum(m.data) for m in probe.outer]
    assert totals == sorted(totals) and totals[0] < totals[-1]


def test_an_exception_in_one_solve_of_a_backlog_costs_that_wrench_only(ros, monkeypatch):
    executor, node, probe = ros(tilt_source='wrench', max_backlog=5)
    real = node.core.process
    calls = []

    def second_fails(*args):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError('simulated')
        return real(*args)
    monkeypatch.setattr(node.core, 'process', second_fails)
    _queue_wrenches(node, 400e3 + 10e3 * np.arange(5))
    node._solve_ready()
    core = node.core
    assert (core.solved, core.failed, core.dropped, core.received) == (4, 1, 0, 5)


def test_an_exception_in_a_callback_does_not_kill_the_node(ros, monkeypatch):
    executor, node, probe = ros(tilt_source='wrench')

    def boom(*_):
        raise RuntimeError('simulated')
    monkeypatch.setattr(node.core, 'process', boom)
    probe.send_wrench(T0_NS)
    assert spin_until(executor, lambda: node.core.failed == 1)
    monkeypatch.undo()
    probe.send_wrench(T0_NS + 50_000_000)
    assert spin_until(executor, lambda: probe.outer)


def test_console_script_runs_and_stops_cleanly_on_sigterm(tmp_path):
    exe = os.path.join(os.path.dirname(sys.executable), 'bearing_monitor')
    ns = f'proc_{os.getpid()}'
    params = os.path.join(os.path.dirname(__file__), '..', 'config', 'tdirb_params.yaml')
    state = tmp_path / 'damage.json'
    proc = subprocess.Popen([exe, '--ros-args', '-r', f'__ns:=/{ns}', '--params-file', params,
                             '-p', 'tilt_source:=wrench', '-p', f'damage_state_file:={state}'],
                            env=dict(os.environ), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    ctx = Context()
    rclpy.init(context=ctx)
    probe = Probe(ctx, ns)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(probe.node)
    try:
        deadline = time.monotonic() + 30.0
        k = 0
        while time.monotonic() < deadline and not probe.outer:
            probe.send_wrench(T0_NS + k * 50_000_000)
            k += 1
            spin_until(executor, lambda: probe.outer, 0.2)
        assert probe.outer, 'no output from the bearing_monitor process'
        for j in range(5):                  # a few more states: damage between them
            probe.send_wrench(T0_NS + (k + j) * 50_000_000)
            spin_until(executor, lambda: len(probe.outer) > j + 1, 1.0)
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(timeout=15)
        err = proc.stderr.read()
        assert code == 0, err[-3000:]
        assert '[ERROR]' not in err, err[-3000:]          # a clean stop logs no error
        saved = json.loads(state.read_text())             # written at shutdown
        assert saved['damage'] > 0.0 and saved['revolutions'] > 0.0
    finally:
        if proc.poll() is None:
            proc.kill()
        executor.shutdown()
        probe.node.destroy_node()
        ctx.try_shutdown()


def test_arrays_nobody_subscribes_to_are_not_published(ros, monkeypatch):
    executor, node, probe = ros(tilt_source='wrench')      # the probe takes no flange loads
    listened = ('roller_loads/outer', 'roller_loads/inner', 'contact_pressure')
    assert spin_until(executor, lambda: all(node.pub_arrays[t].get_subscription_count()
                                            for t in listened), 5.0)
    sent = []
    for name, pub in node.pub_arrays.items():
        monkeypatch.setattr(pub, 'publish', lambda msg, name=name: sent.append(name))
    _queue_wrenches(node, [400e3])
    node._solve_ready()
    assert node.core.solved == 1 and sorted(sent) == sorted(listened)


def test_load_zone_markers_are_skipped_without_a_subscriber(ros):
    executor, node, probe = ros(tilt_source='wrench', marker_rate=100.0)
    probe.send_wrench(T0_NS)
    assert spin_until(executor, lambda: probe.outer)
    assert node.pub_markers.get_subscription_count() == 0
    assert node.markers is None              # never built: nobody was listening


def test_load_zone_markers_follow_the_loads(ros):
    from visualization_msgs.msg import MarkerArray
    executor, node, probe = ros(tilt_source='wrench', marker_rate=100.0)
    got = []
    probe.node.create_subscription(MarkerArray, f'/{probe.ns}/load_zone', got.append, RELIABLE)
    spin_until(executor, lambda: node.pub_markers.get_subscription_count() > 0, 5.0)
    probe.send_wrench(T0_NS)
    assert spin_until(executor, lambda: got and probe.outer)
    markers = got[0].markers
    assert len(markers) == 80 and markers[0].header.frame_id == 'bearing'
    loads = np.array(probe.outer[0].data)
    hot = int(np.argmax(loads))
    assert markers[hot].color.r == pytest.approx(1.0)            # the most loaded is red
    r_c = node.model.geometry.r_c * 1e-3
    assert math.hypot(markers[5].pose.position.x, markers[5].pose.position.y) == \
        pytest.approx(r_c)


@pytest.mark.parametrize('params', [{'sync_tolerance': 1}, {'input_timeout': 2},
                                    {'model_overrides': []}])
def test_the_usual_parameter_slips_are_accepted(params):
    # An integer where a double is meant is the most common ROS 2 slip; [] means no override.
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = BearingMonitorNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        name = list(params)[0]
        if name == 'sync_tolerance':
            assert node.settings.sync_tolerance == 1.0
        assert node.set_parameters([Parameter('misalignment_timeout', value=3)])[0].successful
        assert node.settings.misalignment_timeout == 3.0
        node.destroy_node()
    finally:
        ctx.try_shutdown()


@pytest.mark.parametrize('params', [{'tilt_source': 'bogus'}, {'max_iterations': 60.0},
                                    {'sync_tolerance': 'fast'}, {'pressure_warn_pa': 5e9}])
def test_bad_parameters_at_start_are_one_clear_error(params):
    from rclpy.exceptions import ParameterException
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        with pytest.raises(ParameterException) as info:
            BearingMonitorNode(context=ctx, parameter_overrides=[
                Parameter(k, value=v) for k, v in params.items()])
        assert list(params)[0] in str(info.value) or 'pressure_warn_pa' in str(info.value)
    finally:
        ctx.try_shutdown()


def test_several_parameters_are_set_all_or_none(ros):
    executor, node, probe = ros()
    result = node.set_parameters_atomically([Parameter('sync_tolerance', value=0.05),
                                             Parameter('tilt_source', value='bogus')])
    assert not result.successful
    assert node.settings.sync_tolerance == 0.025 and node.settings.tilt_source == 'auto'


def test_diagnostics_go_out_once_a_period_with_the_window_worst_and_extremes(ros):
    from tdirb_ros.outputs import SCALARS
    # 400 kN gives about 1040 MPa on row 1, 800 kN about 1185 MPa: only that one WARNs.
    executor, node, probe = ros(tilt_source='wrench', diagnostics_period=30.0, level_hold_s=0.0,
                                pressure_warn_pa=1.1e9)
    for k in range(20):
        probe.send_wrench(T0_NS + k * 50_000_000, fz=400e3 + (400e3 if k == 7 else 0.0))
    assert spin_until(executor, lambda: node.core.solved == 20, 20.0)
    assert spin_until(executor, lambda: ours(probe, node))
    spin_until(executor, lambda: len(ours(probe, node)) > 1, 0.3)
    assert len(ours(probe, node)) == 1                # the first wrench, then one window
    node._flush_diagnostics(force=True)
    assert spin_until(executor, lambda: len(ours(probe, node)) == 2)
    window = ours(probe, node)[1]
    row1 = values(window.status[0])
    assert row1['Window wrenches'] == '19' and window.status[0].level == b'\x01'
    assert float(row1['Window max Max contact pressure (MPa)']) > 1150
    # The per-wrench scalars, every wrench, in the documented order.
    assert spin_until(executor, lambda: len(probe.scalars) == 20)
    msg = probe.scalars[7]
    assert [(d.label, d.size) for d in msg.layout.dim] == [('quantity', len(SCALARS))]
    assert msg.data[SCALARS.index('row1_max_pressure_pa')] > 1.15e9


def test_a_state_file_of_another_bearing_is_refused_unless_reset(tmp_path):
    from tdirb_ros.core.life import DamageAccumulator
    state = tmp_path / 'damage.json'
    state.write_text(DamageAccumulator(config_hash='another', damage=0.25).to_json('0.0'))
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        with pytest.raises(InvalidParameterValueException, match='another bearing'):
            BearingMonitorNode(context=ctx, parameter_overrides=[
                Parameter('damage_state_file', value=str(state))])
        node = BearingMonitorNode(context=ctx, parameter_overrides=[
            Parameter('damage_state_file', value=str(state)),
            Parameter('reset_damage', value=True), Parameter('initial_damage', value=0.1)])
        assert node.core.life.state.damage == 0.1
        assert [p.name for p in tmp_path.iterdir() if 'refused' in p.name]   # kept aside
        node.destroy_node()
        assert json.loads(state.read_text())['damage'] == 0.1
        corrupt = tmp_path / 'corrupt.json'
        corrupt.write_text('{"damage": 0.3, "revol')
        with pytest.raises(InvalidParameterValueException, match='not a damage state'):
            BearingMonitorNode(context=ctx, parameter_overrides=[
                Parameter('damage_state_file', value=str(corrupt))])
        assert corrupt.read_text() == '{"damage": 0.3, "revol'              # untouched
    finally:
        ctx.try_shutdown()


def test_a_killed_node_never_leaves_a_half_written_state_file(tmp_path):
    exe = os.path.join(os.path.dirname(sys.executable), 'bearing_monitor')
    state = tmp_path / 'damage.json'
    for attempt in range(3):
        proc = subprocess.Popen([exe, '--ros-args', '-r', f'__ns:=/kill_{os.getpid()}',
                                 '-p', f'damage_state_file:={state}', '-p',
                                 'life_publish_period:=0.1'], env=dict(os.environ),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + 20.0
            while time.monotonic() < deadline and not state.exists():
                time.sleep(0.02)
            time.sleep(0.1 + 0.037 * attempt)              # somewhere in the write cycle
        finally:
            proc.kill()                                    # SIGKILL: no shutdown handler
            proc.wait(timeout=10)
        json.loads(state.read_text())                      # always a whole file


def test_the_life_status_and_summary_are_published(ros):
    from tdirb_ros.outputs import LIFE_SUMMARY
    executor, node, probe = ros(tilt_source='wrench', life_publish_period=0.2)
    summaries = []
    probe.node.create_subscription(Float64MultiArray, f'/{probe.ns}/life/summary',
                                   summaries.append, RELIABLE)
    for k in range(4):
        probe.send_wrench(T0_NS + k * 50_000_000)
    assert spin_until(executor, lambda: node.core.solved == 4)
    fqn = node.get_fully_qualified_name()
    assert spin_until(executor, lambda: [d for d in probe.diag if d.status[-1].name
                                         == f'{fqn}: life' and float(values(
                                             d.status[-1])['damage']) > 0.0], 5.0)
    life = [d for d in probe.diag if d.status[-1].name == f'{fqn}: life'][-1].status[-1]
    kv = values(life)
    assert kv['standard'] == 'ISO/TS 16281:2008' and float(kv['revolutions']) > 0.0
    assert spin_until(executor, lambda: summaries, 5.0)
    msg = summaries[-1]
    assert [(d.label, d.size) for d in msg.layout.dim] == [('quantity', len(LIFE_SUMMARY))]
    row = values([d for d in ours(probe, node) if len(d.status) == 3][-1].status[0])
    assert {'S0', 'L10r (Mrev)', 'Damage rate (1/h)'} <= set(row)


def test_a_one_row_preset_publishes_one_row_and_one_status_per_row(ros):
    from visualization_msgs.msg import MarkerArray
    executor, node, probe = ros(tilt_source='wrench', bearing_config='crb_n305_example',
                                marker_rate=100.0)
    got = []
    probe.node.create_subscription(MarkerArray, f'/{probe.ns}/load_zone', got.append, RELIABLE)
    spin_until(executor, lambda: node.pub_markers.get_subscription_count() > 0, 5.0)
    probe.send_wrench(T0_NS, fx=5e3, fy=1e3, fz=0.0)
    probe.send_wrench(T0_NS + 50_000_000, fx=5e3, fy=0.0, fz=10.0)    # an axial load: refused
    assert spin_until(executor, lambda: got and probe.outer and len(ours(probe, node)) >= 2)
    layout = probe.outer[0].layout.dim
    assert [(d.label, d.size) for d in layout] == [('row', 1), ('roller', 6)]
    assert len(got[0].markers) == 6 and all(m.pose.position.z == 0.0 for m in got[0].markers)
    first, second = ours(probe, node)[:2]
    assert [s.name.rsplit(': ', 1)[-1] for s in first.status] == ['row 1', 'solver']
    assert second.status[-1].level == DiagnosticStatus.ERROR
    assert 'no axial load' in second.status[-1].message
