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
Bearing description: every model parameter, its unit, its allowed range and its source.

A bearing is data, not code. :class:`BearingConfig` is a frozen dataclass in SI units whose
field names carry the unit (``_m``, ``_pa``, ``_n``, ``_rad``; ``_deg`` only where a datasheet
gives degrees). Each field's metadata states the unit, the allowed range and where the default
comes from (the seed paper's Table 1, or ``docs/model.md`` sections where the paper is
silent). :func:`load_config` reads a YAML file of these keys; :meth:`BearingConfig.with_overrides`
applies ``KEY=VALUE`` strings (the CLI's ``--set``).

Paper symbol -> field:

=========  ==================================  ======
symbol     field                               unit
=========  ==================================  ======
Z          rollers_per_row                     --
alpha_i    inner_raceway_angle_deg             deg
alpha_o    outer_raceway_angle_deg             deg
epsilon    roller_half_angle_deg               deg
l_we       effective_roller_length_m           m
D_max      roller_large_diameter_m             m
D_min      roller_small_diameter_m             m
d_max      inner_contact_large_diameter_m      m
d_min      inner_contact_small_diameter_m      m
z_row      row_offset_m                        m
E, nu      youngs_modulus_pa, poisson_ratio    Pa, --
n_s        slices                              --
mu         friction_coefficient                --
h_f        flange_contact_height_m             m
R_s        roller_end_radius_m                 m
c_f        flange_contact_constant             N/m^1.5
g          raceway_clearance_m                 m
psi_0      first_roller_azimuth_rad            rad
=========  ==================================  ======
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
import math
from pathlib import Path
import re
from typing import Any, Dict, Mapping, Optional, Sequence

import yaml

from .checks import number_problem

ARRANGEMENTS = ('X', 'O')
# Bearing types on the one solver: the paper's two-row TDIRB, a single tapered row, and a pair
# of single tapered bearings at a spacing on one shaft (docs/model.md, Bearing types).
BEARING_TYPES = ('tdirb', 'trb', 'trb_pair', 'crb')
TAPERED = ('tdirb', 'trb', 'trb_pair')
# The rows each type may have, the first its default (a double-row CRB: rows at
# +-row_offset_m).
ROWS = {'tdirb': (2,), 'trb': (1,), 'trb_pair': (2,), 'crb': (1, 2)}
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
for _kind, _rows in ROWS.items():
    TYPE_DEFAULTS[_kind] = {**TYPE_DEFAULTS[_kind], 'rows': _rows[0]}
# The catalogue-style front end: D_we and D_pw instead of the four Table-1 diameters.
CATALOGUE_KEYS = ('roller_diameter_m', 'pitch_diameter_m')
TABLE1_DIAMETERS = ('roller_large_diameter_m', 'roller_small_diameter_m',
                    'inner_contact_large_diameter_m', 'inner_contact_small_diameter_m')
# The shipped preset: the paper's Table 1 bearing with the defaults of docs/model.md.
PRESET_PATH = Path(__file__).resolve().parent.parent / 'data' / 'paper_tdirb.yaml'
# Every shipped preset by name (``--config NAME`` takes one).
PRESETS = {'paper_tdirb': PRESET_PATH,
           'trb_pair_example': PRESET_PATH.with_name('trb_pair_example.yaml'),
           'crb_n305_example': PRESET_PATH.with_name('crb_n305_example.yaml')}
CROWN_PROFILES = ('iso_log', 'lundberg', 'johns_gohar', 'flat', 'none', 'table')  # none = flat
STIFFNESS_LAWS = ('palmgren', 'iso')


class ConfigError(ValueError):
    """A bearing description that is malformed, out of range or geometrically impossible."""


def _num(default: Any, unit: str, lo: float, hi: float, source: str, *,
         integer: bool = False, optional: bool = False, lo_open: bool = False) -> Any:
    return field(default=default, metadata={
        'unit': unit, 'range': (lo, hi), 'source': source, 'integer': integer,
        'optional': optional, 'lo_open': lo_open})


def _choice(default: str, choices: Sequence[str], source: str) -> Any:
    return field(default=default, metadata={'choices': tuple(choices), 'source': source})


@dataclass(frozen=True)
class BearingConfig:
    """
    Geometry, material and model options of a two-row tapered roller bearing (SI).

    The defaults are the paper's Table 1 bearing (Timken LM287649D) with the defaults of
    ``docs/model.md`` (Defaults). Each field's metadata gives unit, range and source.
    """

    name: str = field(default='Timken LM287649D (seed paper, Table 1)',
                      metadata={'text': True, 'source': 'label only'})
    bearing_type: str = _choice('tdirb', BEARING_TYPES,
                                "the paper's bearing; trb = one tapered row at z = 0 carrying "
                                '+Fz, trb_pair = two single tapered bearings at pair_spacing_m, '
                                'crb = one row of cylindrical rollers without rib')
    rows: int = _num(2, '-', 1, 2, 'rows of rollers: tdirb and trb_pair 2, trb 1, crb 1 or 2 '
                     '(a double-row CRB, its rows at +-row_offset_m)', integer=True)
    # --- geometry (paper Table 1) ---
    arrangement: str = _choice('X', ARRANGEMENTS, "model.md Frames: TDI rows face-to-face ('X')")
    rollers_per_row: int = _num(40, '-', 3, 500, 'paper Table 1', integer=True)
    inner_raceway_angle_deg: float = _num(10.8, 'deg', 0.0, 45.0, 'paper Table 1 (crb: 0)')
    outer_raceway_angle_deg: float = _num(12.5, 'deg', 0.0, 60.0, 'paper Table 1 (crb: 0)')
    roller_half_angle_deg: float = _num(0.85, 'deg', 0.0, 10.0, 'paper Table 1 (crb: 0)')
    effective_roller_length_m: float = _num(0.15875, 'm', 0.0, 2.0, 'paper Table 1',
                                            lo_open=True)
    roller_large_diameter_m: float = _num(0.08344, 'm', 0.0, 1.0, 'paper Table 1',
                                          lo_open=True)
    roller_small_diameter_m: float = _num(0.07849, 'm', 0.0, 1.0, 'paper Table 1',
                                          lo_open=True)
    inner_contact_large_diameter_m: float = _num(1.05515, 'm', 0.0, 20.0, 'paper Table 1',
                                                 lo_open=True)
    inner_contact_small_diameter_m: float = _num(0.99495, 'm', 0.0, 20.0, 'paper Table 1',
                                                 lo_open=True)
    row_offset_m: float = _num(0.100, 'm', 0.0, 5.0,
                               'large-end faces 90.1 mm from the row centre plus '
                               'a ~20 mm central rib (plausible 0.095-0.130 m)', lo_open=True)
    pair_spacing_m: Optional[float] = _num(
        None, 'm', 0.0, 20.0, 'trb_pair only (required there): axial distance between the '
        "two bearings' roller centres", optional=True, lo_open=True)
    roller_diameter_m: Optional[float] = _num(
        None, 'm', 0.0, 1.0, 'catalogue front end: mean roller diameter D_we; with '
        'pitch_diameter_m it replaces the four Table-1 diameters (roller length = L_we)',
        optional=True, lo_open=True)
    pitch_diameter_m: Optional[float] = _num(
        None, 'm', 0.0, 40.0, 'catalogue front end: pitch diameter D_pw of the roller centres',
        optional=True, lo_open=True)
    youngs_modulus_pa: float = _num(208e9, 'Pa', 1e9, 1e12, 'paper Table 1')
    poisson_ratio: float = _num(0.3, '-', 0.0, 0.5, 'paper Table 1', lo_open=True)
    # --- model options ---
    slices: int = _num(30, '-', 2, 400, '30 slices are within 0.2 % of 120 in case (a) '
                       '(check C9)', integer=True)
    crown_profile: str = _choice('iso_log', CROWN_PROFILES,
                                 'paper uses a fully logarithmic roller (ISO/TS 16281)')
    crown_table: Optional[Any] = field(default=None, metadata={
        'table': True, 'unit': 'm', 'range': (0.0, 1e-3),
        'source': "crown_profile 'table' only: the drop of each contact (the range) at "
                  'positions along the roller from its centre (towards +s), as [[s, drop], '
                  '...] or the path of a two-column CSV (relative to the YAML file); linear '
                  'between the points, which must span every slice centre'})
    crown_factor: float = _num(0.00045, '-', 0.0, 0.01,
                               'ISO/TS 16281 value for tapered rollers')
    crown_design_load_n: float = _num(100e3, 'N', 0.0, 1e9,
                                      'our choice: ~ peak roller load of paper case (a); used '
                                      'only by the lundberg and johns_gohar crowns',
                                      lo_open=True)
    stiffness_law: str = _choice('palmgren', STIFFNESS_LAWS,
                                 'Palmgren/Harris K1 = (3.84e-5)^(-10/9)')
    friction_coefficient: float = _num(0.20, '-', 0.0, 1.0,
                                       'mu_z,max calibrated to the paper case (a)')
    friction_mobilisation_load_n: float = _num(
        1000.0, 'N', 0.0, 1e7, 'our choice: under light bearing loads a roller carrying Q < Q_m '
        'has the share 1 - (1 - Q/Q_m)^3 of the raceway friction (docs/model.md, Departures); '
        "about the load at which a crowned roller's contact spans the 2 mu h_D its friction "
        "couple needs; 0 = the paper's full mu always")
    light_load_n: float = _num(
        10e3, 'N', 0.0, 1e9, 'our choice: the bearing load (F_ref) below which friction '
        'mobilisation applies, fully at no load, fading linearly to none at this load; the '
        "paper's law has an equilibrium from about 3 kN on for the paper bearing")
    flange_contact_height_m: float = _num(0.025, 'm', 0.0, 1.0,
                                          '~0.6 x D_max/2, usual TRB practice')
    roller_end_radius_m: Optional[float] = _num(
        None, 'm', 0.0, 1e3, 'default 0.9 x (apex distance + L_r/2)',
        optional=True, lo_open=True)
    flange_contact_constant: Optional[float] = _num(
        None, 'N/m^1.5', 0.0, 1e30, 'default (4/3) E* sqrt(R_s), sphere on flat',
        optional=True, lo_open=True)
    raceway_clearance_m: float = _num(0.0, 'm', -1e-3, 1e-3,
                                      'zero clearance (paper: zero axial preload); '
                                      'negative = interference (preload)')
    flange_gap_m: float = _num(0.0, 'm', -1e-3, 1e-3, 'zero rib gap')
    axial_end_play_m: Optional[float] = _num(
        None, 'm', -2e-3, 2e-3, 'trb_pair only: axial end play e_a of the shaft between the two '
        'bearings, converted exactly through the kinematics to the per-contact play (in place '
        'of raceway_clearance_m); null = none; negative = preload', optional=True)
    diametral_clearance_m: Optional[float] = _num(
        None, 'm', -2e-3, 2e-3, 'crb only: diametral operating clearance s_d, a play of s_d/4 '
        'at each contact (ISO/TS 16281 eq. 38); null = none; negative = preload',
        optional=True)
    first_roller_azimuth_rad: float = _num(0.0, 'rad', -math.tau, math.tau,
                                           'roller 0 at the bottom (psi = 0)')
    # --- life and static safety (ISO/TS 16281:2008, ISO 281, ISO 76; docs/life.md) ---
    dynamic_rating_n: Optional[float] = _num(
        None, 'N', 0.0, 1e10, 'catalogue C_r of the whole bearing (trb_pair: of each of the '
        "two); null = computed by ISO 281 (L10r scales with C_r^4: use the manufacturer's "
        'value)', optional=True, lo_open=True)
    static_rating_n: Optional[float] = _num(
        None, 'N', 0.0, 1e10, 'catalogue C_0r; null = computed by ISO 76 (information only)',
        optional=True, lo_open=True)
    rating_factor_bm: float = _num(1.1, '-', 0.5, 2.0, 'ISO 281:2007 Table 1, tapered and '
                                   'cylindrical roller bearings (owner to confirm)')
    rotating_ring: str = _choice('inner', ('inner', 'outer'), 'the ring that rotates relative '
                                 'to the load; the paper: shaft and inner ring rotate')
    edge_factor: str = _choice('eq60', ('eq60', 'none'), 'ISO/TS 16281 eq. (60) lamina '
                               'edge-stress factor, or none')
    static_reference_pressure_pa: float = _num(4.0e9, 'Pa', 1e8, 1e10, 'ISO 76: roller '
                                               'bearings, centre of the most loaded contact')
    fatigue_threshold_pa: float = _num(1.5e9, 'Pa', 1e8, 1e10, 'ISO 281:2007 C_u: 1500 MPa '
                                       'maximum Hertz stress (owner to confirm)')

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _check_field(f, getattr(self, f.name))
        if (self.roller_diameter_m is None) != (self.pitch_diameter_m is None):
            raise ConfigError('the catalogue front end needs both roller_diameter_m and '
                              'pitch_diameter_m')
        if self.pitch_diameter_m is not None:
            for key, value in _table1_diameters(self).items():
                object.__setattr__(self, key, value)        # derived: one source
        object.__setattr__(self, 'crown_table', _crown_table(self))
        if self.axial_end_play_m is not None and self.raceway_clearance_m != 0.0:
            raise ConfigError('give axial_end_play_m or raceway_clearance_m, not both')
        if self.rows not in ROWS[self.bearing_type]:
            raise ConfigError(f'rows = {self.rows}: bearing_type {self.bearing_type} has '
                              f'{" or ".join(map(str, ROWS[self.bearing_type]))}')
        if (self.bearing_type == 'trb_pair') != (self.pair_spacing_m is not None):
            raise ConfigError('pair_spacing_m is required for bearing_type trb_pair and '
                              'read by no other type')
        _check_geometry(self)

    @property
    def row_positions_m(self):
        """Return the axial positions of the row centres [m], one per row."""
        if self.rows == 1:
            return (0.0,)
        half = 0.5 * self.pair_spacing_m if self.bearing_type == 'trb_pair' \
            else self.row_offset_m
        return (half, -half)

    def with_overrides(self, overrides: Mapping[str, Any]) -> 'BearingConfig':
        """
        Return a copy with some fields replaced.

        Parameters
        ----------
        overrides : mapping
            Field name -> new value. Strings are parsed as YAML scalars (``'0.1'`` -> 0.1).

        Returns
        -------
        BearingConfig
            The validated copy. Raises :class:`ConfigError` naming a bad key or value.

        """
        values = dataclasses.asdict(self)
        given = {}
        for key, value in overrides.items():
            if key not in values:
                raise ConfigError(f'unknown bearing key {key!r} (known: {", ".join(values)})')
            text = dataclasses.fields(BearingConfig)[list(values).index(key)].metadata.get(
                'text')
            given[key] = _parse_scalar(value) if isinstance(value, str) and not text else value
        kind = given.get('bearing_type', self.bearing_type)
        if kind != self.bearing_type and kind in TYPE_DEFAULTS:
            values.update(TYPE_DEFAULTS[kind])             # the new type's own defaults
        defaults = {f.name: f.default for f in dataclasses.fields(BearingConfig)}
        for key, types in TYPE_KEYS.items():
            # (A key at its default is no request: a rendered preset lists every key.)
            if key in given and given[key] != defaults[key] and kind not in types:
                raise ConfigError(f'{key} = {given[key]!r} does not belong to bearing_type '
                                  f'{kind} (it is read by {", ".join(types)})')
        values.update(given)
        clash = [k for k in TABLE1_DIAMETERS if k in given]
        if clash and values['pitch_diameter_m'] is not None:
            raise ConfigError(f'{clash[0]} is derived from roller_diameter_m and '
                              'pitch_diameter_m: give one set of diameters, not both')
        return BearingConfig(**values)

    def describe(self) -> Dict[str, Dict[str, Any]]:
        """Return {key: {'value', 'unit', 'range', 'source'}} for documentation and --help."""
        out = {}
        for f in dataclasses.fields(self):
            entry = {'value': getattr(self, f.name), 'source': f.metadata.get('source', '')}
            if 'unit' in f.metadata:
                entry['unit'] = f.metadata['unit']
                entry['range'] = f.metadata['range']
            if 'choices' in f.metadata:
                entry['choices'] = f.metadata['choices']
            out[f.name] = entry
        return out


class _Loader(yaml.SafeLoader):
    """
    YAML as a user writes it: every float Python accepts, no key twice.

    YAML 1.1 (PyYAML) reads ``208e9`` or ``2.1e11`` as strings (its floats need a dot and a
    signed exponent); a number-like plain scalar is a float here. A key given twice would
    silently keep the last value: it is refused.
    """

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f'key {key!r} is given twice', key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)$'), list('-+0123456789.'))


