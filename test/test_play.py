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

"""``tdirb play`` publishes a bag over DDS; a probe subscriber receives it, in order."""

import os
import subprocess
import sys
import time

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from tools.bagtools import Sample, START_NS, write_bag


def test_play_publishes_the_bag_in_order(tmp_path):
    n = 20
    samples = [Sample(START_NS + k * 10_000_000, (1e3 * k, 0, 0, 0, 0, 0), (0.0, 1e-6 * k))
               for k in range(n)]
    bag = tmp_path / 'in'
    write_bag(bag, samples)
    ctx = Context()
    rclpy.init(context=ctx)
    probe = rclpy.create_node('play_probe', context=ctx)
    got = {'w': [], 'm': []}
    # Reliable, as play publishes: a best-effort probe may miss one when the machine is busy.
    every = QoSProfile(depth=n, reliability=ReliabilityPolicy.RELIABLE)
    probe.create_subscription(WrenchStamped, '/shaft/wrench',
                              lambda m: got['w'].append(m.wrench.force.x), every)
    probe.create_subscription(Vector3Stamped, '/shaft/misalignment',
                              lambda m: got['m'].append(m.vector.y), every)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(probe)
    proc = subprocess.Popen([sys.executable, '-m', 'tdirb_ros.cli', 'play', str(bag),
                             '--rate', '2', '--wait-for-subscribers', '10'],
                            env=dict(os.environ), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and (len(got['w']) < n or len(got['m']) < n):
            executor.spin_once(timeout_sec=0.05)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        executor.shutdown()
        probe.destroy_node()
        ctx.try_shutdown()
    assert proc.returncode == 0, err
    assert f'{2 * n} messages published' in err
    assert got['w'] == [1e3 * k for k in range(n)]
    assert got['m'] == [1e-6 * k for k in range(n)]


def test_play_refuses_a_missing_topic(tmp_path):
    bag = tmp_path / 'in'
    write_bag(bag, [Sample(START_NS, (0,) * 6, None)])
    done = subprocess.run([sys.executable, '-m', 'tdirb_ros.cli', 'play', str(bag), '--topics',
                           '/nope'], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and 'no topic /nope' in done.stderr
