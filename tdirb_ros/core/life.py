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
Bearing life and static safety of a solved state, and damage over a stream (docs/life.md).

* :class:`LifeModel` - the ratings of a bearing, once (ISO 281 C_r, ISO 76 C_0r, the ISO/TS 16281
  raceway and lamina ratings), and :meth:`LifeModel.evaluate`: the basic reference rating life
  L10r of a solved state by the lamina method of ISO/TS 16281:2008, its static safety S0 from the
  contact pressure, and the damage rate at a shaft speed.
* :class:`DamageAccumulator` - Palmgren-Miner damage over states stamped in time, with gaps,
  invalid states and a JSON state that survives restarts.

Tags (L-n) name the formulas. Inside: N, mm, MPa; lives in million revolutions (Mrev).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
import hashlib
import json
import math
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from .checks import number_problem
from .loadcase import InputError
from .results import SolveResult

STANDARD = 'ISO/TS 16281:2008'
LAMBDA_NU = 0.83                 # TS eq. (49): reduction factor of radial roller bearings
# ISO 281:2007 Table 7 (radial roller bearings): f_c against gamma = D_we cos(alpha) / D_pw.
FC_GAMMA = np.round(np.arange(1, 31) * 0.01, 2)
FC_TABLE = np.array([52.1, 60.8, 66.5, 70.7, 74.1, 76.9, 79.2, 81.2, 82.8, 84.2, 85.4, 86.4,
                     87.1, 87.7, 88.2, 88.5, 88.7, 88.8, 88.8, 88.7, 88.5, 88.2, 87.9, 87.5,
                     87.0, 86.4, 85.8, 85.2, 84.5, 83.8])
# TS eq. (60) holds for a total misalignment below 4 arc minutes.
EQ60_MAX_MISALIGNMENT_RAD = 4.0 / 60.0 * math.pi / 180.0


@dataclass(frozen=True)
class Ratings:
    """What a bearing can carry, computed once (N; SI)."""

    C_r: float                  # basic dynamic radial rating of the whole bearing
    C_r_source: str             # 'catalogue' or 'ISO 281 computed'
    C_0r: float                 # basic static radial rating
    C_0r_source: str
    Q_ci: float                 # raceway (rolling-element) ratings, TS eqs. (47), (48)
    Q_ce: float
    q_ci: float                 # lamina ratings, TS eqs. (56), (57)
    q_ce: float
    gamma: float                # D_we cos(alpha) / D_pw
    f_c: float


def fc_factor(gamma: float) -> float:
    """Return f_c of ISO 281:2007 Table 7 at ``gamma``, linearly interpolated (L-3)."""
    if not FC_GAMMA[0] <= gamma <= FC_GAMMA[-1]:
        raise InputError(f'gamma = D_we cos(alpha) / D_pw = {gamma:.4f} is outside ISO 281 '
                         'Table 7 (0.01 to 0.30)')
    return float(np.interp(gamma, FC_GAMMA, FC_TABLE))


def raceway_ratings(c_r: float, z: int, rows: int, cos_alpha: float,
                    gamma: float) -> Tuple[float, float]:
    """Return (Q_ci, Q_ce) of TS eqs. (47), (48) from the bearing's C_r (L-4)."""
    a = 1.038 * ((1.0 - gamma) / (1.0 + gamma)) ** (143.0 / 108.0)
    base = c_r / (LAMBDA_NU * z * cos_alpha * rows ** (7.0 / 9.0))
    return (base / 0.378 * (1.0 + a ** 4.5) ** (2.0 / 9.0),
            base / 0.364 * (1.0 + a ** -4.5) ** (2.0 / 9.0))


def edge_factors(n_s: int) -> np.ndarray:
    """Return the TS eq. (60) factors f_k, k = 1..n_s (L-6); the centre of an odd n_s is 1."""
    k = np.arange(1, n_s + 1)
    arg = 1.985 * np.abs(2 * k - n_s - 1) / (2.0 * n_s - 2.0)
    with np.errstate(divide='ignore'):
        f = 1.0 - 0.01 / np.log(arg)
    f[arg == 0.0] = 1.0
    return f


