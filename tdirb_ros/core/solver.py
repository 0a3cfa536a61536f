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
   solution; then the same in CONTINUATION_PARTS equal steps from the previous case; for a
   light load with play, then in adaptive steps (:func:`.light.carried_warm`);
2. a light load (below LIGHT_LOAD; :mod:`.light`): with play and without friction, from the
   rigid stop in its play by a pseudo-transient flow; with play and friction, first solved
   without raceway friction, then with it (at once, by a pseudo-transient flow, or raised);
   else, or where that ends short, solved at
   a heavier load (:func:`.light.start_load`) and lowered; with play, where both fail, a raise
   that failed at its first step once more with that step searched, then the frictionless
   equilibrium said so (with friction), or the nested Newton with exact rollers (without); a
   bearing with play: briefly from the cold start that takes up the play, else
   solved without play and the play opened;
3. from cold (a cold start, or after the above failed): the nested Newton to a ring residual
   of COLD_HANDOFF only, then the fast Newton from there; free tilts that defeat it are held
   first, then released;
4. the nested Newton to the end, from cold (and, for a warm start, from the warm state),
   first with rollers frozen at the slicing limit kept frozen near convergence, then without.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Optional, Sequence

import numpy as np

from .attempts import AttemptLog, Bounds, in_steps
from .bearing_types import case_problem, implied_case
from .config import BearingConfig
from .contact import ContactModel
from .geometry import build_geometry
from .light import carried_warm, friction_raised, friction_raised_again, from_rigid_stop, \
    LIGHT_LOAD, lowered_load
from .linalg import solve_batched
from .loadcase import InputError, LoadCase, SolverOptions
from .newton import (continuation, fast_newton, FAST_ROLLER_REACH, nested_newton,
                     PERSISTENT_FREEZE_BELOW, RING_STEP_LIMITS, STALL_BELOW)
from .results import build_result, SolveResult, SolveState, SolveStatus, WarmCache
from .ring import cold_start, joint_step, load_measure, scales, stiffless_dof
from .rollers import clip_to_ring, RollerSolver
from .units import DISPLACEMENT_TO_INTERNAL, LOAD_TO_INTERNAL

