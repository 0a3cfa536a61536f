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

"""Readable text reports of one solve and of its life (``tdirb solve`` without ``--json``)."""

from __future__ import annotations

import math

from .core import SolveResult
from .core.life import LifeResult


def format_life(life: LifeResult) -> str:
    """Readable life report: the ratings, life, static safety and where the peak is."""
    def mrev(value):
        return 'infinite (no load)' if math.isinf(value) else f'{value:.4g} Mrev'
    lines = ['', f'life ({life.standard}; C_r {life.C_r_N / 1e6:.3f} MN, {life.C_r_source}):',
             f'  L10r {mrev(life.L10r_Mrev)} (without the edge factor '
             f'{mrev(life.L10r_no_edge_Mrev)}), L10rh {life.L10rh_h:.4g} h at '
             f'{life.speed_rpm:g} rpm, damage rate {life.damage_rate_per_h:.4g} per hour',
             f'  static safety S0 {life.S0:.3g} (p_max {life.p_max_pa / 1e6:.0f} MPa), '
             f'eq. (60) {"valid" if life.eq60_valid else "outside its validity"}, '
             f'{life.laminae_above_fatigue} laminae above the fatigue threshold']
    for row in life.rows:
        for name in ('inner', 'outer'):
            rw = getattr(row, name)
            lines.append(f'  row {row.row} {name}: p_max {rw.p_max_pa / 1e6:.0f} MPa at roller '
                         f'{rw.roller} ({rw.azimuth_deg:.0f} deg), slice {rw.slice_index}; S0 '
                         f'{rw.S0:.3g}; L10r {mrev(rw.L10r_Mrev)}')
    return '\n'.join(lines) + '\n'


def format_table(result: SolveResult) -> str:
    """Readable text report of one solve (loads in kN, moments in kN m, pressures in MPa)."""
    lines = []
    state = 'converged' if result.converged else 'NOT CONVERGED'
    lines.append(f'{state} ({result.status}) in {result.iterations} iterations, residual '
                 f'{result.residual:.1e}, {result.solve_time * 1e3:.1f} ms')
    d = result.displacement
    lines.append(f'ring displacement: x {d[0] * 1e3:+.4f} mm  y {d[1] * 1e3:+.4f} mm  '
                 f'z {d[2] * 1e3:+.4f} mm  tilt_x {d[3] * 1e3:+.4f} mrad  '
                 f'tilt_y {d[4] * 1e3:+.4f} mrad')
    f = result.load
    tags = ['(reaction)' if c else '' for c in result.controlled]
    lines.append(f'load: Fx {f[0] / 1e3:.2f} kN{tags[0]}  Fy {f[1] / 1e3:.2f} kN{tags[1]}  '
                 f'Fz {f[2] / 1e3:.2f} kN{tags[2]}  Mx {f[3] / 1e3:.2f} kN m{tags[3]}  '
                 f'My {f[4] / 1e3:.2f} kN m{tags[4]}')
    for r in result.rows:
        lines.append(
            f'row {r.row}: max load {r.max_load / 1e3:.2f} kN at '
            f'{math.degrees(r.max_load_azimuth):.1f} deg, max flange {r.max_flange_load / 1e3:.3f}'
            f' kN, max pressure {r.max_pressure / 1e6:.0f} MPa, {r.loaded_rollers} rollers '
            f'loaded, non-contact arc {math.degrees(r.non_contact_arc):.0f} deg')
    lines.append('')
    n_rows = len(result.rows)
    lines.append('  j  azimuth' + ''.join(f' |  row {i + 1}: Q_i     Q_o    Q_f   p_max'
                                          for i in range(n_rows)))
    lines.append('       [deg]' + ' |         [kN]    [kN]   [kN]  [MPa]' * n_rows)
    for j, psi in enumerate(result.azimuth):
        cells = []
        for i in range(n_rows):
            cells.append(f'{result.inner[i, j] / 1e3:8.2f} {result.outer[i, j] / 1e3:7.2f} '
                         f'{result.flange[i, j] / 1e3:6.3f} '
                         f'{result.max_pressure[i, j] / 1e6:6.0f}')
        lines.append(f'{j:3d} {math.degrees(psi):8.1f}' + ''.join(f' |  {c}' for c in cells))
    return '\n'.join(lines) + '\n'


def format_turbine(row: dict) -> str:
    """One line for a turbine row of ``tdirb summary`` (fleet.SUMMARY_COLUMNS, None = none)."""
    def shown(value, text):
        return '-' if value is None else text(value)
    return (f"{row['turbine']}: {row['first_utc']} .. {row['last_utc']} "
            f"({shown(row['span_h'], lambda v: f'{v:.2f}')} h), "
            f"{row['wrenches_solved']} solved, {row['wrenches_failed']} failed, max p_max "
            f"{shown(row['max_p_max_pa'], lambda v: f'{v / 1e6:.0f} MPa')}, min S0 "
            f"{shown(row['min_S0'], lambda v: f'{v:.2f}')}, "
            f"damage {row['damage_cumulative']:.4g}")
