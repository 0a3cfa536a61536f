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

from .bearing_types import (BEARING_TYPES, check_bearing, ConfigError, derived_values,
                            TABLE1_DIAMETERS, TYPE_DEFAULTS, TYPE_KEYS)
from .checks import number_problem

ARRANGEMENTS = ('X', 'O')
# The shipped preset: the paper's Table 1 bearing with the defaults of docs/model.md.
PRESET_PATH = Path(__file__).resolve().parent.parent / 'data' / 'paper_tdirb.yaml'
# Every shipped preset by name (``--config NAME`` takes one).
PRESETS = {'paper_tdirb': PRESET_PATH,
           'trb_pair_example': PRESET_PATH.with_name('trb_pair_example.yaml'),
           'crb_n305_example': PRESET_PATH.with_name('crb_n305_example.yaml')}
CROWN_PROFILES = ('iso_log', 'lundberg', 'johns_gohar', 'flat', 'none', 'table')  # none = flat
STIFFNESS_LAWS = ('palmgren', 'iso')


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
        for key, value in derived_values(self).items():
            object.__setattr__(self, key, value)            # derived: one source
        check_bearing(self)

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
        fields = {f.name: f for f in dataclasses.fields(BearingConfig)}
        given = {}
        for key, value in overrides.items():
            if key not in fields:
                raise ConfigError(f'unknown bearing key {key!r} (known: {", ".join(values)})')
            text = fields[key].metadata.get('text')
            given[key] = _parse_scalar(value) if isinstance(value, str) and not text else value
        kind = given.get('bearing_type', self.bearing_type)
        if kind != self.bearing_type and kind in TYPE_DEFAULTS:
            values.update(TYPE_DEFAULTS[kind])             # the new type's own defaults
        for key, types in TYPE_KEYS.items():
            # (A key at its default is no request: a rendered preset lists every key.)
            if key in given and given[key] != fields[key].default and kind not in types:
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
