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
``bearing_monitor``, the live node.

Shaft wrench + misalignment in; per-roller loads, contact pressure, a load-zone marker view
and diagnostics out.

A wrench callback first drains what else is already waiting on its subscription (a backlog
built up during a long solve), then solves the newest ``max_backlog`` decided wrenches in stamp
order, each warm-started from the one before; older ones are counted as dropped, so the node
catches up after a slow solve and never works through an unbounded queue. A 10 ms timer,
running only while a wrench waits for its misalignment, serves those; a 1 Hz timer reports
STALE when no wrench came within ``input_timeout``. Parameters are declared from
:data:`tdirb_ros.settings.PARAMETERS`; pairing, tilt policy, solving, the diagnostics content
and the message layouts are shared with the replay (:mod:`~tdirb_ros.pairing`,
:mod:`~tdirb_ros.monitor`, :mod:`~tdirb_ros.health`, :mod:`~tdirb_ros.outputs`).
"""

from __future__ import annotations

import array
import math
import sys
import time
from typing import Optional

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout
from visualization_msgs.msg import Marker, MarkerArray

from .core import BearingModel, ConfigError, load_config, parse_overrides
from .core.config import PRESET_PATH
from .damage import load_state, save_state, StateFileError
from .health import DiagnosticsWindow, stale_statuses
from .messages import misalignment_sample, speed_sample, wrench_sample
from .monitor import MonitorCore, Outcome
from .outputs import (array_message, ARRAY_TOPICS, diagnostics_message, DIAGNOSTICS_TOPIC,
                      life_summary, LIFE_TOPIC, MessageTypes, roller_arrays, scalars,
                      SCALARS_TOPIC, slice_arrays, SLICE_TOPICS)
from .pairing import Pairer
from .settings import BY_NAME, monitor_settings, MonitorSettings, PARAMETERS

RELIABLE_10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
# Inputs: sensor-data QoS (best effort, matches reliable publishers too), with a deeper queue
# than the default 5. Best effort means a burst beyond what DDS buffers is lost before the node
# sees it (a 1000-message burst in 0.07 s arrived as 200-400): set the subscription reliable
# through qos_overrides when the publisher is reliable and every message must be counted.
SENSOR_QOS = QoSProfile(depth=100, reliability=qos_profile_sensor_data.reliability,
                        history=HistoryPolicy.KEEP_LAST,
                        durability=qos_profile_sensor_data.durability)
# roller_loads/outer first: it is the output the latency target is stated for (issue 4).
PUBLISH_ORDER = ('roller_loads/outer',) + tuple(t for t in ARRAY_TOPICS
                                                if t != 'roller_loads/outer')
PAIRING_PERIOD = 0.01         # s: how often wrenches waiting for a misalignment are looked at
MAX_DRAIN = 1000              # messages taken from a subscription queue at once
STALE_PERIOD = 1.0            # s: how often input staleness is checked
RCLPY_TYPES = MessageTypes(
    Float64MultiArray, MultiArrayLayout, MultiArrayDimension, DiagnosticArray,
    DiagnosticStatus, KeyValue, Header, Time, level=lambda level: bytes([level]),
    data=lambda flat: array.array('d', flat))


def parameter_descriptor(p) -> ParameterDescriptor:
    """Return the ROS descriptor of one :class:`tdirb_ros.settings.Parameter`."""
    extra = {}
    if p.kind is float:
        # Typed dynamically so that an integer where a double is meant (`-p x:=1`, `x: 2` in
        # a params file) is accepted; the range and the type are checked by the node itself.
        extra['dynamic_typing'] = True
        extra['floating_point_range'] = [FloatingPointRange(
            from_value=float(p.bounds[0]), to_value=float(p.bounds[1]), step=0.0)]
    elif p.kind is int:
        extra['integer_range'] = [IntegerRange(from_value=int(p.bounds[0]),
                                               to_value=int(p.bounds[1]), step=1)]
    elif p.kind is list:
        extra['dynamic_typing'] = True           # `model_overrides: []` has no element type
    return ParameterDescriptor(description=p.describe(), read_only=p.read_only, **extra)


def parameter_problem(p, value) -> Optional[str]:
    """Return why ``value`` is not acceptable for parameter ``p``, or None."""
    if p.kind is list:
        if value is None or (isinstance(value, (list, tuple)) and all(
                isinstance(v, str) for v in value)):
            return None
        return f'{p.name} must be a list of strings, not {value!r}'
    return p.problem(value)


class BearingMonitorNode(Node):
    """The live bearing monitor (node name ``bearing_monitor``)."""

    def __init__(self, **kwargs):
        super().__init__('bearing_monitor', **kwargs)
        self._declare_parameters()
        path = self.get_parameter('bearing_config').value or str(PRESET_PATH)
        overrides = [o for o in (self.get_parameter('model_overrides').value or []) if o.strip()]
        try:
            self.model = BearingModel(load_config(path, parse_overrides(overrides)))
        except ConfigError as err:
            raise InvalidParameterValueException('bearing_config/model_overrides', overrides,
                                                 str(err)) from err
        try:
            self.settings = self._settings_from(self._current())
        except ValueError as err:                     # e.g. warn above error threshold
            raise InvalidParameterValueException('monitor settings', '', str(err)) from err
        state_file = self.get_parameter('damage_state_file').value or None
        try:
            state, note = load_state(
                state_file, self.model, self.settings,
                self.get_parameter('initial_damage').value,
                self.get_parameter('initial_revolutions').value,
                self.get_parameter('reset_damage').value)
        except StateFileError as err:
            raise InvalidParameterValueException('damage_state_file', state_file,
                                                 str(err)) from err
        self.state_file = state_file
        self.core = MonitorCore(self.model, self.settings, state)
        self.pairer = Pairer(self.settings)
        self.last_wrench_wall: Optional[float] = None
        self.last_marker_wall = 0.0
        self.markers: Optional[MarkerArray] = None   # built on first use, then recoloured
        self.stale_reported = False
        self.add_on_set_parameters_callback(self._on_set_parameters)

        qos_opts = QoSOverridingOptions.with_default_policies()
        self.pub_arrays = {name: self.create_publisher(Float64MultiArray, name, RELIABLE_10,
                                                       qos_overriding_options=qos_opts)
                           for name in ARRAY_TOPICS}
        self.pub_slices = {}
        if self.get_parameter('publish_slice_loads').value:
            self.pub_slices = {name: self.create_publisher(Float64MultiArray, name, RELIABLE_10)
                               for name in SLICE_TOPICS}
        self.pub_markers = self.create_publisher(MarkerArray, 'load_zone', RELIABLE_10)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, RELIABLE_10)
        self.pub_scalars = self.create_publisher(Float64MultiArray, SCALARS_TOPIC, RELIABLE_10)
        self.window = DiagnosticsWindow()
        self.last_diag_wall = -math.inf
        self.last_frame = ''
        self.sub_wrench = self.create_subscription(
            WrenchStamped, 'shaft/wrench', self._on_wrench, SENSOR_QOS,
            qos_overriding_options=qos_opts)
        self.sub_misalignment = self.create_subscription(
            Vector3Stamped, 'shaft/misalignment', self._on_misalignment, SENSOR_QOS,
            qos_overriding_options=qos_opts)
        self.sub_speed = self.create_subscription(
            TwistStamped, 'shaft/speed', self._on_speed, SENSOR_QOS,
            qos_overriding_options=qos_opts)
        self.pub_life = self.create_publisher(Float64MultiArray, LIFE_TOPIC, RELIABLE_10)
        self.create_timer(self.get_parameter('life_publish_period').value, self._publish_life)
        # Runs only while a wrench waits for its misalignment (no 100 Hz wake-ups otherwise).
        self.pairing_timer = self.create_timer(PAIRING_PERIOD, self._solve_ready)
        self.pairing_timer.cancel()
        self.create_timer(STALE_PERIOD, self._check_stale)
        self.get_logger().info(
            f'bearing_monitor ready: {self.model.config.name}, '
            f'{self.model.geometry.n_rollers} rollers x {self.model.geometry.n_rows} rows, '
            'tilt_source '
            f'{self.settings.tilt_source}')

    # ---------------------------------------------------------------- parameters
    def _declare_parameters(self) -> None:
        for p in PARAMETERS:
            self.declare_parameter(p.name, p.default, parameter_descriptor(p))
            value = self.get_parameter(p.name).value
            problem = parameter_problem(p, value)
            if problem:
                raise InvalidParameterValueException(p.name, value, problem)

    def _current(self):
        return {p.name: self.get_parameter(p.name).value for p in PARAMETERS}

    def _settings_from(self, values) -> MonitorSettings:
        # Status names carry the node's fully qualified name and hardware_id defaults to its
        # namespace, so that an aggregator tells /turbine7 and /turbine8 apart.
        hardware_id = values['hardware_id'] or self.get_namespace()
        return monitor_settings({**values, 'hardware_id': hardware_id},
                                name=self.get_fully_qualified_name())

    def _on_set_parameters(self, params) -> SetParametersResult:
        values = self._current()
        for p in params:
            if p.name in values:
                values[p.name] = p.value
                problem = parameter_problem(BY_NAME[p.name], p.value)
                if problem:
                    return SetParametersResult(successful=False, reason=problem)
        try:
            settings = self._settings_from(values)
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.settings = settings
        self.core.settings = settings
        self.pairer.settings = settings
        return SetParametersResult(successful=True)

    # ---------------------------------------------------------------- inputs
    def _on_wrench(self, msg: WrenchStamped) -> None:
        self._enqueue_wrench(msg)
        for queued in _drain(self.sub_wrench):
            self._enqueue_wrench(queued)
        self._solve_ready()

    def _on_speed(self, msg: TwistStamped) -> None:
        sample = speed_sample(msg)
        if sample.error:
            self.get_logger().error(f'shaft/speed rejected: {sample.error}; the state counts '
                                    'no damage while the speed is stale',
                                    throttle_duration_sec=5.0)
        self.core.life.add_speed(sample)

    def _publish_life(self) -> None:
        """Publish the life status and life/summary and write the damage state file."""
        try:
            life = self.core.life
            if self.state_file:                  # first: nothing is lost if publishing fails
                save_state(self.state_file, life.state)
            status = life.status(self.settings.name, self.settings.hardware_id)
            stamp = life.state.last_stamp_ns or self.get_clock().now().nanoseconds
            self.pub_diag.publish(diagnostics_message(RCLPY_TYPES, [status], stamp, ''))
            self.pub_life.publish(array_message(RCLPY_TYPES, *life_summary(life.values())))
        except Exception as err:        # a callback must never kill the node
            if self.context.ok():
                self.get_logger().error(f'life publish failed: {err!r}',
                                        throttle_duration_sec=5.0)

    def destroy_node(self):
        """Publish the life and write the damage state once more before going away."""
        if getattr(self, 'core', None) is not None:
            if self.context.ok():       # (after a signal the context is gone: state only)
                self._publish_life()
            elif self.state_file:
                try:
                    save_state(self.state_file, self.core.life.state)
                except OSError as err:
                    print(f'bearing_monitor: damage state not saved: {err}', file=sys.stderr)
        return super().destroy_node()

    def _on_misalignment(self, msg: Vector3Stamped) -> None:
        self._add_misalignment(msg)
        if self.pairer.pending:             # a wrench may have waited for this sample
            self._solve_ready()

    def _enqueue_wrench(self, msg: WrenchStamped) -> None:
        self.core.received += 1
        self.last_wrench_wall = time.monotonic()
        self.stale_reported = False
        restarts = self.pairer.restarts
        self.core.dropped += self.pairer.add_wrench(wrench_sample(msg), time.monotonic())
        if self.pairer.restarts != restarts:
            self.core.state = None               # a new time base: no warm start across it
            self.get_logger().warning('shaft/wrench stamps jumped back by more than 1 s (a '
                                      'replayed loop or a restarted source): pairing and warm '
                                      'start restarted')

    def _add_misalignment(self, msg: Vector3Stamped) -> None:
        sample = misalignment_sample(msg)
        if sample.z_ignored != 0.0:
            self.get_logger().warning('shaft/misalignment vector.z is not zero; it is ignored '
                                      '(x, y = tilt about x, y)', throttle_duration_sec=5.0)
        self.pairer.add_misalignment(sample)

    # ---------------------------------------------------------------- solving
    def _solve_ready(self) -> None:
        try:
            for queued in _drain(self.sub_misalignment):    # the newest tilts first
                self._add_misalignment(queued)
            decided = list(self.pairer.ready(time.monotonic()))
            if not decided:
                return
            # Solve the newest max_backlog in stamp order, each warm-started from the one
            # before (a node that fell behind after a slow solve catches up); older ones are
            # dropped (counted) - the backlog never grows without bound.
            keep = self.get_parameter('max_backlog').value
            self.core.dropped += max(0, len(decided) - keep)
            for wrench, misalignment in decided[-keep:]:
                self._solve_one(wrench, misalignment)
        except Exception as err:        # a callback must never kill the node
            if self.context.ok():
                self.get_logger().error(f'unexpected error while pairing: {err!r}',
                                        throttle_duration_sec=5.0)
        finally:
            if not self.context.ok():
                return
            if not self.pairer.pending:
                self.pairing_timer.cancel()
            elif self.pairing_timer.is_canceled():
                self.pairing_timer.reset()

    def _solve_one(self, wrench, misalignment) -> None:
        """Solve and publish one wrench; an exception costs this wrench only (counted failed)."""
        try:
            outcome = self.core.process(wrench, misalignment)
        except Exception as err:        # a callback must never kill the node
            self.core.failed += 1
            self.get_logger().error(f'unexpected error while solving: {err!r}',
                                    throttle_duration_sec=5.0)
            return
        try:
            self._publish(outcome)
        except Exception as err:        # solved and counted; its outputs are lost
            if self.context.ok():       # (a stop mid-burst invalidates the context: no error)
                self.get_logger().error(f'unexpected error while publishing: {err!r}',
                                        throttle_duration_sec=5.0)

    def _publish(self, outcome: Outcome) -> None:
        result = outcome.result
        if result is not None:
            arrays, layout = roller_arrays(result)
            for name in PUBLISH_ORDER:
                publisher = self.pub_arrays[name]
                if publisher.get_subscription_count():      # nobody listening: skip it
                    publisher.publish(array_message(RCLPY_TYPES, arrays[name], layout))
            if self.pub_slices:
                arrays, layout = slice_arrays(result)
                for name, values in arrays.items():
                    self.pub_slices[name].publish(array_message(RCLPY_TYPES, values, layout))
            if self.pub_scalars.get_subscription_count():
                self.pub_scalars.publish(array_message(RCLPY_TYPES, *scalars(
                    result, outcome.life, outcome.damage)))
            self._maybe_markers(result)
        self.window.add(outcome.statuses, outcome.wrench.stamp_ns)
        self.last_frame = outcome.wrench.frame_id
        self._flush_diagnostics(force=False)

    def _flush_diagnostics(self, force: bool) -> None:
        """Publish the window's statuses once diagnostics_period has passed (or ``force``)."""
        if not self.window.wrenches:
            return
        now = time.monotonic()
        if not force and now - self.last_diag_wall < self.get_parameter(
                'diagnostics_period').value:
            return
        self.last_diag_wall = now
        stamp = self.window.last_stamp_ns
        self.pub_diag.publish(diagnostics_message(RCLPY_TYPES, self.window.flush(), stamp,
                                                  self.last_frame))

    def _maybe_markers(self, result) -> None:
        rate = self.get_parameter('marker_rate').value
        now = time.monotonic()
        if rate <= 0.0 or now - self.last_marker_wall < 1.0 / rate:
            return
        # Nobody is looking (no RViz): skip the 80 markers, about 1.5 ms per array here.
        if self.pub_markers.get_subscription_count() == 0:
            return
        self.last_marker_wall = now
        if self.markers is None:
            self.markers = self._marker_template()
        stamp = self.get_clock().now().to_msg()
        peak = max(float(result.outer.max()), 1e-9)
        for m, load in zip(self.markers.markers, result.outer.ravel()):
            m.header.stamp = stamp
            share = float(load) / peak
            m.color.r, m.color.g, m.color.b = share, 0.2, 1.0 - share
            m.color.a = 0.3 if load <= 0.0 else 1.0
        self.pub_markers.publish(self.markers)

    def _marker_template(self) -> MarkerArray:
        """Return the rollers as cylinders on the pitch circle, row-major (poses never change)."""
        g = self.model.geometry
        frame = self.get_parameter('marker_frame').value
        markers = MarkerArray()
        for i, z_mm in enumerate(g.row_z):
            z_m = z_mm * 1e-3
            for j, psi in enumerate(g.psi[:g.n_rollers]):
                m = Marker()
                m.header.frame_id = frame
                m.ns = f'row{i + 1}'
                m.id = j
                m.type = Marker.CYLINDER
                m.action = Marker.ADD
                m.pose.position.x = g.r_c * 1e-3 * math.cos(psi)
                m.pose.position.y = g.r_c * 1e-3 * math.sin(psi)
                m.pose.position.z = z_m
                m.pose.orientation.w = 1.0
                m.scale.x = m.scale.y = g.d_m * 1e-3
                m.scale.z = g.l_we * 1e-3
                markers.markers.append(m)
        return markers

    def _check_stale(self) -> None:
        period = self.get_parameter('diagnostics_period').value
        if self.window.wrenches and time.monotonic() - self.last_diag_wall >= period:
            self._flush_diagnostics(force=True)          # the last window of a stream
        timeout = self.get_parameter('input_timeout').value
        last = self.last_wrench_wall
        idle = None if last is None else time.monotonic() - last
        if (idle is not None and idle < timeout) or self.stale_reported:
            return
        self.stale_reported = idle is not None
        text = ('no wrench received yet' if idle is None
                else f'no wrench for {idle:.1f} s (input_timeout {timeout:g} s)')
        statuses = stale_statuses(text, self.core.counts(), self.settings,
                                  self.model.geometry.n_rows)
        self.pub_diag.publish(diagnostics_message(
            RCLPY_TYPES, statuses, self.get_clock().now().nanoseconds, ''))


def _drain(subscription):
    """Take the messages already waiting on a subscription (rclpy's own take call)."""
    out = []
    try:
        for _ in range(MAX_DRAIN):
            with subscription.handle:
                taken = subscription.handle.take_message(subscription.msg_type,
                                                         subscription.raw)
            if taken is None:
                break
            out.append(taken[0])
    except (AttributeError, TypeError):       # an rclpy without this call: no draining
        pass
    return out


def main(args=None) -> int:
    """Run the node until SIGINT/SIGTERM; exit 0 on a clean stop, 2 on a bad parameter."""
    rclpy.init(args=args)
    node = None
    try:
        node = BearingMonitorNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (InvalidParameterValueException, ParameterException) as err:
        print(f'bearing_monitor: error: {err}', file=sys.stderr)
        return 2
    except Exception:
        # A signal shuts the context down while spin() may be building its wait set; rclpy
        # then raises RCLError ("the given context is not valid") instead of
        # ExternalShutdownException (seen about 1 stop in 5 here). That is still a clean stop.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
