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
The bearing types and what each allows: its keys, its defaults, the geometry it can have.

:class:`.config.BearingConfig` declares every key once; this module says which keys a
bearing type reads and starts from, derives the Table-1 diameters of the catalogue front end
and the crown table, and refuses a bearing that cannot exist (docs/model.md, Bearing types and
Geometry). Every function on a bearing takes a config (duck-typed: its fields) and raises
:class:`ConfigError`; :func:`case_problem` and :func:`implied_case` say what a type does with a
load case.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, Optional

from .loadcase import LoadCase


class ConfigError(ValueError):
    """A bearing description that is malformed, out of range or geometrically impossible."""


# Bearing types on the one solver: the paper's two-row TDIRB, a single tapered row, and a pair
# of single tapered bearings at a spacing on one shaft (docs/model.md, Bearing types).
BEARING_TYPES = ('tdirb', 'trb', 'trb_pair', 'crb')
TAPERED = ('tdirb', 'trb', 'trb_pair')
# The rows each type may have, the first its default (a double-row CRB: rows at
# +-row_offset_m).
ROWS = {'tdirb': (2,), 'trb': (1,), 'trb_pair': (2,), 'crb': (1, 2)}
# Output layouts and tables keep this many rows for every type (a missing row 2 is empty).
MOST_ROWS = max(max(counts) for counts in ROWS.values())
# Keys that only some bearing types read: any other type refuses them when they are given.
RIB_KEYS = ('flange_contact_height_m', 'roller_end_radius_m', 'flange_contact_constant',
            'flange_gap_m')
TYPE_KEYS = {'row_offset_m': ('tdirb', 'crb'), 'arrangement': ('tdirb', 'trb_pair'),
             'pair_spacing_m': ('trb_pair',), 'raceway_clearance_m': TAPERED,
             'diametral_clearance_m': ('crb',), 'axial_end_play_m': ('trb', 'trb_pair'),
             **{key: TAPERED for key in RIB_KEYS}}
# What a type starts from beyond the field defaults (the paper's mu = 0.2 is a calibration of
# its TDIRB, not a bearing property; ISO/TS 16281 stiffness for every other bearing; a
# cylinder: no angles, the ISO/TS 16281 crown factor of cylindrical rollers).
_OTHER = {'stiffness_law': 'iso', 'friction_coefficient': 0.0}
TYPE_DEFAULTS = {'tdirb': {}, 'trb': _OTHER, 'trb_pair': _OTHER,
                 'crb': {**_OTHER, 'inner_raceway_angle_deg': 0.0, 'outer_raceway_angle_deg': 0.0,
                         'roller_half_angle_deg': 0.0, 'crown_factor': 0.00035}}
for _kind, _rows in ROWS.items():                # a type's own default row count
    TYPE_DEFAULTS[_kind] = {**TYPE_DEFAULTS[_kind], 'rows': _rows[0]}
# The catalogue-style front end: D_we and D_pw instead of the four Table-1 diameters.
CATALOGUE_KEYS = ('roller_diameter_m', 'pitch_diameter_m')
TABLE1_DIAMETERS = ('roller_large_diameter_m', 'roller_small_diameter_m',
                    'inner_contact_large_diameter_m', 'inner_contact_small_diameter_m')


def derived_values(c) -> Dict[str, Any]:
    """Return the fields a config derives from others: Table-1 diameters, the crown table."""
    if (c.roller_diameter_m is None) != (c.pitch_diameter_m is None):
        raise ConfigError('the catalogue front end needs both roller_diameter_m and '
                          'pitch_diameter_m')
    values = _table1_diameters(c) if c.pitch_diameter_m is not None else {}
    values['crown_table'] = _crown_table(c)
    return values