def parse_yaml(text: str) -> Any:
    """Parse YAML text with :class:`_Loader` (raises yaml.YAMLError)."""
    return yaml.load(text, Loader=_Loader)


def yaml_problem(err: yaml.YAMLError) -> str:
    """Return a YAML error as one line: the problem and where."""
    mark = getattr(err, 'problem_mark', None)
    problem = getattr(err, 'problem', None) or str(err).splitlines()[0]
    return f'{problem} (line {mark.line + 1}, column {mark.column + 1})' if mark else problem


def _parse_scalar(text: str) -> Any:
    try:
        return parse_yaml(text)
    except yaml.YAMLError:
        return text


def _check_field(f: dataclasses.Field, value: Any) -> None:
    meta = f.metadata
    name = f.name
    if meta.get('table'):
        return                                  # checked by _crown_table
    if meta.get('text'):
        if not isinstance(value, str):
            raise ConfigError(f'{name} must be a string, not {value!r}')
        return
    if 'choices' in meta:
        if value not in meta['choices']:
            raise ConfigError(f'{name} = {value!r} is not one of {", ".join(meta["choices"])}')
        return
    if value is None and meta.get('optional'):
        return
    problem = number_problem(name, value, meta['unit'], *meta['range'],
                             lo_open=meta.get('lo_open', False),
                             integer=meta.get('integer', False))
    if problem:
        raise ConfigError(problem)


