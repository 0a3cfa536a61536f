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
Inbound message converters, duck-typed (no ROS imports).

They read attribute paths (``msg.wrench.force.x``) that rclpy messages and rosbags
dataclasses share, so node and replay use the same code.

No ROS imports. Bad fields do not raise: the sample carries ``error`` naming the field, so
every input still produces one outcome (an ERROR diagnostic).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Tuple

from .core.checks import number_problem
from .core.loadcase import MAX_ABS_DISPLACEMENT, MAX_ABS_LOAD

# The core's LoadCase bounds, checked here already so that the error names the message field.
MAX_ABS_TILT = MAX_ABS_DISPLACEMENT[3]        # rad


@dataclass(frozen=True)
class WrenchSample:
    """A shaft wrench in SI: loads (Fx, Fy, Fz [N], Mx, My [N m]) and drive torque Mz."""

    stamp_ns: int
    frame_id: str
    loads: Tuple[float, float, float, float, float]
    torque_z: float
    error: Optional[str] = None
    log_ns: Optional[int] = None       # bag log time, set by the replay (outputs carry it)


@dataclass(frozen=True)
class MisalignmentSample:
    """A measured misalignment: tilts about x and y [rad]; z is not used (``z_ignored``)."""

    stamp_ns: int
    frame_id: str
    tilt_x: float
    tilt_y: float
    z_ignored: float = 0.0
    error: Optional[str] = None


@dataclass(frozen=True)
class SpeedSample:
    """The inner ring's speed relative to the outer ring [rad/s] (twist.angular.z)."""

    stamp_ns: int
    frame_id: str
    omega: float
    error: Optional[str] = None


# The fastest shaft speed accepted [rad/s]: 100 rpm is 8x the rated speed of a 5 MW
# direct-drive rotor; more is a unit mistake (rpm for rad/s).
MAX_ABS_SPEED = 100.0 * 2.0 * math.pi / 60.0


def speed_sample(msg) -> SpeedSample:
    """Convert a geometry_msgs/TwistStamped (``twist.angular.z`` [rad/s])."""
    omega = float(msg.twist.angular.z)
    return SpeedSample(stamp_to_ns(msg.header.stamp), msg.header.frame_id, omega,
                       _check('twist.angular.z', omega, MAX_ABS_SPEED, 'rad/s'))


def stamp_to_ns(stamp) -> int:
    """Return builtin_interfaces/Time as integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _check(name: str, value: float, limit: float, unit: str) -> Optional[str]:
    return number_problem(name, value, unit, magnitude=limit)


def wrench_sample(msg) -> WrenchSample:
    """Convert a geometry_msgs/WrenchStamped (rclpy or rosbags) to a :class:`WrenchSample`."""
    f, t = msg.wrench.force, msg.wrench.torque
    values = (float(f.x), float(f.y), float(f.z), float(t.x), float(t.y))
    names = ('wrench.force.x', 'wrench.force.y', 'wrench.force.z', 'wrench.torque.x',
             'wrench.torque.y')
    error = None
    for name, value in zip(names, values):
        error = error or _check(name, value, MAX_ABS_LOAD, 'N' if 'force' in name else 'N m')
    mz = float(t.z)
    error = error or _check('wrench.torque.z', mz, MAX_ABS_LOAD, 'N m')
    return WrenchSample(stamp_to_ns(msg.header.stamp), msg.header.frame_id, values, mz, error)


def misalignment_sample(msg) -> MisalignmentSample:
    """Convert a geometry_msgs/Vector3Stamped (x, y = tilt about x, y [rad])."""
    v = msg.vector
    tx, ty, tz = float(v.x), float(v.y), float(v.z)
    error = _check('vector.x', tx, MAX_ABS_TILT, 'rad') or _check('vector.y', ty,
                                                                  MAX_ABS_TILT, 'rad')
    return MisalignmentSample(stamp_to_ns(msg.header.stamp), msg.header.frame_id, tx, ty,
                              tz if math.isfinite(tz) else 0.0, error)