def check_bearing(c) -> None:
    """Refuse a config whose type rules or geometry cannot hold."""
    if c.axial_end_play_m is not None and c.raceway_clearance_m != 0.0:
        raise ConfigError('give axial_end_play_m or raceway_clearance_m, not both')
    if c.rows not in ROWS[c.bearing_type]:
        raise ConfigError(f'rows = {c.rows}: bearing_type {c.bearing_type} has '
                          f'{" or ".join(map(str, ROWS[c.bearing_type]))}')
    if (c.bearing_type == 'trb_pair') != (c.pair_spacing_m is not None):
        raise ConfigError('pair_spacing_m is required for bearing_type trb_pair and read by '
                          'no other type')
    _check_geometry(c)


def _table1_diameters(c) -> Dict[str, float]:
    """
    Map the catalogue front end (D_we, D_pw, L_we, angles) onto the Table-1 diameters.

    The roller is taken as long as its effective length: D_max, D_min = D_we +- L_we tan eps;
    the inner raceway's mid radius is r_im = D_pw/2 - h_D cos alpha_i and its contact line
    spans d = 2 r_im +- L_we sin alpha_i.
    """
    eps = math.radians(c.roller_half_angle_deg)
    a_i = math.radians(c.inner_raceway_angle_deg)
    l_we, d_we = c.effective_roller_length_m, c.roller_diameter_m
    r_im = 0.5 * c.pitch_diameter_m - 0.5 * d_we * math.cos(eps) * math.cos(a_i)
    return {'roller_large_diameter_m': d_we + l_we * math.tan(eps),
            'roller_small_diameter_m': d_we - l_we * math.tan(eps),
            'inner_contact_large_diameter_m': 2.0 * r_im + l_we * math.sin(a_i),
            'inner_contact_small_diameter_m': 2.0 * r_im - l_we * math.sin(a_i)}


def _crown_table(c):
    """Return the crown table as ((s, drop), ...) in m, read and checked, or None."""
    table = c.crown_table
    if (c.crown_profile == 'table') != (table is not None):
        raise ConfigError("crown_table is required for crown_profile 'table' and read by no "
                          'other profile')
    if table is None:
        return None
    if isinstance(table, (str, Path)):
        table = _read_crown_csv(Path(table))
    try:
        points = tuple((float(s), float(drop)) for s, drop in table)
    except (TypeError, ValueError) as err:
        raise ConfigError(f'crown_table must be pairs [s, drop] of numbers: {err}') from err
    if len(points) < 2 or not all(map(math.isfinite, (v for p in points for v in p))):
        raise ConfigError('crown_table needs at least two finite points [s, drop]')
    if any(b[0] <= a[0] for a, b in zip(points, points[1:])):
        raise ConfigError('crown_table positions must increase strictly')
    if any(drop < 0.0 or drop > 1e-3 for _, drop in points):
        raise ConfigError('crown_table drops must lie in 0..1e-3 m')
    # Every slice centre must lie inside the table (no extrapolation; 1e-9 L_we for rounding).
    edge = 0.5 * c.effective_roller_length_m * (1.0 - 1.0 / c.slices) \
        - 1e-9 * c.effective_roller_length_m
    if points[0][0] > -edge or points[-1][0] < edge:
        raise ConfigError(f'crown_table spans {points[0][0]:g}..{points[-1][0]:g} m but the '
                          f'slice centres reach +-{edge:.6g} m')
    return points


def _read_crown_csv(path: Path):
    """Read a two-column CSV (s [m], drop [m]); a first line that is not numbers is a header."""
    try:
        lines = path.read_text(encoding='utf-8-sig').splitlines()
    except OSError as err:
        raise ConfigError(f'cannot read crown_table {path}: {err.strerror}') from err
    rows = [line.replace(';', ',').split(',') for line in lines if line.strip()]
    try:
        float(rows[0][0])
    except (ValueError, IndexError):
        rows = rows[1:]
    if any(len(row) != 2 for row in rows):
        raise ConfigError(f'crown_table {path}: every line must hold two columns, s and drop')
    return rows


