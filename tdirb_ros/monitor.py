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
The per-stream state shared by the live node and the bag replay (no ROS imports).

:class:`MonitorCore` turns one (wrench, misalignment) pair into one :class:`Outcome`: either a
solve result with its diagnostics, or an ERROR diagnostic saying why not. It keeps the warm
start and the counts. Both the node and ``tdirb replay`` call exactly this, so a bag replayed
offline and the same messages seen live give the same outputs.
"""

from __future__ import annotations

from typing import Callable, List, Optional, Union

from .core import BearingModel, InputError, LoadCase, SolveResult, SolverOptions, SolveState
from .damage import StreamLife
from .health import input_error_statuses, LevelHold, row_statuses, solver_status, Status
from .messages import MisalignmentSample, WrenchSample
from .settings import MonitorSettings


class Outcome:
    """
    What one wrench produced: a result (or None) and the diagnostics for it.

    ``statuses`` may be given as a function: they are then formatted on first use, so that
    the node can publish the roller arrays before it spends time on the text.
    """

    def __init__(self, wrench: WrenchSample, result: Optional[SolveResult],
                 statuses: Union[List[Status], Callable[[], List[Status]]], tilt_source: str,
                 misalignment_age: Optional[float], life=None, damage: float = 0.0):
        self.wrench = wrench
        self.result = result
        self.life = life                  # the state's LifeResult (None: not rated)
        self.damage = damage              # the stream's cumulative damage after it
        self._statuses = statuses
        self.tilt_source = tilt_source
        self.misalignment_age = misalignment_age

    @property
    def statuses(self) -> List[Status]:
        """Return the row and solver statuses of this wrench."""
        if callable(self._statuses):
            self._statuses = self._statuses()
        return self._statuses


class MonitorCore:
    """
    The model, the warm start and the counts of one stream.

    ``received`` counts the wrenches that reached the stream, ``dropped`` those skipped
    without a solve (the live node after falling behind); ``solved`` and ``failed`` the others.
    """

    def __init__(self, model: BearingModel, settings: MonitorSettings, damage_state=None):
        self.model = model
        self.settings = settings
        self.life = StreamLife(model, settings, damage_state)
        self.state: Optional[SolveState] = None
        self.received = 0
        self.dropped = 0
        self.solved = 0
        self.failed = 0
        self.hold = LevelHold()

    def counts(self):
        """Return the counts as diagnostic key/values."""
        return [('Solved', str(self.solved)), ('Failed', str(self.failed)),
                ('Dropped', str(self.dropped)), ('Received', str(self.received))]

    def process(self, wrench: WrenchSample,
                misalignment: Optional[MisalignmentSample]) -> Outcome:
        """Solve one wrench (warm-started); never raises for bad input."""
        s = self.settings
        age = None if misalignment is None else (wrench.stamp_ns - misalignment.stamp_ns) * 1e-9
        # Fresh: not older than misalignment_timeout, not ahead by more than sync_tolerance.
        paired = misalignment is not None \
            and -s.sync_tolerance <= age <= s.misalignment_timeout
        try:
            if wrench.error:
                raise InputError(wrench.error)
            if s.frame_id and wrench.frame_id != s.frame_id:
                raise InputError(f'wrench frame_id {wrench.frame_id!r}, expected '
                                 f'{s.frame_id!r}')
            if s.tilt_source == 'misalignment' and not paired:
                raise InputError('no misalignment sample within misalignment_timeout '
                                 f'({s.misalignment_timeout:g} s) and tilt_source=misalignment')
            use_tilts = paired and s.tilt_source != 'wrench'
            if use_tilts and misalignment.error:
                raise InputError(misalignment.error)
            if use_tilts and s.frame_id and misalignment.frame_id != s.frame_id:
                raise InputError(f'misalignment frame_id {misalignment.frame_id!r}, expected '
                                 f'{s.frame_id!r}')
            tilts = (misalignment.tilt_x, misalignment.tilt_y) if use_tilts else (None, None)
            case = LoadCase(wrench.loads, (None, None, None) + tilts)
            # Refuses, before any work, a case the bearing type cannot take (InputError).
            result = self.model.solve(case, start=self.state, options=SolverOptions.budgeted(
                s.max_iterations, s.max_solve_time, s.max_solve_evaluations))
        except InputError as err:
            self.failed += 1
            self.state = None
            self.life.update(wrench.stamp_ns, None)
            return Outcome(wrench, None, self.hold.apply(input_error_statuses(
                str(err), self.counts(), s, self.model.geometry.n_rows), wrench.stamp_ns,
                s.level_hold_s), 'none', age, damage=self.life.state.damage)
        source = 'misalignment' if use_tilts else 'wrench'
        if result.converged:
            self.solved += 1
            self.state = result.state
        else:
            self.failed += 1
            self.state = None                  # reset the warm start after a failure
        counts = self.counts()                     # as of this solve, whenever formatted
        life = self.life.update(wrench.stamp_ns, result)
        return Outcome(wrench, result, lambda: self.hold.apply(row_statuses(result, s, life) + [
            solver_status(result, wrench, source, age, counts, s)], wrench.stamp_ns,
            s.level_hold_s), source, age, life, self.life.state.damage)
