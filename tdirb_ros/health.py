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
What the diagnostics say: one status per row and one for the solver, with their levels.

Plain data (no ROS): the node and the replay turn these into diagnostic_msgs through
:mod:`tdirb_ros.outputs`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import List, Optional, Sequence, Tuple

from .core import SolveResult
from .messages import WrenchSample

OK, WARN, ERROR, STALE = 0, 1, 2, 3          # diagnostic_msgs/DiagnosticStatus levels
# The model's rotations are first order: at 4 mrad the dropped second-order term moves the
# paper's case (b) peaks by 2.5-3 %; beyond 5 mrad a result is an extrapolation (WARN).
TILT_VALIDITY_RAD = 5e-3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


@dataclass
class Status:
    """One diagnostic status as plain data (level, name, message, hardware id, key/values)."""

    level: int
    name: str
    message: str
    hardware_id: str
    values: List[Tuple[str, str]] = field(default_factory=list)


# Values whose window extreme (largest) the aggregated /diagnostics report beside the worst status.
WINDOW_EXTREMES = ('Max contact load (N)', 'Max contact pressure (MPa)', 'Non-contact arc (rad)',
                   'Max flange load (N)', 'Solve time (ms)', 'Residual')


class DiagnosticsWindow:
    """
    The statuses of a window of wrenches, reduced to what /diagnostics publishes at ~1 Hz.

    Per status name: the worst status of the window (the latest of the worst level), with the
    window's largest values of :data:`WINDOW_EXTREMES` and its wrench count added.
    """

    def __init__(self):
        self.clear()

    def clear(self) -> None:
        """Start a new window."""
        self.worst: dict = {}
        self.extremes: dict = {}
        self.wrenches = 0
        self.last_stamp_ns: Optional[int] = None

    def add(self, statuses: Sequence[Status], stamp_ns: int) -> None:
        """Add the statuses of one wrench."""
        self.wrenches += 1
        self.last_stamp_ns = stamp_ns
        for s in statuses:
            if s.name not in self.worst or s.level >= self.worst[s.name].level:
                self.worst[s.name] = s
            extremes = self.extremes.setdefault(s.name, {})
            for key, value in s.values:
                if key in WINDOW_EXTREMES:
                    try:
                        number = float(value)
                    except ValueError:
                        continue
                    extremes[key] = max(extremes.get(key, number), number)

    def flush(self) -> List[Status]:
        """Return the window's statuses and start a new window (empty if nothing came)."""
        out = []
        for name, s in self.worst.items():
            values = list(s.values) + [('Window wrenches', str(self.wrenches))] + [
                (f'Window max {key}', f'{value:g}')
                for key, value in self.extremes.get(name, {}).items()]
            out.append(Status(s.level, s.name, s.message, s.hardware_id, values))
        self.clear()
        return out


class LevelHold:
    """
    Hold WARN and ERROR: a status falls to a lower level only once that held ``hold_s``.

    Time is the wrench stamp (the same offline as live). A held status keeps its level and
    its message, saying since when the lower level has been seen. STALE is never held.
    """

    def __init__(self):
        self._held: dict = {}            # status name -> (held Status, stamp the lower began)

    def apply(self, statuses: List[Status], stamp_ns: int, hold_s: float) -> List[Status]:
        """Return ``statuses`` with the hold applied (and remember them)."""
        out = []
        for status in statuses:
            held, lower_since = self._held.get(status.name, (None, None))
            if held is None or status.level >= held.level or status.level == STALE \
                    or hold_s <= 0.0:
                self._held[status.name] = (status, None) if status.level in (WARN, ERROR) \
                    else (None, None)
                out.append(status)
                continue
            lower_since = stamp_ns if lower_since is None else lower_since
            if (stamp_ns - lower_since) * 1e-9 >= hold_s:
                self._held[status.name] = (None, None) if status.level == OK \
                    else (status, None)
                out.append(status)
                continue
            self._held[status.name] = (held, lower_since)
            out.append(Status(held.level, status.name, f'{held.message} (held for '
                              f'level_hold_s {hold_s:g} s; now {LEVEL_NAMES[status.level]}: '
                              f'{status.message})', status.hardware_id, status.values))
        return out