def _check_cylindrical(c) -> None:
    """Refuse a cylindrical roller bearing that cannot exist: angles, front end, fit."""
    for key in ('inner_raceway_angle_deg', 'outer_raceway_angle_deg', 'roller_half_angle_deg'):
        if getattr(c, key) != 0.0:
            raise ConfigError(f'{key} = {getattr(c, key):g}: a cylindrical roller bearing (crb) '
                              'has no raceway or roller angles (0)')
    if c.pitch_diameter_m is None:
        raise ConfigError('a cylindrical roller bearing (crb) is given catalogue-style: '
                          'roller_diameter_m and pitch_diameter_m')
    if c.rows == 2 and c.row_offset_m < 0.5 * c.effective_roller_length_m:
        raise ConfigError(f'row_offset_m = {c.row_offset_m:g}: the two rows of a double-row CRB '
                          f'overlap (their rollers are {c.effective_roller_length_m:g} m long)')
    if c.rows == 1 and c.row_offset_m != type(c).row_offset_m:
        raise ConfigError('row_offset_m is read by a double-row CRB only (rows: 2)')
    if c.pitch_diameter_m <= c.roller_diameter_m:
        raise ConfigError(f'pitch_diameter_m = {c.pitch_diameter_m:g} must exceed '
                          f'roller_diameter_m = {c.roller_diameter_m:g}')
    if c.rollers_per_row * c.roller_diameter_m >= math.pi * c.pitch_diameter_m:
        raise ConfigError(
            f'rollers_per_row = {c.rollers_per_row} rollers of {c.roller_diameter_m:g} m do not '
            f'fit on the pitch circle (circumference {math.pi * c.pitch_diameter_m:.4g} m)')


def _check_geometry(c) -> None:
    """Refuse geometry that cannot exist (docs/model.md, Geometry)."""
    if c.bearing_type == 'crb':
        _check_cylindrical(c)
        return
    for key in ('inner_raceway_angle_deg', 'outer_raceway_angle_deg', 'roller_half_angle_deg'):
        if getattr(c, key) <= 0.0:
            raise ConfigError(f'{key} = {getattr(c, key):g}: a tapered bearing '
                              f'({c.bearing_type}) needs an angle above 0')
    a_i, a_o = math.radians(c.inner_raceway_angle_deg), math.radians(c.outer_raceway_angle_deg)
    eps = math.radians(c.roller_half_angle_deg)
    # Datasheet angles are rounded to 0.01 deg, so allow that much ((a_o - a_i)/2 = eps).
    if abs((c.outer_raceway_angle_deg - c.inner_raceway_angle_deg) / 2
           - c.roller_half_angle_deg) > 0.01:
        half = (c.outer_raceway_angle_deg - c.inner_raceway_angle_deg) / 2
        raise ConfigError(
            'roller_half_angle_deg must equal (outer_raceway_angle_deg - '
            f'inner_raceway_angle_deg)/2 = {half:g} within 0.01 deg, not '
            f'{c.roller_half_angle_deg:g}')
    if c.roller_large_diameter_m <= c.roller_small_diameter_m:
        raise ConfigError('roller_large_diameter_m must exceed roller_small_diameter_m '
                          f'({c.roller_large_diameter_m:g} <= {c.roller_small_diameter_m:g})')
    if c.inner_contact_large_diameter_m <= c.inner_contact_small_diameter_m:
        raise ConfigError('inner_contact_large_diameter_m must exceed '
                          'inner_contact_small_diameter_m')
    roller_length = (c.roller_large_diameter_m - c.roller_small_diameter_m) / (2 * math.tan(eps))
    if c.effective_roller_length_m > roller_length * (1 + 1e-9):
        raise ConfigError(
            f'effective_roller_length_m = {c.effective_roller_length_m:g} exceeds the roller '
            f'length {roller_length:.6g} m implied by the diameters and roller_half_angle_deg')
    mean_d = (c.roller_large_diameter_m + c.roller_small_diameter_m) / 2
    r_im = (c.inner_contact_large_diameter_m + c.inner_contact_small_diameter_m) / 4
    r_c = r_im + mean_d / 2 * math.cos(eps) * math.cos(a_i)
    if c.rollers_per_row * c.roller_large_diameter_m >= 2 * math.pi * r_c:
        raise ConfigError(
            f'rollers_per_row = {c.rollers_per_row} rollers of {c.roller_large_diameter_m:g} m do '
            f'not fit on the pitch circle (circumference {2 * math.pi * r_c:.4g} m)')
    # The three cone apexes must meet on the axis; 1 % of the apex
    # distance allows datasheet rounding (the paper's bearing agrees to 0.03 %).
    h_d = mean_d / 2 * math.cos(eps)
    r_om = r_c + h_d * math.cos(a_o)
    apex_i = -h_d * math.sin(a_i) + r_im / math.tan(a_i)
    apex_m = r_c / math.tan((a_i + a_o) / 2)
    apex_o = h_d * math.sin(a_o) + r_om / math.tan(a_o)
    spread = max(apex_i, apex_m, apex_o) - min(apex_i, apex_m, apex_o)
    if spread > 0.01 * apex_m:
        raise ConfigError(
            f'the raceway and roller cone apexes do not meet (spread {spread:.4g} m over an apex '
            f'distance of {apex_m:.4g} m): check the angles against the diameters')
    if c.flange_contact_height_m >= c.roller_large_diameter_m / 2:
        raise ConfigError(f'flange_contact_height_m = {c.flange_contact_height_m:g} must be below '
                          f'the roller large-end radius {c.roller_large_diameter_m / 2:g} m')
    if c.roller_end_radius_m is not None and c.roller_end_radius_m <= c.flange_contact_height_m:
        raise ConfigError('roller_end_radius_m must exceed flange_contact_height_m')


