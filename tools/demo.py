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
``make demo``: the live monitor on a bundled bag, over loopback DDS, in under a minute.

Starts ``bearing_monitor`` and ``tdirb play`` (the bundled misalignment sweep) as processes,
listens to ``/diagnostics``, prints one line per second, then a summary; replays the same bag
offline, writes the plots, and prints the paper's case (a) figures beside the model's.
"""

import argparse
import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

from tdirb_ros.core import BearingModel, LoadCase
from tdirb_ros.health import LEVEL_NAMES as LEVELS

ROOT = Path(__file__).resolve().parents[1]
# Paper (seed-paper.md, section 3.1 text): row-1 / row-2 raceway load and flange load at psi = 0.
PAPER = {350e3: (89.98, 34.84, 2.769, 1.072), 650e3: (108.2, 9.148, 3.331, 0.2816)}


def paper_table(model: BearingModel) -> list:
    """Return lines comparing the model with the paper's case (a) figures."""
    lines = ['paper case (a), Fx = 1090 kN, tilts 0: model vs paper (Q_o row 1, Q_o row 2, '
             'Q_f row 1, Q_f row 2 at psi = 0, kN)']
    for fz, paper in PAPER.items():
        r = model.solve(LoadCase.from_components(fx=1090e3, fz=fz, tilt_x=0.0, tilt_y=0.0))
        ours = (r.outer[0, 0] / 1e3, r.outer[1, 0] / 1e3, r.flange[0, 0] / 1e3,
                r.flange[1, 0] / 1e3)
        lines.append(f'  Fz {fz / 1e3:.0f} kN: ' + '  '.join(
            f'{o:.4g} vs {p:.4g} ({100 * (o / p - 1):+.1f} %)' for o, p in zip(ours, paper)))
    return lines


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def main(argv=None) -> int:
    """Run the demo; exit 0 when the node produced outputs and stopped cleanly."""
    parser = argparse.ArgumentParser(prog='python -m tools.demo', description=__doc__)
    parser.add_argument('--bag', type=Path, default=ROOT / 'bags' / 'paper_misalignment_sweep')
    parser.add_argument('--rate', type=float, default=1.5, help='playback speed factor')
    parser.add_argument('--output-dir', type=Path, default=ROOT / 'out' / 'demo')
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', '42')
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from rclpy.qos import qos_profile_sensor_data
    from tdirb_ros.bag_replay import replay, written_by_replay
    from tdirb_ros.damage import life_summary_files, write_life_summary
    from tdirb_ros.plots import plot_bag, plot_solve

    print(f'tdirb demo: bearing_monitor + tdirb play {args.bag.name} (x{args.rate:g}), '
          f'loopback DDS, domain {os.environ["ROS_DOMAIN_ID"]}', flush=True)
    out = args.output_dir
    out.mkdir(parents=True, exist_ok=True)
    node_log = open(out / 'bearing_monitor.log', 'w')
    play_log = open(out / 'play.log', 'w')
    node = subprocess.Popen([sys.executable, '-m', 'tdirb_ros.node'], env=dict(os.environ),
                            stdout=node_log, stderr=subprocess.STDOUT)
    rclpy.init()
    listener = rclpy.create_node('tdirb_demo_listener')
    latest = {'diag': None, 'fz': math.nan, 'tilt': math.nan, 'n_diag': 0}
    levels = dict.fromkeys(LEVELS, 0)

    def on_diag(msg):
        if msg.status and msg.status[-1].name == '/bearing_monitor: solver':
            latest['diag'] = msg
            latest['n_diag'] += 1
            levels[max(s.level[0] for s in msg.status)] += 1

    listener.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)
    listener.create_subscription(WrenchStamped, '/shaft/wrench',
                                 lambda m: latest.update(fz=m.wrench.force.z),
                                 qos_profile_sensor_data)
    listener.create_subscription(Vector3Stamped, '/shaft/misalignment',
                                 lambda m: latest.update(tilt=m.vector.y),
                                 qos_profile_sensor_data)
    play = subprocess.Popen([sys.executable, '-m', 'tdirb_ros.cli', 'play', str(args.bag),
                             '--rate', str(args.rate), '--wait-for-subscribers', '15'],
                            env=dict(os.environ), stdout=play_log, stderr=subprocess.STDOUT)
    print('    t s   Fz kN  tilt_y mrad |  row 1: max load kN  non-contact arc deg |'
          '  row 2: max load kN  non-contact arc deg | level (why, when not OK)')
    start = time.monotonic()
    next_line = start + 1.0
    try:
        while play.poll() is None:
            rclpy.spin_once(listener, timeout_sec=0.05)
            if time.monotonic() >= next_line:
                next_line += 1.0
                d = latest['diag']
                if d is None:
                    print(f'  {time.monotonic() - start:5.1f}   waiting for the first result',
                          flush=True)
                    continue
                r1, r2, solver = (_values(s) for s in d.status[:3]) if len(d.status) == 3 \
                    else ({}, {}, {})
                worst = max(d.status, key=lambda s: s.level[0])
                level = LEVELS[worst.level[0]]
                why = f' ({worst.name.split(": ")[-1]}: {worst.message})' if worst.level[0] else ''
                print(f'  {time.monotonic() - start:5.1f}  {latest["fz"] / 1e3:6.1f}  '
                      f'{latest["tilt"] * 1e3:11.2f} | '
                      f'{float(r1.get("Max contact load (N)", "nan")) / 1e3:19.1f}  '
                      f'{math.degrees(float(r1.get("Non-contact arc (rad)", "nan"))):19.1f} | '
                      f'{float(r2.get("Max contact load (N)", "nan")) / 1e3:19.1f}  '
                      f'{math.degrees(float(r2.get("Non-contact arc (rad)", "nan"))):19.1f} | '
                      f'{level}{why}', flush=True)
        for _ in range(20):                      # collect the last outputs
            rclpy.spin_once(listener, timeout_sec=0.05)
    finally:
        node.send_signal(signal.SIGINT)
        node_rc = node.wait(timeout=15)
        if play.poll() is None:
            play.kill()
        node_log.close()
        play_log.close()
        last = latest['diag']
        listener.destroy_node()
        rclpy.try_shutdown()
    solver = _values(last.status[-1]) if last is not None else {}
    print(f'summary: {latest["n_diag"]} diagnostics received (about 1 Hz, each the worst of its '
          'window); levels '
          + ', '.join(f'{LEVELS[k]} {v}' for k, v in levels.items())
          + f'; node counts: received {solver.get("Received", "?")}, solved '
          f'{solver.get("Solved", "?")}, failed {solver.get("Failed", "?")}, dropped '
          f'{solver.get("Dropped", "?")}; node exit code {node_rc}')

    model = BearingModel()
    previous = out / 'replay'
    if (previous / 'metadata.yaml').is_file() and not written_by_replay(previous):
        shutil.rmtree(previous)            # this demo's own output from before bags were marked
    summary = replay(args.bag, previous, model, overwrite=True)
    print(f'offline replay: {summary.line()} -> {out / "replay"}')
    life = summary.life
    write_life_summary(life_summary_files(previous), life)
    v = life.values()
    print(f'life ({v["speed_rpm"]:.1f} rpm, C_r {life.life.ratings.C_r / 1e6:.2f} MN computed by '
          f'ISO 281): damage {v["damage"]:.3g} of the L10 life over {v["revolutions"]:.1f} '
          f'revolutions; damage rate now {v["damage_rate_per_h"]:.3g} per hour; remaining '
          f'life at the present load {v["remaining_at_current_h"]:.3g} h; static safety now '
          f'S0 {v["S0"]:.2f}')
    paths = plot_bag(out / 'replay', out / 'plots')
    paths += plot_solve(model.solve(LoadCase.from_components(
        fx=1090e3, fz=550e3, tilt_x=0.0, tilt_y=4e-3)), out / 'plots',
        title='Paper case (b): Fx 1090 kN, Fz 550 kN, tilt_y 4 mrad prescribed')
    print('plots: ' + ', '.join(str(p.relative_to(ROOT) if p.is_relative_to(ROOT) else p)
                                for p in paths))
    for line in paper_table(model):
        print(line)
    ok = latest['n_diag'] > 0 and node_rc == 0
    if not ok:
        print(f'demo FAILED: see {out / "bearing_monitor.log"}', file=sys.stderr)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
