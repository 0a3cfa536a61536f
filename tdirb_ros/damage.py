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
Life and damage of one stream, for the node and the replay alike (docs/life.md).

Speed pairing, Miner over the solved states, the life status and summary, and the damage
state file.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
import time
from typing import Dict, Optional, Tuple

from . import __version__
from .atomic import atomic_path
from .core import InputError, SolveResult
from .core.life import config_hash, DamageAccumulator, LifeModel, LifeResult, STANDARD
from .health import ERROR, OK, Status, WARN
from .messages import SpeedSample
from .pairing import SampleStore

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
# WARN when more than this share of the stream's time was not monitored.
UNMONITORED_WARN = 0.10


class StateFileError(Exception):
    """A damage state file that must not be continued (another bearing, corrupt, unreadable)."""


def load_state(path: Path, model, settings, initial_damage=0.0, initial_revolutions=0.0,
               reset=False) -> Tuple[DamageAccumulator, str]:
    """
    Return the accumulator to continue from ``path`` (or a new one) and a note on what happened.

    A file of another bearing configuration or standard edition, or one that cannot be read,
    raises :class:`StateFileError` unless ``reset``: then the old file is kept aside (renamed
    with a time suffix), never deleted, and the new state starts from the initial values.
    """
    digest = config_hash(model.config)
    fresh = DamageAccumulator(digest, settings.max_gap_s, settings.gap_policy,
                              settings.min_speed, damage=initial_damage,
                              revolutions=initial_revolutions)
    if path is None or not Path(path).exists():
        return fresh, 'new damage state'
    path = Path(path)
    try:
        state = DamageAccumulator.from_json(path.read_text(encoding='utf-8'), digest)
    except (InputError, OSError, UnicodeDecodeError) as err:
        if not reset:
            raise StateFileError(f'{path}: {err} (set reset_damage to start anew; the file is '
                                 'then kept aside)') from err
        aside = path.with_name(f'{path.name}.refused-{time.strftime("%Y%m%dT%H%M%S")}')
        os.replace(path, aside)
        return fresh, f'{path}: {err}; kept aside as {aside.name}, started anew'
    state.max_gap_s, state.gap_policy, state.min_speed = (settings.max_gap_s,
                                                          settings.gap_policy,
                                                          settings.min_speed)
    return state, f'continued from {path} (damage {state.damage:.4g})'


def save_state(path: Path, state: DamageAccumulator) -> None:
    """Write the damage state atomically: temporary file, fsync, rename, fsync of the folder."""
    path = Path(path)
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.partial')
    with open(tmp, 'w', encoding='utf-8') as out:
        out.write(state.to_json(__version__))
        out.flush()
        os.fsync(out.fileno())
    os.replace(tmp, path)
    try:
        folder = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(folder)
        finally:
            os.close(folder)
    except OSError:
        pass                     # a folder that cannot be fsynced (some filesystems)


