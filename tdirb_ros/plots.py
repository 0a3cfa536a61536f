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


def _save(fig, path: Path) -> Path:
    """Write a figure atomically (temporary file beside the target, then rename)."""
    path = Path(path)
    with atomic_path(path, suffix='.png') as tmp:
        fig.savefig(tmp, dpi=DPI)
    plt.close(fig)
    return path


def plot_solve(result: SolveResult, directory: Path, title: str = '') -> List[Path]:
    """Write the three load-zone plots of one solve into ``directory``; return the paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    psi = np.degrees(result.azimuth)
    paths = []

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=FIGSIZE, sharex=True)
    for i in range(2):
        st = ROW_STYLE[i]
        ax1.plot(psi, result.outer[i] / 1e3, markersize=4, **st)
        ax1.plot(psi, result.inner[i] / 1e3, linestyle=st['linestyle'], color=st['color'],
                 alpha=0.5, linewidth=1)
        ax2.plot(psi, result.flange[i] / 1e3, markersize=4, **st)
    ax1.set_ylabel('raceway load Q_o (thin: Q_i) [kN]')
    ax2.set_ylabel('flange load Q_f [kN]')
    ax2.set_xlabel('roller azimuth psi [deg] (0 = bottom, +x)')
    ax2.set_xticks(np.arange(0, 361, 45))
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper center')
    ax1.set_title(title or 'Contact loads vs azimuth')
    fig.tight_layout()
    paths.append(_save(fig, directory / 'load_vs_azimuth.png'))

    fig = plt.figure(figsize=FIGSIZE)
    z = result.azimuth.size
    for i in range(2):
        ax = fig.add_subplot(1, 2, i + 1, projection='polar')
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
    fig.tight_layout()
    paths.append(_save(fig, directory / 'load_zone_polar.png'))

    fig, ax = plt.subplots(figsize=FIGSIZE)
    n_s = result.slice_outer.shape[2]
    for i in range(2):
        j = result.rows[i].max_load_roller
        st = ROW_STYLE[i]
        x = (np.arange(n_s) + 0.5) / n_s
        ax.plot(x, result.slice_outer[i, j], markersize=4,
                **{**st, 'label': f'row {i + 1}, roller {j} '
                                  f'({math.degrees(result.azimuth[j]):.0f} deg), outer'})
        ax.plot(x, result.slice_inner[i, j], linestyle=':', color=st['color'],
                label=f'row {i + 1}, inner')
    ax.set_xlabel('position along the contact, small end (0) to large end (1) [-]')
    ax.set_ylabel('slice load q [N]')
    ax.set_title('Load along the most loaded roller of each row')
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    paths.append(_save(fig, directory / 'roller_load_profile.png'))
    return paths


def bag_series(output_bag: Path, namespace: str = ''):
    """Read a replayed bag: (t [s], max load per row [N], non-contact arc per row [deg], p_max)."""
    from rosbags.rosbag2 import Reader
    from .bag_replay import output_topic, TYPESTORE
    wanted = {output_topic(namespace, 'roller_loads/inner'): 'inner',
              output_topic(namespace, 'roller_loads/outer'): 'outer',
              output_topic(namespace, 'contact_pressure'): 'pressure'}
    rows = {}
    with Reader(Path(output_bag)) as reader:
        conns = [c for c in reader.connections if c.topic in wanted]
        if len(conns) < 3:
            raise ValueError(f'{output_bag}: no replay outputs under namespace '
                             f'{namespace or "/"} (run tdirb replay first)')
        for conn, t, raw in reader.messages(connections=conns):
            msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
            z = msg.layout.dim[1].size
            rows.setdefault(t, {})[wanted[conn.topic]] = np.asarray(msg.data).reshape(2, z)
    times = sorted(t for t, v in rows.items() if len(v) == 3)
    t0 = times[0] if times else 0
    t = np.array([(x - t0) * 1e-9 for x in times])
    max_load = np.array([np.maximum(rows[x]['inner'], rows[x]['outer']).max(axis=1)
                         for x in times])
    arcs = []
    for x in times:
        inner = rows[x]['inner']
        z = inner.shape[1]
        arcs.append(non_contact(inner).sum(axis=1) * 360.0 / z)
    p_max = np.array([rows[x]['pressure'].max(axis=1) for x in times])
    return t, max_load.reshape(-1, 2), np.array(arcs).reshape(-1, 2), p_max.reshape(-1, 2)


def plot_bag(output_bag: Path, directory: Path, namespace: str = '') -> List[Path]:
    """Write the time-series plot of a replayed bag into ``directory``; return the path."""
    t, max_load, arcs, p_max = bag_series(output_bag, namespace)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    for i in range(2):
        st = dict(ROW_STYLE[i])
        st['markevery'] = max(1, t.size // 20)
        axes[0].plot(t, max_load[:, i] / 1e3, markersize=4, **st)
        axes[1].plot(t, arcs[:, i], markersize=4, **st)
        axes[2].plot(t, p_max[:, i] / 1e6, markersize=4, **st)
    axes[0].set_ylabel('max load [kN]')
    axes[1].set_ylabel('non-contact arc [deg]')
    axes[2].set_ylabel('max pressure [MPa]')
    axes[2].set_xlabel('time since first wrench [s]')
    axes[0].set_title(f'{Path(output_bag).name}: {t.size} wrenches')
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=8)
    fig.tight_layout()
    return [_save(fig, directory / f'{Path(output_bag).name}_time_series.png')]
