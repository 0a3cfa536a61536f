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
Write small rosbag2 files of shaft wrench and misalignment samples (rosbags, no rclpy).

Used for the bundled sample bags (``python -m tools.bagtools bags``), by the tests and by the
bench. The bundled bags are deterministic: fixed start time, fixed seed, fixed rates.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
import shutil
import sys
from typing import Iterable, List, Optional, Sequence, Tuple

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.rosbag2 import Writer

from tdirb_ros.bag_replay import INFINITE, MISALIGNMENT_TYPE, STORAGES, TYPESTORE, WRENCH_TYPE

# Sensor streams are recorded with sensor-data QoS (best effort, keep last 5).
SENSOR_QOS = Qos(QosHistory.KEEP_LAST, 5, QosReliability.BEST_EFFORT, QosDurability.VOLATILE,
                 INFINITE, INFINITE, QosLiveliness.AUTOMATIC, INFINITE, False)
START_NS = 1_767_225_600 * 1_000_000_000        # 2026-01-01T00:00:00Z, a fixed bag start
TRANSPORT_DELAY_NS = 2_000_000                   # recorded log time = stamp + 2 ms
MISALIGNMENT_OFFSET_NS = 5_000_000               # the tilt sensor samples 5 ms after the wrench
SPEED_OFFSET_NS = 10_000_000                     # the speed encoder 10 ms after the wrench
SPEED_TYPE = 'geometry_msgs/msg/TwistStamped'
RATED_RPM = 12.1                                 # the paper's rated rotor speed
RATED_WIND = 11.4                                # m/s, where the 5 MW rotor reaches it
SPEED_NOISE_RPM = 0.05                           # sigma of the encoder noise


@dataclass(frozen=True)
class Sample:
    """One pair of sensor samples: stamp [ns], wrench (Fx..Mz, SI) and tilts [rad]."""

    stamp_ns: int
    wrench: Tuple[float, float, float, float, float, float]
    tilt: Optional[Tuple[float, float]]
    speed: Optional[float] = None          # shaft speed [rad/s], on /shaft/speed


def _time(stamp_ns: int):
    return TYPESTORE.types['builtin_interfaces/msg/Time'](sec=stamp_ns // 1_000_000_000,
                                                          nanosec=stamp_ns % 1_000_000_000)


def wrench_msg(stamp_ns: int, values: Sequence[float], frame_id: str = 'bearing'):
    """Build a rosbags geometry_msgs/WrenchStamped (force N, torque N m)."""
    t = TYPESTORE.types
    v3 = t['geometry_msgs/msg/Vector3']
    return t[WRENCH_TYPE](
        header=t['std_msgs/msg/Header'](stamp=_time(stamp_ns), frame_id=frame_id),
        wrench=t['geometry_msgs/msg/Wrench'](force=v3(x=values[0], y=values[1], z=values[2]),
                                             torque=v3(x=values[3], y=values[4], z=values[5])))


def misalignment_msg(stamp_ns: int, tilt_x: float, tilt_y: float, frame_id: str = 'bearing'):
    """Build a rosbags geometry_msgs/Vector3Stamped (x, y = tilt about x, y [rad])."""
    t = TYPESTORE.types
    return t[MISALIGNMENT_TYPE](
        header=t['std_msgs/msg/Header'](stamp=_time(stamp_ns), frame_id=frame_id),
        vector=t['geometry_msgs/msg/Vector3'](x=tilt_x, y=tilt_y, z=0.0))


def speed_msg(stamp_ns: int, omega: float, frame_id: str = 'bearing'):
    """Build a rosbags geometry_msgs/TwistStamped (angular.z = shaft speed [rad/s])."""
    t = TYPESTORE.types
    v3 = t['geometry_msgs/msg/Vector3']
    return t[SPEED_TYPE](
        header=t['std_msgs/msg/Header'](stamp=_time(stamp_ns), frame_id=frame_id),
        twist=t['geometry_msgs/msg/Twist'](linear=v3(x=0.0, y=0.0, z=0.0),
                                           angular=v3(x=0.0, y=0.0, z=omega)))


def write_bag(path: Path, samples: Iterable[Sample], storage: str = 'mcap',
              wrench_topic: str = '/shaft/wrench',
              misalignment_topic: str = '/shaft/misalignment', overwrite: bool = False,
              speed_topic: str = '/shaft/speed') -> int:
    """Write samples to a new bag; return the number of messages written."""
    path = Path(path)
    if overwrite:
        shutil.rmtree(path, ignore_errors=True)
    count = 0
    with Writer(path, version=9, storage_plugin=STORAGES[storage]) as writer:
        cw = writer.add_connection(wrench_topic, WRENCH_TYPE, typestore=TYPESTORE,
                                   offered_qos_profiles=[SENSOR_QOS])
        cm = writer.add_connection(misalignment_topic, MISALIGNMENT_TYPE, typestore=TYPESTORE,
                                   offered_qos_profiles=[SENSOR_QOS])
        cs = None
        for s in samples:
            if s.speed is not None:
                if cs is None:
                    cs = writer.add_connection(speed_topic, SPEED_TYPE, typestore=TYPESTORE,
                                               offered_qos_profiles=[SENSOR_QOS])
                stamp = s.stamp_ns + SPEED_OFFSET_NS
                writer.write(cs, stamp + TRANSPORT_DELAY_NS, TYPESTORE.serialize_cdr(
                    speed_msg(stamp, s.speed), SPEED_TYPE))
                count += 1
            writer.write(cw, s.stamp_ns + TRANSPORT_DELAY_NS,
                         TYPESTORE.serialize_cdr(wrench_msg(s.stamp_ns, s.wrench), WRENCH_TYPE))
            count += 1
            if s.tilt is not None:
                stamp = s.stamp_ns + MISALIGNMENT_OFFSET_NS
                writer.write(cm, stamp + TRANSPORT_DELAY_NS, TYPESTORE.serialize_cdr(
                    misalignment_msg(stamp, *s.tilt), MISALIGNMENT_TYPE))
                count += 1
    return count


