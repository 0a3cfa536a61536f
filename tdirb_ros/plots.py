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
PNG plots of the load zone (matplotlib, Agg backend; no display needed).

From one solve: raceway and flange load vs azimuth for both rows (as the paper's Fig. 4/5),
a polar view of the load zone with the non-contact arc marked, and the load along the roller
for the most loaded roller of each row. From a replayed output bag: time series of the
maximum load per row, the non-contact arc and the maximum contact pressure.
Rows are told apart by line style and marker, not only by colour.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import List

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .atomic import atomic_path  # noqa: E402
from .core import SolveResult  # noqa: E402
from .core.results import non_contact  # noqa: E402

FIGSIZE = (10.0, 6.0)       # inches
DPI = 100                   # -> 1000 x 600 px
ROW_STYLE = {0: {'linestyle': '-', 'marker': 'o', 'color': 'tab:blue', 'label': 'row 1'},
             1: {'linestyle': '--', 'marker': 's', 'color': 'tab:orange', 'label': 'row 2'}}
LEGEND = {'fontsize': 8, 'framealpha': 0.9}


def _save(fig, path: Path) -> Path:
    """Write a figure atomically (temporary file beside the target, then rename)."""
    path = Path(path)
    with atomic_path(path, suffix='.png') as tmp:
        fig.savefig(tmp, dpi=DPI)
    plt.close(fig)
    return path


def case_caption(result: SolveResult, bearing: str = '') -> str:
    """Return the load case of a result in one line: loads, tilts (prescribed or free), state."""
    f, d = result.load, result.displacement
    tags = ['' if not c else ' (reaction)' for c in result.controlled]
    text = (f'Fx {f[0] / 1e3:.0f} kN, Fy {f[1] / 1e3:.0f} kN, Fz {f[2] / 1e3:.0f} kN, '
            f'Mx {f[3] / 1e3:.0f} kN m{tags[3]}, My {f[4] / 1e3:.0f} kN m{tags[4]}; tilts '
            f'{d[3] * 1e3:.2f}, {d[4] * 1e3:.2f} mrad '
            f'({"prescribed" if result.controlled[3] else "free"})')
    if bearing:
        text += f'; {bearing}'
    if not result.converged:
        text = f'NOT CONVERGED ({result.status}): {text}'
    return text


def plot_solve(result: SolveResult, directory: Path, title: str = '',
               bearing: str = '') -> List[Path]:
    """Write the three load-zone plots of one solve into ``directory``; return the paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    psi = np.degrees(result.azimuth)
    caption = case_caption(result, bearing)
    paths = []

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=FIGSIZE, sharex=True)
    n_rows = len(result.rows)
    for i in range(n_rows):
        st = ROW_STYLE[i]
        ax1.plot(psi, result.outer[i] / 1e3, markersize=4,
                 **{**st, 'label': st['label'] + ' Q_o'})
        ax1.plot(psi, result.inner[i] / 1e3, linestyle=st['linestyle'], color='black',
                 linewidth=0.8, label=f'{st["label"]} Q_i (thin)')
        ax2.plot(psi, result.flange[i] / 1e3, markersize=4, **st)
    ax1.set_ylabel('raceway load [kN]')
    ax2.set_ylabel('flange load Q_f [kN]')
    ax2.set_xlabel('roller azimuth psi [deg] (0 = bottom, +x)')
    ax2.set_xticks(np.arange(0, 361, 45))
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), **LEGEND)
    ax1.set_title(title or 'Contact loads vs azimuth', fontsize=11)
    fig.text(0.01, 0.005, caption, fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    paths.append(_save(fig, directory / 'load_vs_azimuth.png'))

    fig = plt.figure(figsize=FIGSIZE)
    z = result.azimuth.size
    for i in range(n_rows):
        ax = fig.add_subplot(1, n_rows, i + 1, projection='polar')
        ax.set_theta_zero_location('S')          # psi = 0 at the bottom (x points down)
        ax.set_theta_direction(-1)
        st = ROW_STYLE[i]
        angles = np.append(result.azimuth, result.azimuth[0])
        loads = np.append(result.outer[i], result.outer[i, 0]) / 1e3
        ax.plot(angles, loads, linestyle=st['linestyle'], marker=st['marker'], markersize=3,
                color=st['color'])
        ax.fill(angles, loads, color=st['color'], alpha=0.15)
        row = result.rows[i]
        top = max(result.outer.max() / 1e3, 1e-9) * 1.1
        for j in row.non_contact_rollers:
            centre = result.azimuth[j]
            ax.bar(centre, top, width=2 * math.pi / z, color='0.6', alpha=0.35, hatch='//',
                   edgecolor='0.4', linewidth=0)
        ax.set_ylim(0, top)
        ax.set_title(f'row {i + 1}: Q_o [kN]; hatched = non-contact '
                     f'({math.degrees(row.non_contact_arc):.0f} deg)', fontsize=10)
    fig.suptitle(title or 'Load zone', fontsize=11)
    fig.text(0.01, 0.005, caption, fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    paths.append(_save(fig, directory / 'load_zone_polar.png'))

    fig, ax = plt.subplots(figsize=FIGSIZE)
    n_s = result.slice_outer.shape[2]
    per_mm = 1.0 / (result.slice_width * 1e3)       # slice load [N] -> line load [N/mm]
    for i in range(n_rows):
        j = result.rows[i].max_load_roller
        st = ROW_STYLE[i]
        x = (np.arange(n_s) + 0.5) / n_s
        ax.plot(x, result.slice_outer[i, j] * per_mm, markersize=4,
                **{**st, 'label': f'row {i + 1}, roller {j} '
                                  f'({math.degrees(result.azimuth[j]):.0f} deg), outer'})
        ax.plot(x, result.slice_inner[i, j] * per_mm, linestyle=':', color=st['color'],
                label=f'row {i + 1}, inner')
    ax.set_xlabel('position along the contact, small end (0) to large end (1) [-]')
    ax.set_ylabel(f'line load q / dl [N/mm] ({n_s} slices)')
    ax.set_title(title or 'Load along the most loaded roller of each row', fontsize=11)
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), **LEGEND)
    fig.text(0.01, 0.005, caption, fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    paths.append(_save(fig, directory / 'roller_load_profile.png'))
    return paths


def bag_series(output_bag: Path, namespace: str = '', wrench_topic: str = '/shaft/wrench'):
    """
    Read a replayed bag into time series, one entry per wrench (failed ones NaN).

    Returns a dict: ``t`` [s since the first wrench], ``max_load``, ``arc`` [deg], ``p_max``
    (each (n, 2), NaN where the wrench got no result), ``fz`` [N], ``tilt`` [rad, the larger
    of the two tilts of the paired sample, NaN when none], ``level`` (worst per wrench),
    ``failed`` (count) and ``settings`` (the thresholds as written in the diagnostics).
    """
    from rosbags.rosbag2 import Reader
    from .bag_replay import output_topic, TYPESTORE
    wanted = {output_topic(namespace, 'roller_loads/inner'): 'inner',
              output_topic(namespace, 'roller_loads/outer'): 'outer',
              output_topic(namespace, 'contact_pressure'): 'pressure',
              '/diagnostics': 'diagnostics', wrench_topic: 'wrench'}
    results, diags, forces = {}, {}, {}
    with Reader(Path(output_bag)) as reader:
        conns = [c for c in reader.connections if c.topic in wanted]
        if len([c for c in conns if wanted[c.topic] not in ('diagnostics', 'wrench')]) < 3:
            raise ValueError(f'{output_bag}: no replay outputs under namespace '
                             f'{namespace or "/"} (run tdirb replay first)')
        for conn, t, raw in reader.messages(connections=conns):
            msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
            kind = wanted[conn.topic]
            if kind == 'diagnostics':
                if not msg.status[-1].name.endswith(': life'):   # per wrench only
                    diags[t] = msg
            elif kind == 'wrench':
                forces[t] = float(msg.wrench.force.z)     # outputs share its log time
            else:
                rows = msg.layout.dim[0].size           # (row, roller), row-major
                results.setdefault(t, {})[kind] = np.asarray(msg.data).reshape(rows, -1)
    times = sorted(diags)
    t0 = times[0] if times else 0
    n = len(times)
    out = {'t': np.array([(x - t0) * 1e-9 for x in times]), 'fz': np.full(n, np.nan),
           'tilt': np.full(n, np.nan), 'level': np.zeros(n, dtype=int), 'failed': 0}
    n_rows = next((r['inner'].shape[0] for r in results.values() if 'inner' in r), 1)
    for key in ('max_load', 'arc', 'p_max'):
        out[key] = np.full((n, n_rows), np.nan)
    for k, x in enumerate(times):
        solver = {kv.key: kv.value for kv in diags[x].status[-1].values}
        out['level'][k] = max(int(s.level) for s in diags[x].status)
        if solver.get('Converged') != 'True':
            out['failed'] += 1
        r = results.get(x)
        if r is not None and len(r) == 3 and solver.get('Converged') == 'True':
            out['max_load'][k] = np.maximum(r['inner'], r['outer']).max(axis=1)
            out['arc'][k] = non_contact(r['inner']).sum(axis=1) * 360.0 / r['inner'].shape[1]
            out['p_max'][k] = r['pressure'].max(axis=1)
        if solver.get('Tilt source') == 'misalignment':
            out['tilt'][k] = max(abs(float(solver['Tilt x (rad)'])),
                                 abs(float(solver['Tilt y (rad)'])))
        if x in forces:
            out['fz'][k] = forces[x]
    return out


def _shade_levels(ax, t, level):
    """Mark the spans where the worst level was WARN (yellow) or ERROR (red)."""
    for value, colour in ((1, 'gold'), (2, 'red')):
        on = level == value
        edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
        for start, stop in zip(edges[::2], edges[1::2]):
            ax.axvspan(t[start], t[min(stop, t.size - 1)], color=colour, alpha=0.15, lw=0)


def plot_bag(output_bag: Path, directory: Path, namespace: str = '',
             settings=None) -> List[Path]:
    """Write the time-series plot of a replayed bag into ``directory``; return the path."""
    from .settings import MonitorSettings
    s = settings or MonitorSettings()
    series = bag_series(output_bag, namespace)
    t = series['t']
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(4, 1, figsize=FIGSIZE, sharex=True)
    axes[0].plot(t, series['fz'] / 1e3, color='0.2', label='Fz [kN]')
    tilt_axis = axes[0].twinx()
    tilt_axis.plot(t, series['tilt'] * 1e3, color='tab:green', linestyle='--',
                   label='tilt (paired) [mrad]')
    tilt_axis.set_ylabel('tilt [mrad]', fontsize=8)
    for i in range(series['max_load'].shape[1]):
        st = dict(ROW_STYLE[i])
        st['markevery'] = max(1, t.size // 20)
        axes[1].plot(t, series['max_load'][:, i] / 1e3, markersize=4, **st)
        axes[2].plot(t, series['arc'][:, i], markersize=4, **st)
        axes[3].plot(t, series['p_max'][:, i] / 1e6, markersize=4, **st)
    axes[2].axhline(s.non_contact_warn_deg, color='gold', linewidth=1,
                    label=f'WARN {s.non_contact_warn_deg:g} deg')
    axes[3].axhline(s.pressure_warn_pa / 1e6, color='gold', linewidth=1,
                    label=f'WARN {s.pressure_warn_pa / 1e6:g} MPa')
    if np.nanmax(series['p_max'], initial=0.0) > 0.5 * s.pressure_error_pa:
        axes[3].axhline(s.pressure_error_pa / 1e6, color='red', linewidth=1,
                        label=f'ERROR {s.pressure_error_pa / 1e6:g} MPa')
    axes[0].set_ylabel('Fz [kN]')
    axes[1].set_ylabel('max load [kN]')
    axes[2].set_ylabel('non-contact\narc [deg]')
    axes[3].set_ylabel('max pressure\n[MPa]')
    axes[3].set_xlabel('time since first wrench [s]; shaded: WARN (yellow), ERROR (red); gaps: '
                       'no result')
    n = t.size
    axes[0].set_title(f'{Path(output_bag).name}: {n} wrenches, {n - series["failed"]} '
                      f'solved, {series["failed"]} failed', fontsize=11)
    for ax in axes:
        _shade_levels(ax, t, series['level'])
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper left', bbox_to_anchor=(1.08, 1.0), **LEGEND)
    tilt_axis.legend(loc='lower left', bbox_to_anchor=(1.08, 0.0), **LEGEND)
    fig.tight_layout()
    paths = [_save(fig, directory / f'{Path(output_bag).name}_time_series.png')]
    damage = bag_damage(output_bag, namespace)
    if damage is not None:
        paths.append(_plot_damage(output_bag, directory, *damage))
    return paths


def bag_damage(output_bag: Path, namespace: str = ''):
    """Return (t [s], cumulative damage, histogram rows or []) of a replayed bag, or None."""
    import json
    from rosbags.rosbag2 import Reader
    from .bag_replay import output_topic, TYPESTORE
    from .outputs import SCALARS, SCALARS_TOPIC
    topic = output_topic(namespace, SCALARS_TOPIC)
    t, damage = [], []
    with Reader(Path(output_bag)) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            return None
        for conn, stamp, raw in reader.messages(connections=conns):
            data = TYPESTORE.deserialize_cdr(raw, conn.msgtype).data
            if len(data) == len(SCALARS):
                t.append(stamp)
                damage.append(data[SCALARS.index('damage')])
    if not t:
        return None
    summary = Path(output_bag).with_name(Path(output_bag).name + '_life.json')
    histogram = []
    if summary.is_file():
        histogram = [row for row in json.loads(summary.read_text())['histogram']
                     if row['by'] == 'p_max_MPa']
    return (np.array(t) - t[0]) * 1e-9, np.array(damage), histogram


def _plot_damage(output_bag, directory, t, damage, histogram) -> Path:
    fig, axes = plt.subplots(1, 2 if histogram else 1, figsize=FIGSIZE, squeeze=False)
    ax = axes[0, 0]
    ax.plot(t, damage * 1e9, color='tab:red')
    ax.set_xlabel('time since first wrench [s]')
    ax.set_ylabel('cumulative damage D [1e-9 of the L10 life]')
    ax.set_title(f'{Path(output_bag).name}: damage (Miner, ISO/TS 16281 L10r)', fontsize=11)
    ax.grid(True, alpha=0.3)
    if histogram:
        ax = axes[0, 1]
        lows = [row['from'] for row in histogram]
        ax.bar(lows, [row['revolutions'] for row in histogram], width=90, align='edge',
               color='tab:gray')
        ax.set_xlabel('p_max bin [MPa] (100 MPa wide)')
        ax.set_ylabel('revolutions')
        ax.set_title('revolutions by maximum contact pressure', fontsize=11)
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return _save(fig, Path(directory) / f'{Path(output_bag).name}_damage.png')
