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

"""Inbound message conversion: any object with the message's attribute paths will do."""

from types import SimpleNamespace as NS

from tdirb_ros.messages import misalignment_sample, stamp_to_ns, wrench_sample


def _header(sec=3, nanosec=250, frame='bearing'):
    return NS(stamp=NS(sec=sec, nanosec=nanosec), frame_id=frame)


def _wrench(fx=1090e3, fy=0.0, fz=350e3, mx=1.0, my=2.0, mz=3.0):
    return NS(header=_header(), wrench=NS(force=NS(x=fx, y=fy, z=fz),
                                          torque=NS(x=mx, y=my, z=mz)))


def _vector(x=1e-3, y=-2e-3, z=0.0):
    return NS(header=_header(), vector=NS(x=x, y=y, z=z))


def test_stamps_are_integer_nanoseconds():
    assert stamp_to_ns(NS(sec=3, nanosec=250)) == 3_000_000_250


def test_a_wrench_becomes_five_loads_and_a_drive_torque():
    sample = wrench_sample(_wrench())
    assert sample.loads == (1090e3, 0.0, 350e3, 1.0, 2.0) and sample.torque_z == 3.0
    assert (sample.stamp_ns, sample.frame_id, sample.error) == (3_000_000_250, 'bearing', None)


def test_a_bad_wrench_field_is_named_not_raised():
    assert 'wrench.force.y is not finite' in wrench_sample(_wrench(fy=float('nan'))).error
    assert 'wrench.torque.x = 1e+12 N m is beyond' in wrench_sample(_wrench(mx=1e12)).error
    assert 'wrench.torque.z' in wrench_sample(_wrench(mz=float('inf'))).error


def test_a_misalignment_is_two_tilts_and_an_ignored_z():
    sample = misalignment_sample(_vector(z=0.5))
    assert (sample.tilt_x, sample.tilt_y, sample.z_ignored, sample.error) == (
        1e-3, -2e-3, 0.5, None)
    assert misalignment_sample(_vector(z=float('nan'))).z_ignored == 0.0


def test_a_bad_tilt_is_named():
    assert 'vector.x is not finite' in misalignment_sample(_vector(x=float('inf'))).error
    assert 'vector.y = 0.5 rad is beyond' in misalignment_sample(_vector(y=0.5)).error