def drive_torque(wind: float) -> float:
    """Rotor torque [N m] of the 5 MW turbine: cubic below 11.4 m/s rated, 3.95 MN m above."""
    rated = 5e6 / (12.1 * 2 * np.pi / 60)       # P / omega at 12.1 rpm (paper section 3)
    return rated * min(1.0, (wind / 11.4) ** 3)


WRENCH_NOISE = (2e3, 2e3, 2e3, 500.0, 500.0, 5e3)   # sigma of Fx..Mz noise, N and N m
TILT_NOISE = 1e-5                                    # sigma of tilt noise, rad


def rotor_speed(wind: float) -> float:
    """Rotor speed [rad/s] of the 5 MW turbine: proportional to the wind up to rated."""
    return RATED_RPM * min(1.0, wind / RATED_WIND) * 2.0 * np.pi / 60.0


def _stepped(nominals, rate_hz: float, seconds_per_step: float, seed: int,
             speeds=None) -> List[Sample]:
    """Hold each nominal (wrench 6-tuple, tilts) for a step at rate_hz, with seeded noise."""
    rng = np.random.default_rng(seed)
    speed_rng = np.random.default_rng(seed + 100)     # its own stream: the loads stay as they were
    n = int(rate_hz * seconds_per_step)
    out = []
    for k, (wrench, tilt) in enumerate(nominals):
        for i in range(n):
            stamp = START_NS + int((k * n + i) * 1e9 / rate_hz)
            noisy = np.array(wrench) + rng.normal(0.0, WRENCH_NOISE)
            tilts = np.array(tilt) + rng.normal(0.0, TILT_NOISE, 2)
            speed = None if speeds is None else float(
                speeds[k] + speed_rng.normal(0.0, SPEED_NOISE_RPM) * 2.0 * np.pi / 60.0)
            out.append(Sample(stamp, tuple(float(v) for v in noisy),
                              tuple(float(v) for v in tilts), speed))
    return out


def paper_axial_sweep(rate_hz: float = 20.0, seconds_per_step: float = 2.0,
                      seed: int = 1) -> List[Sample]:
    """Paper case (a): Fx = 1090 kN, wind 4 -> 25 m/s (+1 m/s a step), Fz 350 -> 650 kN."""
    winds = np.arange(4, 26)
    return _stepped([((1090e3, 0.0, 350e3 + 300e3 * k / (winds.size - 1), 0.0, 0.0,
                       drive_torque(wind)), (0.0, 0.0)) for k, wind in enumerate(winds)],
                    rate_hz, seconds_per_step, seed, [rotor_speed(w) for w in winds])


def paper_misalignment_sweep(rate_hz: float = 20.0, seconds_per_step: float = 1.0,
                             seed: int = 2) -> List[Sample]:
    """Paper case (b): Fx = 1090 kN, Fz = 550 kN, tilt_y 1 -> 4 mrad in 0.1 mrad steps."""
    return _stepped([((1090e3, 0.0, 550e3, 0.0, 0.0, drive_torque(12.0)), (0.0, gamma))
                     for gamma in np.linspace(1e-3, 4e-3, 31)], rate_hz, seconds_per_step, seed,
                    [rotor_speed(12.0)] * 31)


BUNDLED = {'paper_axial_sweep': paper_axial_sweep,
           'paper_misalignment_sweep': paper_misalignment_sweep}


def make_bundled_bags(directory: Path, storage: str = 'mcap') -> List[Path]:
    """(Re)write the bundled sample bags into ``directory``; return their paths."""
    paths = []
    for name, make in BUNDLED.items():
        path = Path(directory) / name
        write_bag(path, make(), storage=storage, overwrite=True)
        paths.append(path)
    return paths


def main(argv=None) -> int:
    """Write the bundled bags into the directory given (default ``bags``)."""
    parser = argparse.ArgumentParser(prog='python -m tools.bagtools',
                                     description='(Re)write the bundled sample bags.')
    parser.add_argument('output_dir', type=Path, nargs='?', default=Path('bags'))
    parser.add_argument('--storage', choices=tuple(STORAGES), default='mcap')
    args = parser.parse_args(argv)
    for path in make_bundled_bags(args.output_dir, args.storage):
        print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