def case_problem(bearing_type: str, n_rows: int, alpha_o: float,
                 case: LoadCase) -> Optional[str]:
    """
    Return why a bearing cannot take ``case`` (a free DOF without stiffness), or None.

    Two rows carry all five DOFs. A single tapered row (outer contact angle ``alpha_o``, rad)
    is no tilt support on its own (the shaft's other bearing sets its tilts: they must be
    prescribed), and its axial DOF has stiffness only under an axial load that presses the
    row together (+Fz).
    """
    free = case.free
    if bearing_type == 'crb':
        if free[2] and case.loads[2] != 0.0:
            return (f'a cylindrical roller bearing without rib carries no axial load: Fz '
                    f'= {case.loads[2]:g} N must be 0 (NJ/NUP rib contact is not '
                    'modelled); its z is held at 0 unless prescribed')
        return None
    if n_rows == 2:
        return None
    if free[3] or free[4]:
        return ('a single tapered row (bearing_type trb) is no tilt support on its own: '
                "prescribe tilt_x and tilt_y (the shaft's other bearing sets them)")
    if free[2] and case.loads[2] <= 0.0:
        return (f'a single tapered row carries axial load towards +z only: Fz = '
                f'{case.loads[2]:g} N would lift it off; load it with Fz > 0 or '
                'prescribe z')
    # Each roller hands its load to the cup along the cup's contact angle, so however the
    # load is shared Fz >= Fr tan(alpha_o) (exact without friction).
    radial = math.hypot(*case.loads[:2])
    least = radial * math.tan(alpha_o)
    if free[2] and free[0] and free[1] and case.loads[2] < least:
        return (f'a single tapered row under a radial load of {radial:g} N needs Fz >= '
                f'Fr tan(alpha_o) = {least:g} N (its rollers push along the cup angle), '
                f'not {case.loads[2]:g} N: no equilibrium; prescribe z for a reaction')
    return None


def implied_case(bearing_type: str, case: LoadCase) -> LoadCase:
    """
    Return ``case`` with what the bearing type implies: a CRB's z held at 0 if free.

    Without rib, no roller resists an axial motion of the ring (Fz = 0 is checked by
    :func:`case_problem`).
    """
    if bearing_type == 'crb' and case.prescribed[2] is None:
        prescribed = list(case.prescribed)
        prescribed[2] = 0.0
        return LoadCase(case.loads, tuple(prescribed))
    return case
