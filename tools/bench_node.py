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
Live-node benchmark for ``make bench``: end-to-end latency and sustained rate.

``bearing_monitor`` runs as its own process; this process publishes case (a)-type wrenches
(Fx 1090 kN, Fz 500 kN + 10 kN slow sine + noise) with a misalignment sample of the same stamp
published just before (so pairing adds no wait), and times each wrench from publish to the
arrival of the ``/diagnostics`` message carrying its stamp (the node publishes
``roller_loads/outer`` just before it, so this is an upper bound for that topic).
"""

from __future__ import annotations

import collections
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np

from .machine import StealMeter

RUN_SECONDS = 30.0


def run_rate(rate_hz: float, seconds: float = RUN_SECONDS) -> dict:
    """Publish at ``rate_hz`` for ``seconds``; return latency and accounting figures."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST)
    # Per-wrench /diagnostics (diagnostics_period 0): the bench matches each roller_loads/outer
    # arrival with the stamp of its diagnostics; the node's work is the same either way.
    node = subprocess.Popen([sys.executable, '-m', 'tdirb_ros.node', '--ros-args', '-p',
                             'diagnostics_period:=0.0'], env=dict(os.environ),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    bench = rclpy.create_node('tdirb_bench')
    # One executor for the whole run: rclpy.spin_once(node) adds and removes the node on every
    # call, which rebuilds the wait set each time (measured: arrivals here 0.2 ms later at the
    # median, 0.6 ms at p99, at 50 Hz).
    executor = SingleThreadedExecutor()
    executor.add_node(bench)
    pub_w = bench.create_publisher(WrenchStamped, '/shaft/wrench', qos)
    pub_m = bench.create_publisher(Vector3Stamped, '/shaft/misalignment', qos)
    sent, got, got_outer, last, solve_ms, heard = {}, {}, {}, {}, [], []
    # roller_loads/outer has no header: its arrivals are matched in order with the
    # /diagnostics stamps (the node publishes both for every solved wrench, outer first).
    outer_times, diag_stamps = collections.deque(), collections.deque()

    def match():
        while outer_times and diag_stamps:
            got_outer[diag_stamps.popleft()] = outer_times.popleft()

    def on_outer(msg):
        outer_times.append(time.monotonic())
        match()

    def on_diag(msg):
        heard.append(True)
        if msg.status and msg.status[-1].name == '/bearing_monitor: solver':
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            got[stamp] = time.monotonic()
            values = {kv.key: kv.value for kv in msg.status[-1].values}
            last['values'] = values
            if 'Solve time (ms)' in values:       # a solved wrench (it also has arrays)
                diag_stamps.append(stamp)
                solve_ms.append(float(values['Solve time (ms)']))
                match()
    bench.create_subscription(DiagnosticArray, '/diagnostics', on_diag, qos)
    bench.create_subscription(Float64MultiArray, '/roller_loads/outer', on_outer, qos)
    rng = np.random.default_rng(3)
    try:
        deadline = time.monotonic() + 20.0
        # Both directions matched before the first wrench: the node subscribes to ours, and
        # its diagnostics reach us (its STALE status, once a second before any wrench; else
        # the first answers would be lost to discovery, not to the node).
        while time.monotonic() < deadline and (
                pub_w.get_subscription_count() == 0 or pub_m.get_subscription_count() == 0
                or not heard or bench.count_publishers('/roller_loads/outer') == 0):
            executor.spin_once(timeout_sec=0.05)
        period = 1.0 / rate_hz
        start = time.monotonic()
        k = 0
        while True:
            now = time.monotonic()
            due = start + k * period
            if now >= due:
                if now - start >= seconds:
                    break
                stamp = 1_767_225_600 * 10**9 + k * int(period * 1e9)
                m = Vector3Stamped()
                w = WrenchStamped()
                for msg in (m, w):
                    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
                    msg.header.frame_id = 'bearing'
                m.vector.x, m.vector.y = (float(v) for v in rng.normal(0.0, 1e-5, 2))
                w.wrench.force.x = 1090e3 + float(rng.normal(0.0, 2e3))
                w.wrench.force.z = 500e3 + 10e3 * math.sin(2 * math.pi * 0.1 * k * period) \
                    + float(rng.normal(0.0, 2e3))
                pub_m.publish(m)
                sent[stamp] = time.monotonic()
                pub_w.publish(w)
                k += 1
            # Sleep in the wait set until the next message is due (it wakes on arriving data
            # too): a busy loop here would take the CPU the node under test needs.
            executor.spin_once(timeout_sec=max(0.0, start + k * period - time.monotonic()))
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()
        bench.destroy_node()
        rclpy.try_shutdown()
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=15)
        except subprocess.TimeoutExpired:
            node.kill()
    lat = np.array([(got[s] - sent[s]) * 1e3 for s in sorted(sent) if s in got])
    lat_outer = np.array([(got_outer[s] - sent[s]) * 1e3 for s in sorted(sent) if s in got_outer])
    stamps = sorted(s for s in sent if s in got)
    n = len(stamps)
    first = np.median(lat[: max(1, n // 6)]) if n else math.nan
    final = np.median(lat[-max(1, n // 6):]) if n else math.nan
    values = last.get('values', {})
    return {'rate': rate_hz, 'published': len(sent), 'answered': n,
            'median_ms': float(np.median(lat)) if n else math.nan,
            'p99_ms': float(np.percentile(lat, 99)) if n else math.nan,
            'max_ms': float(lat.max()) if n else math.nan,
            'first_ms': float(first), 'last_ms': float(final),
            'outer_median_ms': float(np.median(lat_outer)) if lat_outer.size else math.nan,
            'outer_p99_ms': float(np.percentile(lat_outer, 99)) if lat_outer.size else math.nan,
            'solve_median_ms': float(np.median(solve_ms)) if solve_ms else math.nan,
            'solve_p99_ms': float(np.percentile(solve_ms, 99)) if solve_ms else math.nan,
            'dropped': values.get('Dropped', '?'), 'failed': values.get('Failed', '?')}


def node_section(rates=(50.0, 100.0, 200.0, 400.0)) -> list:
    """Markdown lines for BENCHMARKS.md."""
    lines = ['', f'## Live node (`bearing_monitor` process, loopback DDS, {RUN_SECONDS:.0f} s '
             'per rate)', '',
             '| rate Hz | published | answered | outer median ms | outer p99 ms | diagnostics '
             'median / p99 / max ms | median first / last sixth ms | in-node solve median / '
             'p99 ms | node dropped | node failed | CPU stolen % |',
             '|---|---|---|---|---|---|---|---|---|---|---|']
    sustained = None
    for rate in rates:
        steal = StealMeter()
        r = run_rate(rate)
        stolen = steal.share()
        lines.append(f'| {r["rate"]:.0f} | {r["published"]} | {r["answered"]} | '
                     f'{r["outer_median_ms"]:.2f} | {r["outer_p99_ms"]:.2f} | '
                     f'{r["median_ms"]:.2f} / {r["p99_ms"]:.2f} / {r["max_ms"]:.1f} | '
                     f'{r["first_ms"]:.2f} / {r["last_ms"]:.2f} | '
                     f'{r["solve_median_ms"]:.2f} / {r["solve_p99_ms"]:.2f} | '
                     f'{r["dropped"]} | {r["failed"]} | '
                     f'{"n/a" if stolen is None else f"{stolen:.0f}"} |')
        print(lines[-1], file=sys.stderr)
        kept_up = (r['answered'] == r['published'] and str(r['dropped']) == '0'
                   and r['last_ms'] < 3.0 * max(r['first_ms'], 1.0))
        if kept_up:
            sustained = rate
    lines += ['', 'Latency: wrench published -> its roller_loads/outer received (the node '
              'publishes it first; the array has no header, so arrivals are matched in order '
              'with the /diagnostics stamps, which arrive last). "Sustained" = every wrench '
              'answered, none dropped, and the last-sixth median latency below 3x the '
              'first-sixth one (no growing backlog). The in-node solve time is the one the '
              'node reports in its diagnostics; "CPU stolen" is the share the hypervisor took '
              'from this VM during that run. '
              'Highest rate sustained here: '
              + (f'{sustained:.0f} Hz.' if sustained else 'none of the rates tried.'),
              'Targets (issue 4): p99 <= 10 ms at 50 Hz; >= 200 Hz sustained.', '']
    return lines
