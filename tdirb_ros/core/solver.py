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
:class:`BearingModel`: one bearing, ready to solve load cases (SI in, SI out).

A solve tries strategies in order until one converges (docs/solver.md):

1. warm starts only: the fast Newton (:func:`.newton.fast_newton`) from the previous
   solution; then the same in CONTINUATION_PARTS equal steps from the previous case;
2. from cold (a cold start, or after 1. failed): the nested Newton to a ring residual of
   COLD_HANDOFF only, then the fast Newton from there;
3. the nested Newton to the end, from cold (and, for a warm start, from the warm state),
   first with rollers frozen at the slicing limit kept frozen near convergence, then without.
"""

from __future__ import annotations

import time
from typing import Optional, Sequence

import numpy as np

from .config import BearingConfig
from .contact import ContactModel
from .geometry import build_geometry
from .linalg import solve_batched
from .loadcase import LoadCase, SolverOptions
from .newton import (cold_start, continuation, fast_newton, nested_newton,
                     PERSISTENT_FREEZE_BELOW)
from .results import build_result, SolveResult, SolveState, SolveStatus, WarmCache
from .rollers import RollerSolver
from .units import DISPLACEMENT_TO_INTERNAL, LOAD_TO_INTERNAL

# A warm start the fast path cannot bridge in one go is retried in this many equal steps
# before the nested Newton (the fewest evaluations over the replay and stream sweeps).
CONTINUATION_PARTS = 2
# A cold solve runs the nested Newton only to this scaled ring residual (without tightening
# the rollers at the end), then hands over to the fast path: the nested Newton's own endgame
# is where edge rollers crawl.
COLD_HANDOFF = 1e-2


class BearingModel:
    """
    A bearing ready to solve: the geometry is derived once, solves keep no state.

    Parameters
    ----------
    config : BearingConfig
        The bearing description (SI, validated).

    """

    def __init__(self, config: Optional[BearingConfig] = None):
        self.config = config if config is not None else BearingConfig()
        self.geometry = build_geometry(self.config)
        self.contact = ContactModel(self.geometry)
        self.rollers = RollerSolver(self.contact)

    @property
    def evaluations(self) -> float:
        """Whole-bearing contact evaluations done by this model so far (machine-free work)."""
        return self.contact.evaluated_rollers / self.geometry.n_total

    def solve(self, case: LoadCase, start: Optional[SolveState] = None,
              options: Optional[SolverOptions] = None) -> SolveResult:
        """
        Solve one load case (SI in, SI out); warm-start from ``start`` if given.

        Parameters
        ----------
        case : LoadCase
            Loads [N, N m] and prescribed displacements [m, rad].
        start : SolveState, optional
            ``result.state`` of an earlier solve of the same model (warm start).
        options : SolverOptions, optional
            Iteration, tolerance and time bounds.

        Returns
        -------
        SolveResult
            Always returned; ``converged`` and ``status`` tell whether it is an equilibrium.

        """
        opts = options if options is not None else SolverOptions()
        t0 = time.perf_counter()
        evaluated0 = self.contact.evaluated_rollers
        loads = np.array(case.loads) * LOAD_TO_INTERNAL
        free = case.free
        prescribed = np.array([0.0 if p is None else p for p in case.prescribed]) \
            * DISPLACEMENT_TO_INTERNAL
        previous = _warm_state(start, self.geometry.n_total)
        if previous is None:
            delta, w = cold_start(self.rollers, loads, free, prescribed)
        else:
            delta, w = previous[0].copy(), previous[1].copy()
            delta[~free] = prescribed[~free]
        spent = np.zeros(2, dtype=int)         # outer and roller iterations of every strategy
        out = None
        plans = [(delta, w, PERSISTENT_FREEZE_BELOW), (delta, w, 0.0)]
        cold = None if previous is not None else (delta, w)
        if previous is not None:
            # Strategy 1. The fast path starts from the previous state itself (old prescribed
            # values) and moves the prescribed DOFs within its steps; the state's own final
            # evaluation (same model, same point) saves the first one.
            cache = start.cache if start.cache is not None \
                and start.cache.geometry is self.geometry else None
            out = fast_newton(self.rollers, loads, free, previous[0], w, delta, opts,
                              cache and cache.evaluation)
            spent += out[3:5]
            if not out.status.converged and cache is not None \
                    and np.array_equal(cache.free, free):
                out = continuation(self.rollers, loads, delta, free, previous[0], w, cache,
                                   opts, CONTINUATION_PARTS)
                spent += out[3:5]
            if not out.status.converged:
                # A warm state that defeated the fast path tends to mislead the nested Newton
                # too, so the cold runs come first and the warm nested runs after them.
                cold = cold_start(self.rollers, loads, free, prescribed)
                plans.insert(0, (*cold, PERSISTENT_FREEZE_BELOW))
        if not (out and (out.status.converged or out.status is SolveStatus.TIME_LIMIT)):
            out = self._cold_handoff(loads, free, *cold, opts, t0)          # strategy 2
            spent += out[3:5]
        for plan_delta, plan_w, persist in plans:                          # strategy 3
            if out.status.converged or out.status is SolveStatus.TIME_LIMIT:
                break
            out = nested_newton(self.rollers, loads, free, plan_delta, plan_w, opts, t0,
                                persist)
            spent += out[3:5]
        cache = WarmCache(self.geometry, out.evaluation, loads, free, out.delta.copy())
        evaluations = (self.contact.evaluated_rollers - evaluated0) / self.geometry.n_total
        return build_result(self.contact, case, out, int(spent[0]), int(spent[1]),
                            time.perf_counter() - t0, evaluations, cache)

    def _cold_handoff(self, loads, free, delta, w, opts, t0):
        """Nested Newton from a cold start to COLD_HANDOFF, then the fast path from there."""
        rough = nested_newton(self.rollers, loads, free, delta, w, SolverOptions(
            max_iterations=opts.max_iterations, tolerance=COLD_HANDOFF,
            stall_tolerance=COLD_HANDOFF, max_roller_iterations=opts.max_roller_iterations,
            max_time_s=opts.max_time_s), t0, PERSISTENT_FREEZE_BELOW, rough=True)
        if not rough.status.converged:
            return rough
        out = fast_newton(self.rollers, loads, free, rough.delta, rough.w, delta, opts,
                          rough.evaluation)
        return out._replace(iterations=out.iterations + rough.iterations,
                            roller_iterations=out.roller_iterations + rough.roller_iterations)

    def ring_residual(self, delta_si: Sequence[float], loads_si: Sequence[float] = (0,) * 5,
                      start: Optional[SolveState] = None):
        """
        Ring residual and condensed tangent at a given ring displacement (for the checks).

        Parameters
        ----------
        delta_si : sequence of 5 floats
            Ring displacement (m, m, m, rad, rad).
        loads_si : sequence of 5 floats
            Applied loads (N, N, N, N m, N m).
        start : SolveState, optional
            Roller start state.

        Returns
        -------
        (residual, tangent)
            Residual (5,) in (N, N, N, N mm, N mm) and tangent (5, 5) in N/mm, N, N mm units of
            the core (internal units; the checks compare like with like).

        """
        cm = self.contact
        delta = np.asarray(delta_si, dtype=float) * DISPLACEMENT_TO_INTERNAL
        loads = np.asarray(loads_si, dtype=float) * LOAD_TO_INTERNAL
        n = self.geometry.n_total
        w0 = start.w.copy() if start is not None else np.zeros((n, 3))
        w, ev, _, _, _, _ = self.rollers.equilibrate(cm.u(delta), w0, 1e-9, 200)
        a_inv_p = solve_batched(ev.a, ev.p)
        m = ev.p + ev.p @ a_inv_p
        k_c = -cm.t_flat.T @ (m @ self.geometry.t_matrix).reshape(-1, 5)
        return loads + cm.ring_force(ev), k_c


def _warm_state(start: Optional[SolveState], n: int):
    """Return (delta, w) of a usable warm start (finite, of this bearing's shape), or None."""
    if start is None or start.delta.shape != (5,) or start.w.shape != (n, 3) \
            or not np.all(np.isfinite(start.delta)) or not np.all(np.isfinite(start.w)):
        return None
    return start.delta, start.w