# A warm start the fast path cannot bridge in one go is retried in this many equal steps
# before the nested Newton (the fewest evaluations over the replay and stream sweeps).
CONTINUATION_PARTS = 2
# A cold solve runs the nested Newton only to this scaled ring residual (without tightening
# the rollers at the end), then hands over to the fast path: the nested Newton's own endgame
# is where edge rollers crawl.
COLD_HANDOFF = 1e-2
# With play the hand-off comes earlier (the play moves the solution further than the rest of
# the way): from the start that takes up the play, from the start without play and after the
# whole play at once.
PLAY_HANDOFF = 0.2
# The whole play at once gets this many nested iterations before the play is opened in steps
# (more gave the same medians and longer tails).
DIRECT_PLAY_ITERATIONS = 10
# A bearing with play is solved without it first; the play is then opened in steps, halved on
# a failure down to this share of the clearance (then the other strategies take over).
MIN_PLAY_STEP = 1.0 / 64.0
# Released tilts: the smallest share of the moment still tried in one step.
MIN_MOMENT_STEP = 1.0 / 32.0
# The predictor across a step of the clearance may move the ring this far (mm, rad): a play
# step of up to 0.2 mm on each raceway moves a loaded ring by about twice that.
PLAY_LIMITS = 20.0 * RING_STEP_LIMITS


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
        self._twin = None

    def frictionless_twin(self) -> 'BearingModel':
        """Return the same bearing without raceway friction (built on first use, then kept)."""
        if self._twin is None:
            self._twin = BearingModel(dataclasses.replace(self.config, friction_coefficient=0.0))
        return self._twin

    @property
    def evaluations(self) -> float:
        """Whole-bearing contact evaluations done by this model so far (machine-free work)."""
        return self.contact.evaluations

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
        problem = case_problem(self.config.bearing_type, self.geometry.n_rows,
                               self.geometry.alpha_o, case)
        if problem:
            raise InputError(problem)
        case = implied_case(self.config.bearing_type, case)
        opts = options if options is not None else SolverOptions()
        bounds = Bounds(opts, lambda: self.evaluations)
        loads = np.array(case.loads) * LOAD_TO_INTERNAL
        q_m = self.contact.light_load_mobilisation(scales(self.rollers, loads, case.free).f_ref)
        with self.contact.mobilised_friction(q_m):
            return self._solve(case, start, opts, bounds, loads, q_m)

    def _solve(self, case, start, opts, bounds, loads, q_m) -> SolveResult:
        """Run the strategies of :meth:`solve` (the friction mobilisation ``q_m`` is set)."""
        free = case.free
        prescribed = np.array([0.0 if p is None else p for p in case.prescribed]) \
            * DISPLACEMENT_TO_INTERNAL
        previous = _warm_state(start, self.geometry.n_total)
        if not loads.any() and not prescribed.any() and self.geometry.clearance >= 0.0:
            # Nothing loads the bearing: the answer is the unloaded bearing, not whatever
            # self-stressed state of the friction law a warm start would keep.
            previous = None
        if previous is None:
            delta, w = cold_start(self.rollers, loads, free, prescribed)
        else:
            delta, w = previous[0].copy(), previous[1].copy()
            delta[~free] = prescribed[~free]
        log = AttemptLog(delta, free)
        out = None
        light_load = 0.0 < load_measure(loads, self.geometry.r_c) < LIGHT_LOAD

        def settled():
            return out is not None and (out.status.converged or out.status.out_of_bounds)

        if previous is not None:
            # 1. The fast path starts from the previous state itself (old prescribed values)
            # and moves the prescribed DOFs within its steps; the state's own final evaluation
            # (same model, same point) saves the first one.
            before = start.cache if start.cache is not None \
                and start.cache.geometry is self.geometry else None
            cache = before if before is not None and before.mobilisation == q_m else None
            out = log.add(fast_newton(self.rollers, loads, free, previous[0], w, delta, opts,
                                      cache and cache.evaluation))
            if not out.status.converged and cache is not None \
                    and np.array_equal(cache.free, free):
                out = log.add(continuation(self.rollers, loads, delta, free, previous[0], w,
                                           cache, opts, CONTINUATION_PARTS))
            if not out.status.converged and light_load and self.geometry.clearance > 0.0 \
                    and before is not None and np.array_equal(before.free, free):
                # A warm light load with play: carried from the case before in steps (its
                # friction mobilisation differs under light loads: ``before``, not ``cache``).
                carried = carried_warm(self, before, loads, free, out._replace(
                    delta=previous[0], w=w), delta, opts, bounds, log)
                if carried is not None:
                    out = carried
        cold = None                     # the cold start, when a warm one did not settle it
        if not settled():
            cold = cold_start(self.rollers, loads, free, prescribed) if previous is not None \
                else (delta, w)
        nearest = None
        light = light_load and not settled()
        plain = None                    # the frictionless equilibrium, once solved
        first_failed = False            # the raise failed at its first step
        lowest = None                   # the lowering's attempt at the lowest load it reached
        onward = None                   # the lowering continued past its fold, where it folded
        if light and self.geometry.clearance > 0.0 and self.geometry.mu == 0.0 \
                and not self._may_lack_stiffness():
            # 2. A light load with play and without friction: from the rigid stop in its play
            # (not where a free DOF may have no stiffness: that stop would hold it by a
            # roller of almost no load, and the strategies below say so).
            stopped = from_rigid_stop(self, loads, free, prescribed, delta, opts, bounds, log)
            if stopped is not None:
                out = stopped
        if light and self.geometry.clearance > 0.0 and q_m > 0.0 and not settled():
            # 2. A light load with play and friction: its friction-held states lie on
            # branches that fold. Solved without raceway friction, then with it raised.
            raised, plain, first_failed = friction_raised(self, case, loads, free, delta, q_m,
                                                          opts, bounds, log)
            if raised is not None:
                out = raised
        if light and not settled():
            # 2a. A light load: solved at a heavier one first, then lowered.
            lowered, lowest, onward = lowered_load(self, loads, free, prescribed, delta, opts,
                                                   bounds, log, _brief(opts), COLD_HANDOFF)
            if lowered is not None:
                out = log.add(lowered)
        if light and self.geometry.clearance > 0.0 and not settled():
            # 2b. With play, where the lowering failed.
            if self.geometry.mu == 0.0:
                # Without friction it crept: the energy is convex, and the nested Newton with
                # every trial's rollers balanced exactly descends it from the cold start that
                # takes up the play; first from the lowest load the lowering reached (its
                # fast steps stall there on edge rollers, close to the end). No roller is
                # kept frozen: each trial retries them all (a frozen edge roller of under
                # 1 N left 6e-4 of F_ref where its ray step balances it).
                for begin in [cold] if lowest is None else [(lowest.delta, lowest.w), cold]:
                    if not settled():
                        out = self._nested(loads, free, begin, 0.0, delta, opts, bounds, log,
                                           exact_rollers=True)[0]
            else:
                if first_failed and not bounds.ended():
                    # A raise that failed at its first step, once more with that step
                    # searched (last: where the lowering gets there, it does so sooner).
                    raised = friction_raised_again(self, plain, loads, free, delta, q_m, opts,
                                                   bounds, log)
                    if raised is not None:
                        out = raised
                if onward is not None and not settled() and not bounds.ended():
                    # Last, the lowering along its curve past the fold where it ended
                    # (before the first step searched it took the bound where that converges).
                    past = onward()
                    if past.status.converged:
                        out = log.add(past)
            if plain is not None and not settled() and not bounds.ended():
                # Out of reach of the frictionless equilibrium and of the lowering, the
                # friction-held states were out of reach of the later strategies too (none
                # reached one in the sweeps; they ran to the bound): that equilibrium is the
                # answer, said so.
                return dataclasses.replace(
                    plain, status=SolveStatus.FRICTIONLESS, converged=False,
                    iterations=int(log.spent[0]), roller_iterations=int(log.spent[1]),
                    solve_time=bounds.elapsed(), evaluations=bounds.spent())
        if self.geometry.clearance > 0.0 and not settled():
            # 2c. A bearing with play: with its tilts held from the play-closing cold start,
            # briefly; else solved without play, then the play opened.
            if not free[3:].any():
                # Tilts held: the cold start that takes up the play lands most cases in a few
                # iterations (free tilts let the ring rock in its play: those do not).
                brief = _brief(opts)
                out = log.add(self._cold_handoff(loads, free, *cold, brief, bounds,
                                                 PLAY_HANDOFF)[0])
            if not settled():
                opened, nearest = self._open_play(loads, free, prescribed, delta, opts, bounds,
                                                  log)
                if opened is not None:
                    out = log.add(opened)
            if not settled() and nearest is not None:
                out = self._nested(loads, free, nearest, PERSISTENT_FREEZE_BELOW, delta, opts,
                                   bounds, log)[0]
        rough_failed = exhausted = False
        if not settled():
            # 3. From cold: the nested Newton to COLD_HANDOFF, the fast Newton from there.
            out, rough_failed = self._cold_handoff(loads, free, *cold, opts, bounds)
            log.add(out)
            # A rough run that used all its iterations would only be repeated from the cold
            # start; one that gave up early for lack of progress may still get there unhurried.
            exhausted = rough_failed and out.iterations >= opts.max_iterations
        if rough_failed and free[3:].any() and not settled():
            # 3b. Free tilts that defeated the cold start: solve with them held first.
            held = self._tilts_held_first(loads, free, prescribed, opts, bounds, log)
            if held is not None:
                out = log.add(held)
        # 4. The nested Newton to the end, from cold, then from the warm state (a warm state
        # that defeated the fast path tends to mislead the nested Newton too); each with
        # rollers frozen at the slicing limit kept frozen near convergence, then without.
        # Not after an attempt ended with rollers that have no moment equilibrium at this
        # slicing (UNRESOLVED_ROLLERS): a longer search does not give them one.
        starts = [] if exhausted or cold is None else [cold]
        if previous is not None:
            starts.append((delta, w))
        for start_state in starts:
            lowest = 0.0
            for persist in (PERSISTENT_FREEZE_BELOW, 0.0):
                if settled() or lowest >= PERSISTENT_FREEZE_BELOW or log.unresolved:
                    break          # (never kept frozen: the run without would be the same)
                out, lowest = self._nested(loads, free, start_state, persist, delta, opts, bounds,
                                           log)
        if not out.status.converged:
            out = log.best(out.status) or out
        elif self._may_lack_stiffness() \
                and stiffless_dof(self.rollers, out.evaluation, free) is not None:
            # A free DOF without any stiffness: that state is no answer, however small its
            # residual.
            out = out._replace(status=SolveStatus.NO_STIFFNESS)
        spent = log.spent
        cache = WarmCache(self.geometry, out.evaluation, loads, free, out.delta.copy(), q_m)
        return build_result(self.contact, case, out, int(spent[0]), int(spent[1]),
                            bounds.elapsed(), bounds.spent(), cache)

    def _nested(self, loads, free, start_state, persist, target, opts, bounds, log,
                exact_rollers=False):
        """
        Nested Newton from ``start_state``, finished by the fast path where rollers are left.

        A ring the nested Newton nearly balances whose rollers are not (held or frozen edge
        rollers stall it), the fast path finishes: it can hold a tilt or accept edge rollers
        within their budget.

        Returns (the attempt, the lowest ring residual of the nested run).
        """
        out = log.add(nested_newton(self.rollers, loads, free, *start_state, opts, bounds,
                                    persist, exact_rollers=exact_rollers))
        lowest = out.lowest
        if not out.status.converged and out.residual < STALL_BELOW:
            out = log.add(fast_newton(self.rollers, loads, free, out.delta, out.w, target,
                                      opts, out.evaluation))
        return out, lowest

    def _tilts_held_first(self, loads, free, prescribed, opts, bounds, log, take_up_play=True):
        """
        Solve with the free tilts held at zero, then release them, ramping their moments.

        A mostly axial load with free tilts can leave the cold start's tangent nearly singular
        in the tilts (one row lightly touching): the nested Newton then creeps. With the tilts
        held the case is the paper's case (a) kind and robust; from there the moments go from
        the held solution's reactions to the applied ones in steps (halved on a failure),
        each a warm fast solve. Returns the attempt at the full load, or None.
        """
        held, fixed = free.copy(), prescribed.copy()
        held[3:] = False
        fixed[3:] = np.where(free[3:], 0.0, prescribed[3:])
        out, _ = self._cold_handoff(loads, held, *cold_start(self.rollers, loads, held, fixed,
                                                             take_up_play), opts, bounds)
        log.count(out)
        if not out.status.converged:
            return None
        start = loads.copy()
        start[3:] = np.where(free[3:], -self.contact.ring_force(out.evaluation)[3:], loads[3:])
        out, share = in_steps(out, 1.0, MIN_MOMENT_STEP, lambda prev, _, to: fast_newton(
            self.rollers, start + to * (loads - start), free, prev.delta, prev.w, prev.delta,
            opts, prev.evaluation), log, bounds)
        return out if share == 1.0 else None

    def _open_play(self, loads, free, prescribed, target, opts, bounds, log,
                   handoff=PLAY_HANDOFF):
        """
        Solve a bearing with play by solving it without, then opening the play in steps.

        Without play every loaded roller touches from the start and the cold solve is robust;
        it runs to ``handoff`` only (the play moves the solution further than the rest of
        the way). From there the whole play is tried at once (the first-order prediction,
        then a brief cold hand-off to ``handoff``); else it is opened in steps, each a brief
        cold hand-off from the prediction of the one before, halved when it fails. Returns
        (the attempt at the full clearance or None, and when that is None the prediction at
        full clearance from the widest play solved).
        """
        play = self.geometry.clearance
        with self.contact.clearance(0.0):
            # Rough only: the play changes the solution far more than the rest of the way.
            out = self._rough(loads, free, *cold_start(self.rollers, loads, free, prescribed,
                                                       take_up_play=False), opts, bounds,
                              handoff)
            rough_failed = not out.status.converged
            log.count(out)
            if rough_failed and free[3:].any():            # as strategy 3b, without play
                out = self._tilts_held_first(loads, free, prescribed, opts, bounds, log,
                                             take_up_play=False) or out
        if not out.status.converged:
            return None, None
        # First the whole play at once: the exact first-order prediction, then the cold
        # hand-off from there, briefly (it lands most cases in a few iterations); else steps.
        delta, w = self._play_predictor(out, loads, free, play)
        brief = _brief(opts)
        direct, _ = self._cold_handoff(loads, free, delta, w, brief, bounds, handoff)
        log.count(direct)
        if direct.status.converged:
            return direct, None

        def wider(prev, done, to):
            delta, w = self._play_predictor(prev, loads, free, (to - done) * play)
            with self.contact.clearance(to * play):
                return self._cold_handoff(loads, free, delta, w, brief, bounds)[0]

        # (from half the play: the whole of it failed just now)
        out, opened = in_steps(out, 1.0, MIN_PLAY_STEP, wider, log, bounds, first=0.5)
        if opened == 1.0:
            return out, None
        return None, self._play_predictor(out, loads, free, (1.0 - opened) * play)

    def _play_predictor(self, out, loads, free, more_play):
        """First-order change of the solution ``out`` when the clearance grows by ``more_play``."""
        ring_rate, roller_rate = self.contact.clearance_rates(out.evaluation)
        ev = out.evaluation.subset(slice(None))
        ev.residuals = np.stack([roller_rate, roller_rate], axis=1) * more_play
        r_g = -(self.contact.t_flat_t @ ring_rate.reshape(-1)) * more_play
        sc = scales(self.rollers, loads, free)
        step, d_w, du, _ = joint_step(self.rollers, ev, r_g, free, sc.ring, PLAY_LIMITS)
        return out.delta + step, out.w + clip_to_ring(du, d_w, FAST_ROLLER_REACH,
                                                      0.5 * self.geometry.l_we)

    def _may_lack_stiffness(self) -> bool:
        # One row, or cylinders (radial contacts only), can leave a free DOF without any
        # stiffness: one roller loaded.
        return self.geometry.n_rows == 1 or self.config.bearing_type == 'crb'

    def _cold_handoff(self, loads, free, delta, w, opts, bounds, handoff=COLD_HANDOFF):
        """
        Nested Newton from a cold start to ``handoff``, then the fast path from there.

        Returns (the attempt, whether the nested part itself failed: then a nested run from
        the same start would repeat it).
        """
        rough = self._rough(loads, free, delta, w, opts, bounds, handoff)
        if not rough.status.converged:
            return rough, True
        out = fast_newton(self.rollers, loads, free, rough.delta, rough.w, delta, opts,
                          rough.evaluation)
        return out._replace(iterations=out.iterations + rough.iterations,
                            roller_iterations=out.roller_iterations
                            + rough.roller_iterations), False

    def _rough(self, loads, free, delta, w, opts, bounds, handoff=COLD_HANDOFF):
        """Nested Newton from ``(delta, w)`` to the ring residual ``handoff`` only."""
        return nested_newton(self.rollers, loads, free, delta, w, SolverOptions(
            max_iterations=opts.max_iterations, tolerance=handoff,
            stall_tolerance=handoff, max_roller_iterations=opts.max_roller_iterations),
            bounds, PERSISTENT_FREEZE_BELOW, rough=True)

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
    # (A sum is finite only if every term is: one reduction instead of two isfinite passes.)
    if start is None or start.delta.shape != (5,) or start.w.shape != (n, 3) \
            or not math.isfinite(float(start.delta.sum()) + float(start.w.sum())):
        return None
    return start.delta, start.w


def _brief(opts: SolverOptions) -> SolverOptions:
    """``opts`` for a brief run: DIRECT_PLAY_ITERATIONS outer iterations."""
    return dataclasses.replace(opts, max_iterations=DIRECT_PLAY_ITERATIONS)