class StreamLife:
    """Rating life of every solved state of a stream and the damage it accumulates."""

    def __init__(self, model, settings, state: Optional[DamageAccumulator] = None):
        self.model = model
        self.settings = settings
        self.life = LifeModel(model)
        self.state = state or DamageAccumulator(config_hash(model.config), settings.max_gap_s,
                                                settings.gap_policy, settings.min_speed)
        self.speeds = SampleStore()
        self.last: Optional[LifeResult] = None
        self.note = ''                   # why the last state did not count (or '')
        self.window_s0 = math.inf
        self.window_p_max = 0.0
        # Revolutions by p_max (100 MPa bins) and by L10r decade: a duty-cycle export.
        self.by_pressure: Dict[int, float] = {}
        self.by_decade: Dict[int, float] = {}

    def add_speed(self, sample: SpeedSample) -> None:
        """Store a shaft speed sample (topic speed source)."""
        if sample.error is None:
            self.speeds.add(sample)

    def speed_at(self, stamp_ns: int) -> Tuple[float, bool]:
        """Return (speed [rpm], fresh) for a wrench stamp."""
        s = self.settings
        if s.speed_source == 'parameter':
            return s.shaft_speed_rpm, True
        sample = self.speeds.nearest(stamp_ns)
        if sample is None:
            return 0.0, False
        fresh = abs(stamp_ns - sample.stamp_ns) * 1e-9 <= s.speed_timeout
        return abs(sample.omega) / RPM_TO_RAD_S, fresh

    def update(self, stamp_ns: int, result: Optional[SolveResult]) -> Optional[LifeResult]:
        """Rate one state (``None`` for a wrench without a result) and accumulate its damage."""
        rpm, fresh = self.speed_at(stamp_ns)
        life = None
        valid = result is not None and result.converged and fresh
        self.note = '' if valid else ('speed stale or absent' if not fresh else
                                      'no converged result')
        if result is not None and result.converged:
            try:
                life = self.life.evaluate(result, rpm)
            except InputError as err:
                valid, self.note = False, f'life not computed: {err}'
        rate = life.damage_rate_per_h / 3600.0 if life is not None else 0.0
        revolutions = self.state.revolutions
        try:
            self.state.add(stamp_ns, rate if valid else 0.0, rpm * RPM_TO_RAD_S,
                           valid and life is not None,
                           life.p_max_pa if life else 0.0, life.S0 if life else math.inf,
                           bool(life and life.p_max_pa > self.model.config.fatigue_threshold_pa))
        except InputError as err:
            self.note = str(err)
        if life is not None:
            self.last = life
            self.window_s0 = min(self.window_s0, life.S0)
            self.window_p_max = max(self.window_p_max, life.p_max_pa)
            turned = self.state.revolutions - revolutions
            if turned > 0.0:
                bin_mpa = int(life.p_max_pa / 1e8) * 100
                self.by_pressure[bin_mpa] = self.by_pressure.get(bin_mpa, 0.0) + turned
                decade = 99 if math.isinf(life.L10r_Mrev) else math.floor(
                    math.log10(life.L10r_Mrev))
                self.by_decade[decade] = self.by_decade.get(decade, 0.0) + turned
        return life

    def histograms(self):
        """Return rows (kind, lower bound, upper bound, revolutions) of both histograms."""
        rows = [('p_max_MPa', b, b + 100, r) for b, r in sorted(self.by_pressure.items())]
        rows += [('L10r_Mrev', 10.0 ** d if d != 99 else math.inf,
                  10.0 ** (d + 1) if d != 99 else math.inf, r)
                 for d, r in sorted(self.by_decade.items())]
        return rows

    def values(self) -> Dict[str, float]:
        """Return the cumulative numbers of the life status (inf where a life is infinite)."""
        st, last = self.state, self.last
        l10r = last.L10r_Mrev if last else math.inf
        rpm = last.speed_rpm if last else 0.0
        remaining = (1.0 - st.damage) * l10r
        hours_now = math.inf if rpm == 0.0 else remaining * 1e6 / (60.0 * rpm)
        per_hour = st.damage / (st.monitored_s / 3600.0) if st.monitored_s > 0.0 else 0.0
        return {
            'damage': st.damage, 'revolutions': st.revolutions,
            'damage_rate_per_h': last.damage_rate_per_h if last else 0.0,
            'L10r_Mrev': l10r, 'L10r_no_edge_Mrev': last.L10r_no_edge_Mrev if last else math.inf,
            'L10rh_h': last.L10rh_h if last else math.inf,
            'S0': last.S0 if last else math.inf, 'p_max_pa': last.p_max_pa if last else 0.0,
            'equivalent_L10r_Mrev': st.equivalent_L10r_Mrev,
            'remaining_at_current_h': hours_now,
            'remaining_at_history_h': math.inf if per_hour == 0.0 else (
                1.0 - st.damage) / per_hour,
            'monitored_s': st.monitored_s, 'unmonitored_s': st.unmonitored_s,
            'held_s': st.held_s, 'time_above_fatigue_s': st.time_above_fatigue_s,
            'speed_rpm': rpm}

    def status(self, name: str, hardware_id: str) -> Status:
        """Return the life status: keys with units in their names, levels of docs/life.md."""
        s, v, last, st = self.settings, self.values(), self.last, self.state
        ratings = self.life.ratings
        kv = [('standard', STANDARD)] + [
            (key, _text(v[key])) for key in (
                'L10r_Mrev', 'L10r_no_edge_Mrev', 'L10rh_h', 'damage_rate_per_h', 'damage',
                'revolutions', 'equivalent_L10r_Mrev', 'remaining_at_current_h',
                'remaining_at_history_h', 'monitored_s', 'unmonitored_s', 'held_s',
                'time_above_fatigue_s', 'speed_rpm')] + [
            ('damage_pct', _text(100.0 * st.damage)),
            ('Pref_N', _text(last.P_ref_N if last else 0.0)),
            ('S0_min_window', _text(self.window_s0)),
            ('p_max_window_MPa', _text(self.window_p_max / 1e6)),
            ('S0_min', _text(st.S0_min)), ('S0_min_stamp_ns', str(st.S0_min_stamp_ns)),
            ('p_max_max_MPa', _text(st.p_max_max_pa / 1e6)),
            ('p_max_max_stamp_ns', str(st.p_max_max_stamp_ns)),
            ('speed_source', s.speed_source),
            ('eq60_valid', str(bool(last and last.eq60_valid))),
            ('Cr_N', _text(ratings.C_r)), ('Cr_source', ratings.C_r_source)]
        self.window_s0, self.window_p_max = math.inf, 0.0
        total = st.monitored_s + st.unmonitored_s
        unmonitored = st.unmonitored_s / total if total > 0.0 else 0.0
        level, why = OK, f'damage {st.damage:.3g} of L10, L10r {_text(v["L10r_Mrev"])} Mrev'
        checks = [
            (last is not None and last.S0 < 1.0, ERROR, f'S0 {last.S0 if last else 0:.2f} < 1'),
            (last is not None and last.S0 < s.s0_warn, WARN,
             f'S0 {last.S0 if last else 0:.2f} < s0_warn {s.s0_warn:g}'),
            (last is not None and last.p_max_pa > self.model.config.fatigue_threshold_pa, WARN,
             f'p_max {(last.p_max_pa if last else 0) / 1e6:.0f} MPa above the fatigue '
             f'threshold {self.model.config.fatigue_threshold_pa / 1e6:.0f} MPa'),
            (last is not None and not last.eq60_valid, WARN, 'eq. (60) outside its validity'),
            (self.note.startswith('speed'), WARN, self.note),
            (unmonitored > UNMONITORED_WARN, WARN,
             f'{100 * unmonitored:.0f} % of the time unmonitored'),
            (st.damage > s.damage_warn, WARN, f'damage {st.damage:.3g} > damage_warn '
                                              f'{s.damage_warn:g}')]
        for bad, lvl, text in checks:
            if bad and lvl > level:
                level, why = lvl, text
            elif bad and lvl == level == WARN:
                why += f'; {text}'
        return Status(level, f'{name}: life', why, hardware_id, kv)