def _table1_diameters(c: BearingConfig) -> Dict[str, float]:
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


def _crown_table(c: BearingConfig):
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


def _check_cylindrical(c: BearingConfig) -> None:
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
    if c.rows == 1 and c.row_offset_m != BearingConfig.row_offset_m:
        raise ConfigError('row_offset_m is read by a double-row CRB only (rows: 2)')
    if c.pitch_diameter_m <= c.roller_diameter_m:
        raise ConfigError(f'pitch_diameter_m = {c.pitch_diameter_m:g} must exceed '
                          f'roller_diameter_m = {c.roller_diameter_m:g}')
    if c.rollers_per_row * c.roller_diameter_m >= math.pi * c.pitch_diameter_m:
        raise ConfigError(
            f'rollers_per_row = {c.rollers_per_row} rollers of {c.roller_diameter_m:g} m do not '
            f'fit on the pitch circle (circumference {math.pi * c.pitch_diameter_m:.4g} m)')


def _check_geometry(c: BearingConfig) -> None:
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


PRESET_HEADER = """\
# Bearing preset: the seed paper's Table 1 bearing (Timken LM287649D, 5 MW direct drive)
# with the model defaults of docs/model.md (Defaults). SI units; the unit is in the key.
# Every key is optional (a missing key keeps this default); `tdirb ... --set KEY=VALUE`
# overrides one. Each line says the unit, the allowed range and where the value comes from.
# Written from tdirb_ros/core/config.py by render_preset(); a test holds the two equal.
"""


