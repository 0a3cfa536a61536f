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
What one solve tries: its bounds, the log of its attempts, and the stepping continuation.

:class:`Bounds` is what a solve may still spend (time and work); :class:`AttemptLog` keeps the
work of every strategy of a solve and the attempts that ended at its case, so that the best of
them is returned; :func:`in_steps` carries a solution to another problem (a wider play, a
lower load, released tilts) in adaptive steps.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Optional

import numpy as np

from .loadcase import SolverOptions
from .results import SolveStatus


class Bounds:
    """
    What one solve may still spend: wall-clock time and work, from ``SolverOptions``.

    The work is the model's own count of whole-bearing evaluations (``evaluations()``), so a
    work bound ends a solve at the same point on every machine.
    """

    def __init__(self, opts: SolverOptions, evaluations: Callable[[], float]):
        self.max_time_s, self.max_evaluations = opts.max_time_s, opts.max_evaluations
        self._evaluations = evaluations
        self._e0 = evaluations()
        self._t0 = time.perf_counter()

    def elapsed(self) -> float:
        """Return the seconds since the solve began."""
        return time.perf_counter() - self._t0

    def spent(self) -> float:
        """Return the whole-bearing evaluations since the solve began."""
        return self._evaluations() - self._e0

    def ended(self) -> Optional[SolveStatus]:
        """Return TIME_LIMIT or EVALUATION_LIMIT once a bound is used up, else None."""
        if self.max_time_s is not None and self.elapsed() > self.max_time_s:
            return SolveStatus.TIME_LIMIT
        if self.max_evaluations is not None and self.spent() > self.max_evaluations:
            return SolveStatus.EVALUATION_LIMIT
        return None

    def left(self, opts: SolverOptions) -> Optional[SolverOptions]:
        """Return ``opts`` bounded by the time and work that remain (None: nothing remains)."""
        if self.ended():
            return None
        return dataclasses.replace(
            opts,
            max_time_s=None if self.max_time_s is None else self.max_time_s - self.elapsed(),
            max_evaluations=None if self.max_evaluations is None
            else self.max_evaluations - self.spent())


def in_steps(out, total, min_step, attempt, log, bounds, first=1.0, secant=False):
    """
    Carry the solution ``out`` from 0 to ``total`` in adaptive steps (a continuation).

    Each step is ``attempt(start, from, to)``, the first ``first`` long; it doubles (to at
    most 1) after a success and halves after a failure, down to ``min_step``, and again while
    it would still reach the ``to`` that failed (a step cut short by ``total`` would be the
    same attempt again); the solve's bounds stop it. ``start`` is the last converged attempt,
    or with ``secant`` (a family whose solution moves smoothly with its parameter), once two
    are known, that attempt moved along the secant through them to ``to`` (ring and rollers;
    its evaluation None). Returns (the last converged attempt, how far it got).
    """
    done, step = 0.0, first
    before = None                   # (parameter, attempt) of the solution before ``out``
    while done < total and step >= min_step:
        if bounds.ended():
            break
        to = min(total, done + step)
        start = out
        if secant and before is not None:
            ratio = (to - done) / (done - before[0])
            start = out._replace(delta=out.delta + ratio * (out.delta - before[1].delta),
                                 w=out.w + ratio * (out.w - before[1].w), evaluation=None)
        trial = attempt(start, done, to)
        log.count(trial)
        if trial.status.converged:
            before = (done, out)
            out, done, step = trial, to, min(2.0 * step, 1.0)
        else:
            step *= 0.5
            while done + step >= to and step >= min_step:
                step *= 0.5
    return out, done


class AttemptLog:
    """The work of every strategy of one solve, and the attempts that ended at its case."""

    def __init__(self, target, free):
        self.target, self.free = target, free
        self.spent = np.zeros(2, dtype=int)        # outer and roller iterations
        self.finished = []
        self.unresolved = 0

    def count(self, attempt):
        """Add an attempt's work only (it was at another problem, e.g. a smaller play)."""
        self.spent += attempt[3:5]

    def add(self, attempt):
        """Add an attempt at this case (unless it stopped on its way to the prescription)."""
        self.count(attempt)
        if np.array_equal(attempt.delta[~self.free], self.target[~self.free]):
            self.finished.append(attempt)
        self.unresolved += attempt.status is SolveStatus.UNRESOLVED_ROLLERS
        return attempt

    def best(self, status):
        """Return the lowest-residual attempt at this case, with ``status`` (why it ended)."""
        if not self.finished:
            return None
        best = min(self.finished, key=lambda a: a.residual if a.residual == a.residual
                   else math.inf)
        if best.status is SolveStatus.UNRESOLVED_ROLLERS:
            return best                 # that is why it is not converged, whatever ran after
        return best._replace(status=status)