def _text(value: float) -> str:
    return 'inf' if isinstance(value, float) and math.isinf(value) else f'{value:.6g}'


def life_summary_files(output: Path):
    """Where the final life summary of a replay goes: beside the output bag."""
    return [output.with_name(output.name + '_life.json'),
            output.with_name(output.name + '_life_histogram.csv')]


def write_life_summary(paths, life, run: Optional[dict] = None) -> None:
    """
    Write the cumulative life block and the revolutions histograms, atomically.

    ``run`` (the replay's input, turbine, counts and extremes) goes in as the ``replay``
    block, which ``tdirb summary`` reads.
    """
    values = {k: (None if isinstance(v, float) and math.isinf(v) else v)
              for k, v in life.values().items()}
    histogram = [{'by': kind, 'from': lo, 'to': hi, 'revolutions': rev}
                 for kind, lo, hi, rev in life.histograms()]
    with atomic_path(paths[0]) as tmp:
        tmp.write_text(json.dumps({'standard': 'ISO/TS 16281:2008',
                                   'C_r_N': life.life.ratings.C_r,
                                   'C_r_source': life.life.ratings.C_r_source,
                                   'cumulative': values, 'histogram': [
                                       {k: (None if isinstance(v, float) and math.isinf(v)
                                            else v) for k, v in row.items()}
                                       for row in histogram],
                                   **({'replay': run} if run is not None else {})}, indent=1))
    with atomic_path(paths[1]) as tmp, open(tmp, 'w', newline='') as out:
        writer = csv.DictWriter(out, ('by', 'from', 'to', 'revolutions'))
        writer.writeheader()
        writer.writerows(histogram)