def life_from_sums(s: float) -> float:
    """Return S^(-8/9) [Mrev], infinite for no load (L-8)."""
    return math.inf if s <= 0.0 else s ** (-8.0 / 9.0)


@dataclass(frozen=True)
class RacewayLife:
    """One raceway of one row: its most loaded point and its own life."""

    p_max_pa: float
    roller: int
    azimuth_deg: float
    slice_index: int
    S0: float
    L10r_Mrev: float
    laminae_above_fatigue: int

    def to_dict(self) -> Dict[str, Any]:
        """Return the JSON object (infinite lives as null; the slice index as ``slice``)."""
        out = {k: _json_number(v) for k, v in asdict(self).items()}
        out['slice'] = out.pop('slice_index')
        return out


@dataclass(frozen=True)
class RowLife:
    """One row: its life and equivalent rolling-element loads (TS: L_i = (Q_ci / Q_ei)^4)."""

    row: int
    L10r_Mrev: float
    Q_e_inner_N: float
    Q_e_outer_N: float
    inner: RacewayLife
    outer: RacewayLife

    def to_dict(self) -> Dict[str, Any]:
        """Return the JSON object."""
        return {'row': self.row, 'L10r_Mrev': _json_number(self.L10r_Mrev),
                'Q_e_inner_N': self.Q_e_inner_N, 'Q_e_outer_N': self.Q_e_outer_N,
                'inner': self.inner.to_dict(), 'outer': self.outer.to_dict()}


@dataclass(frozen=True)
class LifeResult:
    """Life, static safety and damage rate of one solved state (SI; lives in Mrev)."""

    standard: str
    C_r_N: float
    C_r_source: str
    C_0r_N: float
    speed_rpm: float
    L10r_Mrev: float
    L10r_no_edge_Mrev: float
    L10rh_h: float
    damage_rate_per_h: float
    P_ref_N: float
    S0: float
    stress_ratio: float
    p_max_pa: float
    eq60_valid: bool
    end_lamina_loaded: bool
    laminae_above_fatigue: int
    end_lamina_share: float
    largest_lamina: Dict[str, Any]
    rows: List[RowLife] = field(default_factory=list)

    def to_dict(self) -> Dict[str, Any]:
        """Return the ``life`` block of ``tdirb solve --life --json`` (inf lives as null)."""
        out = {k: _json_number(v) for k, v in asdict(self).items() if k != 'rows'}
        out['rows'] = [r.to_dict() for r in self.rows]
        return out


