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
Monitoring logic shared by the live node and the bag replay (no ROS imports).

* :class:`MonitorSettings` - tilt policy, pairing tolerances and health thresholds (SI).
* :class:`Pairer` - pairs each wrench with the misalignment sample nearest in header stamp.
* :func:`solve_wrench` - one wrench (+ optional misalignment) -> one :class:`Outcome`:
  either a solve result with its diagnostics, or an ERROR diagnostic saying why not.
* :func:`roller_arrays` - the row x roller output arrays and their layout.

Both the node and ``tdirb replay`` call exactly these, so a bag replayed offline and the same
messages seen live give the same outputs.
"""

from __future__ import annotations

import bisect
from collections import deque
from dataclasses import dataclass, field, fields
import math
from typing import Callable, Deque, List, Optional, Tuple, Union

from .core import BearingModel, InputError, LoadCase, SolveResult, SolverOptions, SolveState
from .messages import MisalignmentSample, WrenchSample

OK, WARN, ERROR, STALE = 0, 1, 2, 3          # diagnostic_msgs/DiagnosticStatus levels
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}
TILT_SOURCES = ('auto', 'misalignment', 'wrench')
# Output topics (relative names; the node and the replay put them under a namespace).
ARRAY_TOPICS = ('roller_loads/inner', 'roller_loads/outer', 'roller_loads/flange',
                'contact_pressure')
DIAGNOSTICS_TOPIC = '/diagnostics'


@dataclass(frozen=True)
class MonitorSettings:
    """
    Pairing, tilt policy and health thresholds, SI units (seconds, Pa, degrees for arcs).

    Each field's metadata gives its range; sources of the defaults are in the comments.
    """

    # auto: a misalignment paired within sync_tolerance prescribes the tilts, else tilts free;
    # misalignment: always prescribe (ERROR without a fresh sample); wrench: tilts always free.
    tilt_source: str = field(default='auto', metadata={'choices': TILT_SOURCES})
    # Half a 20 Hz sample period: a sensor pair sampled together is always matched.
    sync_tolerance: float = field(default=0.025, metadata={'range': (0.0, 10.0)})
    # A misalignment older than this (relative to the wrench stamp) is stale: WARN.
    misalignment_timeout: float = field(default=0.5, metadata={'range': (0.0, 3600.0)})
    # Longest a wrench waits for a later misalignment sample before it is solved anyway [s].
    max_pairing_wait: float = field(default=0.1, metadata={'range': (0.0, 10.0)})
    # Our choice (no standard fixes it): a non-contact arc above half the bearing means the
    # load zone has collapsed to one side (case (a) at 350 kN shows 153 / 207 deg).
    non_contact_warn_deg: float = field(default=225.0, metadata={'range': (0.0, 360.0)})
    # Our choice, not from a standard: ~35 % above the 1.1 GPa peak of the paper's case (a)
    # and in the range commonly used as a fatigue design limit for roller bearings; set your
    # supplier's limit.
    pressure_warn_pa: float = field(default=1.5e9, metadata={'range': (0.0, 1e11)})
    # ISO 76: the static load rating of roller bearings corresponds to 4000 MPa at the centre
    # of the most heavily loaded contact.
    pressure_error_pa: float = field(default=4.0e9, metadata={'range': (0.0, 1e11)})
    # Solver bounds for one message.
    max_solve_time: float = field(default=0.05, metadata={'range': (0.001, 60.0)})
    max_iterations: int = field(default=60, metadata={'range': (1, 1000)})
    # Expected header.frame_id of the inputs ('' accepts any frame).
    frame_id: str = field(default='', metadata={'text': True})
    hardware_id: str = field(default='tdirb', metadata={'text': True})
    name: str = field(default='bearing_monitor', metadata={'text': True})

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if 'choices' in f.metadata and value not in f.metadata['choices']:
                raise ValueError(f'{f.name} = {value!r} is not one of '
                                 f'{", ".join(f.metadata["choices"])}')
            if 'range' in f.metadata:
                lo, hi = f.metadata['range']
                if isinstance(value, bool) or not isinstance(value, (int, float)) \
                        or not math.isfinite(value) or not lo <= value <= hi:
                    raise ValueError(f'{f.name} = {value!r} is out of range [{lo:g}, {hi:g}]')
            if f.metadata.get('text') and not isinstance(value, str):
                raise ValueError(f'{f.name} must be a string, not {value!r}')
        if self.pressure_warn_pa > self.pressure_error_pa:
            raise ValueError(f'pressure_warn_pa ({self.pressure_warn_pa:g}) must not exceed '
                             f'pressure_error_pa ({self.pressure_error_pa:g})')


@dataclass
class Status:
    """One diagnostic status as plain data (level, name, message, hardware id, key/values)."""

    level: int
    name: str
    message: str
    hardware_id: str
    values: List[Tuple[str, str]] = field(default_factory=list)


class Outcome:
    """
    What one wrench produced: a result (or None) and the diagnostics for it.

    ``statuses`` may be given as a function: they are then formatted on first use, so that
    the node can publish the roller arrays before it spends time on the text.
    """

    def __init__(self, wrench: WrenchSample, result: Optional[SolveResult],
                 statuses: Union[List[Status], Callable[[], List[Status]]], tilt_source: str,
                 misalignment_age: Optional[float]):
        self.wrench = wrench
        self.result = result
        self._statuses = statuses
        self.tilt_source = tilt_source
        self.misalignment_age = misalignment_age

    @property
    def statuses(self) -> List[Status]:
        if callable(self._statuses):
            self._statuses = self._statuses()
        return self._statuses


class Pairer:
    """
    Pair wrenches with the misalignment sample nearest in header stamp (not arrival order).

    A wrench is decided as soon as a misalignment within ``sync_tolerance`` of its stamp has
    arrived (the nearest of those received is used), or one stamped later than
    ``stamp + sync_tolerance`` (nothing nearer can come), or when ``max_pairing_wait`` of clock
    time has passed since it arrived, or at :meth:`flush`; with no misalignment received at all
    (once one wrench has waited ``max_pairing_wait`` in vain) or with ``tilt_source=wrench`` at
    once. So pairing adds no latency when the tilt sensor leads
    the wrench, and at most its lag (bounded by ``max_pairing_wait``) when it trails. Memory is
    bounded: ``max_pending`` wrenches (older ones are dropped and counted) and the misalignment
    samples of the last few seconds.
    """

    def __init__(self, settings: MonitorSettings, max_pending: int = 64,
                 max_samples: int = 4096):
        self.settings = settings
        self.samples: Deque[MisalignmentSample] = deque(maxlen=max_samples)
        self.pending: Deque[Tuple[WrenchSample, float]] = deque()
        self.max_pending = max_pending
        self.dropped = 0
        self.absent = False          # set once a wrench waited in vain for any misalignment

    def add_misalignment(self, sample: MisalignmentSample) -> None:
        """Store a misalignment sample (kept in stamp order)."""
        self.absent = False
        if self.samples and sample.stamp_ns < self.samples[-1].stamp_ns:
            ordered = sorted([*self.samples, sample], key=lambda s: s.stamp_ns)
            self.samples = deque(ordered, maxlen=self.samples.maxlen)
        else:
            self.samples.append(sample)

    def add_wrench(self, wrench: WrenchSample, now: float) -> None:
        """Queue a wrench; ``now`` is the clock (s) used for ``max_pairing_wait``."""
        self.pending.append((wrench, now))
        while len(self.pending) > self.max_pending:
            self.pending.popleft()
            self.dropped += 1

    def ready(self, now: float, flush: bool = False):
        """Yield (wrench, misalignment or None) for every wrench that can be decided now."""
        tol_ns = int(self.settings.sync_tolerance * 1e9)
        while self.pending:
            wrench, arrived = self.pending[0]
            nearest = self.nearest(wrench.stamp_ns)
            waited = now - arrived >= self.settings.max_pairing_wait
            settled = (self.settings.tilt_source == 'wrench' or waited or flush
                       or (nearest is None and self.absent)
                       or (nearest is not None
                           and (abs(nearest.stamp_ns - wrench.stamp_ns) <= tol_ns
                                or self.samples[-1].stamp_ns > wrench.stamp_ns + tol_ns)))
            if not settled:
                return
            if nearest is None and waited:
                self.absent = True       # no tilt sensor: later wrenches need not wait
            self.pending.popleft()
            yield wrench, nearest
            self._forget_before(wrench.stamp_ns - 2 * max(tol_ns, int(
                self.settings.misalignment_timeout * 1e9)))

    def nearest(self, stamp_ns: int) -> Optional[MisalignmentSample]:
        """Return the sample nearest in stamp to ``stamp_ns`` (None if there is none)."""
        if not self.samples:
            return None
        # The samples are in stamp order: only the two around stamp_ns can be nearest (the
        # earlier wins a tie). A scan over all kept samples cost ~60 us per wrench at 200 Hz.
        i = bisect.bisect_left(self.samples, stamp_ns, key=_stamp)
        around = [self.samples[j] for j in (i - 1, i) if 0 <= j < len(self.samples)]
        return min(around, key=lambda s: abs(s.stamp_ns - stamp_ns))

    def _forget_before(self, stamp_ns: int) -> None:
        # Keep at least one sample so that staleness can still be reported.
        while len(self.samples) > 1 and self.samples[1].stamp_ns < stamp_ns:
            self.samples.popleft()


def _stamp(sample: MisalignmentSample) -> int:
    return sample.stamp_ns


class MonitorCore:
    """
    The per-stream state shared by node and replay: the model, warm start and counters.

    :meth:`process` turns one (wrench, misalignment) pair into one :class:`Outcome`.
    """

    def __init__(self, model: BearingModel, settings: MonitorSettings):
        self.model = model
        self.settings = settings
        self.state: Optional[SolveState] = None
        self.solved = 0
        self.failed = 0

    def process(self, wrench: WrenchSample,
                misalignment: Optional[MisalignmentSample]) -> Outcome:
        """Solve one wrench (warm-started); never raises for bad input."""
        s = self.settings
        name = s.name
        age = None if misalignment is None else (wrench.stamp_ns - misalignment.stamp_ns) * 1e-9
        paired = misalignment is not None and abs(age) <= s.sync_tolerance
        try:
            if wrench.error:
                raise InputError(wrench.error)
            if s.frame_id and wrench.frame_id != s.frame_id:
                raise InputError(f'wrench frame_id {wrench.frame_id!r}, expected '
                                 f'{s.frame_id!r}')
            if s.tilt_source == 'misalignment' and not paired:
                raise InputError('no misalignment sample within sync_tolerance '
                                 f'({s.sync_tolerance:g} s) and tilt_source=misalignment')
            use_tilts = paired and s.tilt_source != 'wrench'
            if use_tilts and misalignment.error:
                raise InputError(misalignment.error)
            tilts = (misalignment.tilt_x, misalignment.tilt_y) if use_tilts else (None, None)
            case = LoadCase(wrench.loads, (None, None, None) + tilts)
        except InputError as err:
            self.failed += 1
            self.state = None
            return Outcome(wrench, None, [Status(ERROR, f'{name}: solver', f'input rejected: '
                                                 f'{err}', s.hardware_id, self._counts())],
                           'none', age)
        result = self.model.solve(case, start=self.state, options=SolverOptions(
            max_iterations=s.max_iterations, max_time_s=s.max_solve_time))
        source = 'misalignment' if use_tilts else 'wrench'
        if result.converged:
            self.solved += 1
            self.state = result.state
        else:
            self.failed += 1
            self.state = None                  # reset the warm start after a failure
        counts = self._counts()                    # as of this solve, whenever formatted
        return Outcome(wrench, result, lambda: row_statuses(result, s) + [
            self._solver_status(result, wrench, source, age, counts)], source, age)

    def _counts(self):
        return [('Solved', str(self.solved)), ('Failed', str(self.failed))]

    def _solver_status(self, result: SolveResult, wrench: WrenchSample, source: str,
                       age: Optional[float], counts) -> Status:
        s = self.settings
        values = [
            ('Converged', str(result.converged)), ('Status', result.status),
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
        ] + counts
        if not result.converged:
            return Status(ERROR, f'{s.name}: solver', f'no convergence ({result.status}, '
                          f'{result.iterations} iterations)', s.hardware_id, values)
        if s.tilt_source == 'auto' and age is not None and age > s.misalignment_timeout:
            return Status(WARN, f'{s.name}: solver', f'misalignment stale ({age:.2f} s > '
                          f'{s.misalignment_timeout:g} s): tilts free', s.hardware_id, values)
        if s.tilt_source == 'auto' and age is None:
            return Status(WARN, f'{s.name}: solver', 'no misalignment received: tilts free',
                          s.hardware_id, values)
        return Status(OK, f'{s.name}: solver', f'converged in {result.iterations} iterations',
                      s.hardware_id, values)


def row_statuses(result: SolveResult, settings: MonitorSettings) -> List[Status]:
    """One status per row: peak load and where, pressure, load zone, flange (with levels)."""
    out = []
    for row in result.rows:
        arc_deg = math.degrees(row.non_contact_arc)
        p = row.max_pressure
        values = [
            ('Max contact load (N)', f'{row.max_load:.0f}'),
            ('Max contact load azimuth (deg)', f'{math.degrees(row.max_load_azimuth):.1f}'),
            ('Max contact pressure (MPa)', f'{p / 1e6:.0f}'),
            ('Loaded rollers', str(row.loaded_rollers)),
            ('Non-contact rollers', ' '.join(str(j) for j in row.non_contact_rollers)),
            ('Non-contact arc (deg)', f'{arc_deg:.1f}'),
            ('Max flange load (N)', f'{row.max_flange_load:.0f}'),
        ]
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


def roller_arrays(result: SolveResult):
    """
    Return the row x roller arrays of the outputs, each (2, Z) float64, in SI.

    Returns a dict topic -> array for ``roller_loads/inner``, ``/outer``, ``/flange`` [N] and
    ``contact_pressure`` [Pa], and the layout [(label, size, stride)] of all of them
    (row-major: element [row, j] is at index row * Z + j).
    """
    z = result.inner.shape[1]
    arrays = dict(zip(ARRAY_TOPICS, (result.inner, result.outer, result.flange,
                                     result.max_pressure)))
    return arrays, [('row', 2, 2 * z), ('roller', z, z)]