def row_statuses(result: SolveResult, settings, life=None) -> List[Status]:
    """One status per row: peak load and where, pressure, load zone, rib, life (levels)."""
    out = []
    for row in result.rows:
        arc_deg = math.degrees(row.non_contact_arc)
        p = row.max_pressure
        values = [
            ('Max contact load (N)', f'{row.max_load:.0f}'),
            ('Max contact load azimuth (rad)', f'{row.max_load_azimuth:.4f}'),
            ('Max contact pressure (MPa)', f'{p / 1e6:.0f}'),
            ('Loaded rollers', str(row.loaded_rollers)),
            ('Non-contact rollers', ' '.join(str(j) for j in row.non_contact_rollers)),
            ('Non-contact arc (rad)', f'{row.non_contact_arc:.4f}'),
            ('Max flange load (N)', f'{row.max_flange_load:.0f}'),
        ]
        if life is not None:
            values += _row_life_values(life.rows[row.row - 1], life.speed_rpm)
        name = f'{settings.name}: row {row.row}'
        if not result.converged:
            level, msg = ERROR, 'solver did not converge; values are not an equilibrium'
        elif p > settings.pressure_error_pa:
            level, msg = ERROR, (f'contact pressure {p / 1e6:.0f} MPa above '
                                 f'{settings.pressure_error_pa / 1e6:.0f} MPa')
        elif p > settings.pressure_warn_pa:
            level, msg = WARN, (f'contact pressure {p / 1e6:.0f} MPa above '
                                f'{settings.pressure_warn_pa / 1e6:.0f} MPa')
        elif arc_deg > settings.non_contact_warn_deg:
            level, msg = WARN, (f'non-contact arc {arc_deg:.0f} deg above '
                                f'{settings.non_contact_warn_deg:.0f} deg')
        else:
            level, msg = OK, (f'max load {row.max_load / 1e3:.1f} kN at '
                              f'{math.degrees(row.max_load_azimuth):.0f} deg')
        out.append(Status(level, name, msg, settings.hardware_id, values))
    return out


def _row_life_values(row, speed_rpm):
    s0 = min(row.inner.S0, row.outer.S0)
    rate = 0.0 if math.isinf(row.L10r_Mrev) else 60.0 * speed_rpm / (1e6 * row.L10r_Mrev)
    return [('p_max inner (MPa)', f'{row.inner.p_max_pa / 1e6:.0f}'),
            ('p_max outer (MPa)', f'{row.outer.p_max_pa / 1e6:.0f}'),
            ('S0', 'inf' if math.isinf(s0) else f'{s0:.3g}'),
            ('L10r (Mrev)', 'inf' if math.isinf(row.L10r_Mrev) else f'{row.L10r_Mrev:.4g}'),
            ('Damage rate (1/h)', f'{rate:.4g}')]


def solver_status(result: SolveResult, wrench: WrenchSample, source: str,
                  age: Optional[float], counts: Sequence[Tuple[str, str]], settings) -> Status:
    """Return the solver's status for one solve: convergence, tilt source, moments, counts."""
    s = settings
    values = [
        ('Converged', str(result.converged)), ('Status', str(result.status)),
        ('Iterations', str(result.iterations)),
        ('Solve time (ms)', f'{result.solve_time * 1e3:.2f}'),
        ('Residual', f'{result.residual:.2e}'), ('Tilt source', source),
        ('Misalignment age (s)', 'none' if age is None else f'{age:.3f}'),
        ('Tilt x (rad)', f'{result.displacement[3]:.6g}'),
        ('Tilt y (rad)', f'{result.displacement[4]:.6g}'),
        ('Moment Mx, model (N m)', f'{result.load[3]:.1f}'),
        ('Moment My, model (N m)', f'{result.load[4]:.1f}'),
        ('Moment Mx, measured (N m)', f'{wrench.loads[3]:.1f}'),
        ('Moment My, measured (N m)', f'{wrench.loads[4]:.1f}'),
        ('Drive torque Mz, not modelled (N m)', f'{wrench.torque_z:.1f}'),
    ] + list(counts)
    name = f'{s.name}: solver'
    tilt = math.hypot(*result.displacement[3:])
    if not result.converged:
        return Status(ERROR, name, f'no convergence ({result.status}, {result.iterations} '
                      'iterations)', s.hardware_id, values)
    if tilt > TILT_VALIDITY_RAD:
        return Status(WARN, name, f'tilt {tilt * 1e3:.1f} mrad beyond the validity of the '
                      f"model's first-order kinematics ({TILT_VALIDITY_RAD * 1e3:g} mrad): "
                      'loads are an extrapolation', s.hardware_id, values)
    if s.tilt_source == 'auto' and age is not None and age > s.misalignment_timeout:
        return Status(WARN, name, f'misalignment stale ({age:.2f} s > '
                      f'{s.misalignment_timeout:g} s): tilts free', s.hardware_id, values)
    if s.tilt_source == 'auto' and age is None:
        return Status(WARN, name, 'no misalignment received: tilts free', s.hardware_id,
                      values)
    return Status(OK, name, f'converged in {result.iterations} iterations', s.hardware_id,
                  values)


def input_error_statuses(reason: str, counts: Sequence[Tuple[str, str]],
                         settings, rows: int) -> List[Status]:
    """
    Return ERROR statuses for a wrench that could not be solved at all: every row and solver.

    The rows say "no result" too, so that an aggregator does not keep showing their last OK.
    """
    s = settings
    text = f'input rejected: {reason}'
    return [Status(ERROR, f'{s.name}: row {k}', f'no result ({text})', s.hardware_id)
            for k in range(1, rows + 1)] + [Status(ERROR, f'{s.name}: solver', text,
                                                   s.hardware_id, list(counts))]


def stale_statuses(text: str, counts: Sequence[Tuple[str, str]], settings,
                   rows: int) -> List[Status]:
    """Return STALE for every row and the solver (no recent input), saying why."""
    s = settings
    statuses = [Status(STALE, f'{s.name}: row {k}', text, s.hardware_id)
                for k in range(1, rows + 1)]
    statuses.append(Status(STALE, f'{s.name}: solver', text, s.hardware_id, list(counts)))
    return statuses