def render_preset(config: Optional['BearingConfig'] = None) -> str:
    """Return the bearing YAML of ``config`` (default: the paper's), one commented key a line."""
    lines = [PRESET_HEADER]
    for key, entry in (config or BearingConfig()).describe().items():
        value = entry['value']
        text = 'null' if value is None else (f"'{value}'" if isinstance(value, str)
                                             else repr(value))
        if 'choices' in entry:
            about = f'one of {"|".join(entry["choices"])}; {entry["source"]}'
        elif 'unit' in entry:
            lo, hi = entry['range']
            about = f'[{entry["unit"]}] range {lo:g}..{hi:g}; {entry["source"]}'
        else:
            about = entry['source']
        lines.append(f'{key}: {text}  # {about}')
    return '\n'.join(lines) + '\n'


def load_config(path: Optional[Path] = None,
                overrides: Optional[Mapping[str, Any]] = None) -> BearingConfig:
    """
    Read a bearing YAML file (flat ``key: value``) and apply overrides.

    Parameters
    ----------
    path : Path, optional
        YAML file, or the name of a shipped preset (:data:`PRESETS`); ``None`` means the
        built-in defaults (the paper's bearing).
    overrides : mapping, optional
        Field name -> value (strings are parsed as YAML scalars), applied after the file.

    Returns
    -------
    BearingConfig
        Raises :class:`ConfigError` naming the file, key and value on any problem.

    """
    base = BearingConfig()
    if path is not None:
        path = Path(path)
        if not path.exists() and str(path) in PRESETS:
            path = PRESETS[str(path)]
        try:
            data = parse_yaml(path.read_text(encoding='utf-8'))
        except OSError as err:
            raise ConfigError(f'cannot read bearing config {path}: {err.strerror}') from err
        except UnicodeDecodeError as err:
            raise ConfigError(f'{path}: not a text file (byte {err.start} is not UTF-8)') \
                from err
        except yaml.YAMLError as err:
            raise ConfigError(f'{path}: not valid YAML: {yaml_problem(err)}') from err
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(f'{path}: expected a mapping of key: value, '
                              f'got {type(data).__name__}')
        table = data.get('crown_table')
        if isinstance(table, str) and not Path(table).is_absolute():
            data['crown_table'] = str(path.parent / table)     # relative to the YAML file
        try:
            base = base.with_overrides(data)
        except ConfigError as err:
            raise ConfigError(f'{path}: {err}') from err
    if overrides:
        base = base.with_overrides(overrides)
    return base


def parse_overrides(items: Sequence[str]) -> Dict[str, str]:
    """Turn ``['KEY=VALUE', ...]`` into a dict; raise :class:`ConfigError` on a malformed item."""
    out = {}
    for item in items:
        key, sep, value = item.partition('=')
        if not sep or not key.strip():
            raise ConfigError(f'--set expects KEY=VALUE, not {item!r}')
        out[key.strip()] = value.strip()
    return out