def _json_number(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class LifeModel:
    """The ratings of one bearing and the life of its solved states."""

    def __init__(self, model):
        cfg, g = model.config, model.geometry
        self.config = cfg
        self.n_s = g.n_slices
        self.z = g.n_rollers
        self.n_rows = g.n_rows
        # Rows per rated bearing (ISO 281's i): a pair of single bearings is rated as two
        # bearings of one row each, their lamina sums added like a double row's.
        self.rows = 1 if cfg.bearing_type == 'trb_pair' else g.n_rows
        alpha = g.alpha_o            # the cup angle: the ISO 281 / ISO 355 convention
        cos_a = math.cos(alpha)
        d_we, d_pw, l_we = g.d_m, 2.0 * g.r_c, g.l_we
        gamma = d_we * cos_a / d_pw
        f_c = fc_factor(gamma)
        c_r = cfg.rating_factor_bm * f_c * (self.rows * l_we * cos_a) ** (7.0 / 9.0) \
            * self.z ** 0.75 * d_we ** (29.0 / 27.0)                          # (L-2)
        c_0r = 44.0 * (1.0 - gamma) * self.rows * self.z * l_we * d_we * cos_a  # (L-9)
        c_r_source = 'ISO 281 computed'
        if cfg.dynamic_rating_n is not None:
            c_r, c_r_source = cfg.dynamic_rating_n, 'catalogue'
        c_0r_source = 'ISO 76 computed'
        if cfg.static_rating_n is not None:
            c_0r, c_0r_source = cfg.static_rating_n, 'catalogue'
        q_ci, q_ce = raceway_ratings(c_r, self.z, self.rows, cos_a, gamma)
        lamina = self.n_s ** (-7.0 / 9.0)                                       # (L-5)
        self.ratings = Ratings(c_r, c_r_source, c_0r, c_0r_source, q_ci, q_ce, q_ci * lamina,
                               q_ce * lamina, gamma, f_c)
        self.f_k = edge_factors(self.n_s) if cfg.edge_factor == 'eq60' \
            else np.ones(self.n_s)
        self.edge_weight = self.f_k ** 4.5           # what f_k does to a contribution
        self.azimuth_deg = np.degrees(g.psi[:self.z])

    def contributions(self, slices_inner, slices_outer, f_k) -> np.ndarray:
        """
        Return the lamina contributions to S, (row, raceway, lamina) (L-7, L-8).

        Each is (q_ke / q_c)^(9/2) with the lamina loads weighted by ``f_k`` (n_s,). The power
        means run over all Z rollers of a row; the rotating raceway uses exponent 4, the
        stationary one 9/2.
        """
        return self._unweighted(slices_inner, slices_outer) * f_k ** 4.5

    def _unweighted(self, slices_inner, slices_outer) -> np.ndarray:
        """
        :meth:`contributions` with f_k = 1.

        A lamina weight is the same for every roller of a row, so it leaves the power mean
        as a factor: the weighted contribution is this one times f_k^(9/2).
        """
        r = self.ratings
        out = np.empty((self.n_rows, 2, self.n_s))
        for k, (slices, q_c) in enumerate(((slices_inner, r.q_ci), (slices_outer, r.q_ce))):
            rotating = (k == 0) == (self.config.rotating_ring == 'inner')
            squared = slices * slices
            # x^4 and x^(9/2) = x^4 sqrt(x) by products: 4x faster than the general power.
            power, powered = (4.0, squared * squared) if rotating \
                else (4.5, squared * squared * np.sqrt(slices))
            q_e = (np.add.reduce(powered, axis=1) / self.z) ** (1.0 / power)  # (row, lamina)
            out[:, k] = (q_e / q_c) ** 4.5
        return out

    def evaluate(self, result: SolveResult, speed_rpm: float) -> LifeResult:
        """Return the life, static safety and damage rate of ``result`` at ``speed_rpm``."""
        problem = number_problem('speed_rpm', speed_rpm, 'rpm', magnitude=1e5)
        if problem:
            raise InputError(problem)
        cfg, r = self.config, self.ratings
        inner, outer = result.slice_inner, result.slice_outer            # (rows, Z, n_s) N
        plain = self._unweighted(inner, outer)
        parts = plain if cfg.edge_factor == 'none' else plain * self.edge_weight
        total = float(parts.sum())
        l10r = life_from_sums(total)
        end = (inner[:, :, [0, -1]] > 0.0).any() or (outer[:, :, [0, -1]] > 0.0).any()
        p_ref = 0.0 if math.isinf(l10r) else r.C_r / l10r ** 0.3
        speed = abs(speed_rpm)
        l10rh = math.inf if math.isinf(l10r) or speed == 0.0 else 1e6 * l10r / (60.0 * speed)
        rate = 0.0 if math.isinf(l10r) else 60.0 * speed / (1e6 * l10r)
        p_ref_pa = cfg.static_reference_pressure_pa
        pressures = (result.pressure_inner, result.pressure_outer)
        rows = []
        for i in range(self.n_rows):
            raceways = []
            for k, p in enumerate(pressures):
                j, s = np.unravel_index(int(np.argmax(p[i])), p[i].shape)
                p_max = float(p[i, j, s])
                raceways.append(RacewayLife(
                    p_max, int(j), float(self.azimuth_deg[j]), int(s),
                    math.inf if p_max == 0.0 else (p_ref_pa / p_max) ** 2,        # (L-10)
                    life_from_sums(float(parts[i, k].sum())),
                    int((p[i] > cfg.fatigue_threshold_pa).sum())))
            s_i, s_e = float(parts[i, 0].sum()), float(parts[i, 1].sum())
            rows.append(RowLife(i + 1, life_from_sums(s_i + s_e), r.Q_ci * s_i ** (2.0 / 9.0),
                                r.Q_ce * s_e ** (2.0 / 9.0), *raceways))
        p_max = max(rw.p_max_pa for row in rows for rw in (row.inner, row.outer))
        largest = np.unravel_index(int(np.argmax(parts)), parts.shape)
        tilt = math.hypot(*result.displacement[3:])
        return LifeResult(
            standard=STANDARD, C_r_N=r.C_r, C_r_source=r.C_r_source, C_0r_N=r.C_0r,
            speed_rpm=float(speed_rpm), L10r_Mrev=l10r,
            L10r_no_edge_Mrev=life_from_sums(float(plain.sum())), L10rh_h=l10rh,
            damage_rate_per_h=rate, P_ref_N=p_ref,
            S0=math.inf if p_max == 0.0 else (p_ref_pa / p_max) ** 2,
            stress_ratio=math.inf if p_max == 0.0 else p_ref_pa / p_max, p_max_pa=p_max,
            eq60_valid=bool(tilt <= EQ60_MAX_MISALIGNMENT_RAD and not end),
            end_lamina_loaded=bool(end),
            laminae_above_fatigue=sum(rw.laminae_above_fatigue for row in rows
                                      for rw in (row.inner, row.outer)),
            end_lamina_share=0.0 if total == 0.0 else float(
                parts[:, :, [0, -1]].sum()) / total,
            largest_lamina={'row': int(largest[0]) + 1,
                            'raceway': ('inner', 'outer')[int(largest[1])],
                            'slice': int(largest[2])},
            rows=rows)


def config_hash(config) -> str:
    """Return a digest of every model input of a bearing (what a damage history depends on)."""
    values = {k: v for k, v in asdict(config).items() if k != 'name'}
    return hashlib.sha256(json.dumps(values, sort_keys=True).encode()).hexdigest()[:16]


GAP_POLICIES = ('skip', 'hold')


@dataclass
class DamageAccumulator:
    """
    Palmgren-Miner damage on the L10r of each state, trapezoidal in header stamps (L-12..15).

    ``add`` takes one state: its stamp, damage rate [1/s], |shaft speed| [rad/s] and whether it
    is valid (converged, no input error, fresh speed). Between two valid states no further than
    ``max_gap_s`` apart, damage and revolutions are integrated; otherwise the interval is
    unmonitored, or (``gap_policy='hold'``) integrated with the last valid rate and counted as
    held. Below ``min_speed`` [rad/s] no revolutions count. D is the consumed fraction of the
    L10 (90 % survival) life: a relative index, not a failure probability.
    """

    config_hash: str = ''
    max_gap_s: float = 60.0
    gap_policy: str = 'skip'
    min_speed: float = 0.01
    damage: float = 0.0
    revolutions: float = 0.0
    monitored_s: float = 0.0
    unmonitored_s: float = 0.0
    held_s: float = 0.0
    time_above_fatigue_s: float = 0.0
    rev_above_fatigue: float = 0.0
    S0_min: float = math.inf
    p_max_max_pa: float = 0.0
    S0_min_stamp_ns: Optional[int] = None
    p_max_max_stamp_ns: Optional[int] = None
    last_stamp_ns: Optional[int] = None
    last_rate: float = 0.0
    last_speed: float = 0.0
    last_valid: bool = False
    last_above: bool = False

    def __post_init__(self):
        if self.gap_policy not in GAP_POLICIES:
            raise InputError(f'gap_policy must be one of {", ".join(GAP_POLICIES)}, not '
                             f'{self.gap_policy!r}')
        for name in ('max_gap_s', 'min_speed', 'damage', 'revolutions'):
            problem = number_problem(name, getattr(self, name), '', 0.0, math.inf)
            if problem:
                raise InputError(problem)

    def add(self, stamp_ns: int, damage_rate_per_s: float, speed_rad_s: float, valid: bool,
            p_max_pa: float = 0.0, s0: float = math.inf, above_fatigue: bool = False) -> None:
        """Add one state. Raises InputError (state kept) when the stamp runs backwards."""
        speed = abs(speed_rad_s)
        if not (math.isfinite(damage_rate_per_s) and math.isfinite(speed)):
            valid = False
        if speed < self.min_speed:
            speed, damage_rate_per_s = 0.0, 0.0
        if self.last_stamp_ns is not None and stamp_ns < self.last_stamp_ns:
            raise InputError(f'stamp {stamp_ns} ns runs backwards (last {self.last_stamp_ns} '
                             'ns): sample dropped, damage kept')
        if self.last_stamp_ns is not None:
            dt = (stamp_ns - self.last_stamp_ns) * 1e-9
            if valid and self.last_valid and dt <= self.max_gap_s:
                self._integrate(dt, self.last_rate, damage_rate_per_s, self.last_speed, speed,
                                self.last_above and above_fatigue)
                self.monitored_s += dt
            elif self.gap_policy == 'hold' and self.last_valid:
                self._integrate(dt, self.last_rate, self.last_rate, self.last_speed,
                                self.last_speed, self.last_above)
                self.held_s += dt
            else:
                self.unmonitored_s += dt
        if valid:
            if s0 < self.S0_min:
                self.S0_min, self.S0_min_stamp_ns = s0, stamp_ns
            if p_max_pa > self.p_max_max_pa:
                self.p_max_max_pa, self.p_max_max_stamp_ns = p_max_pa, stamp_ns
            self.last_rate, self.last_speed = damage_rate_per_s, speed
            self.last_above = above_fatigue
        self.last_valid = valid
        self.last_stamp_ns = stamp_ns

    def _integrate(self, dt, rate0, rate1, speed0, speed1, above):
        self.damage += 0.5 * (rate0 + rate1) * dt
        revolutions = 0.5 * (speed0 + speed1) * dt / (2.0 * math.pi)
        self.revolutions += revolutions
        if above:
            self.time_above_fatigue_s += dt
            self.rev_above_fatigue += revolutions

    @property
    def equivalent_L10r_Mrev(self) -> float:
        """Return the L10r of a constant state that would have done the same damage."""
        return math.inf if self.damage == 0.0 else 1e-6 * self.revolutions / self.damage

    def to_json(self, package_version: str) -> str:
        """Return the state as JSON (the damage state file)."""
        data = {k: _json_number(v) if isinstance(v, float) else v
                for k, v in asdict(self).items()}
        data.update(standard=STANDARD, version=package_version)
        return json.dumps(data, indent=1, sort_keys=True)

    @classmethod
    def from_json(cls, text: str, config_hash_now: str) -> 'DamageAccumulator':
        """Read a damage state; refuse another bearing configuration or standard edition."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise InputError(f'not a damage state (invalid JSON: {err.msg}, line '
                             f'{err.lineno})') from err
        if not isinstance(data, dict) or 'damage' not in data or 'revolutions' not in data:
            raise InputError('not a damage state (no damage and revolutions)')
        if data.get('standard') != STANDARD:
            raise InputError(f'damage state of {data.get("standard")!r}, not {STANDARD}')
        if data.get('config_hash') != config_hash_now:
            raise InputError(f'damage state of another bearing configuration (hash '
                             f'{data.get("config_hash")}, now {config_hash_now})')
        data.pop('standard')
        data.pop('version', None)
        for key in ('S0_min',):
            if data.get(key) is None:
                data[key] = math.inf
        try:
            return cls(**data)
        except TypeError as err:
            raise InputError(f'not a damage state ({err})') from err
