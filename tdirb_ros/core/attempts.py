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
What one solve tries: the log of its attempts, and the stepping continuation they use.

:class:`AttemptLog` keeps the work of every strategy of a solve and the attempts that ended
at its case, so that the best of them is returned; :func:`in_steps` carries a solution to
another problem (a wider play, a lower load, released tilts) in adaptive steps.
"""

from __future__ import annotations

import math

import numpy as np

from .results import SolveStatus


def in_steps(out, total, min_step, attempt, log, opts, t0, first=1.0):
    """
    Carry the solution ``out`` from 0 to ``total`` in adaptive steps (a continuation).

    Each step is ``attempt(last converged, from, to)``, the first ``first`` long; it doubles
    (to at most 1) after a success and halves after a failure, down to ``min_step``, and again
    while it would still reach the ``to`` that failed (a step cut short by ``total`` would be
    the same attempt again); the time bound stops it. Returns (the last converged attempt, how
    far it got).
    """
    done, step = 0.0, first
    while done < total and step >= min_step:
        if opts.out_of_time(t0):
            break
        to = min(total, done + step)
        trial = attempt(out, done, to)
        log.count(trial)
        if trial.status.converged:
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
