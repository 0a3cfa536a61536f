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
The iterations on the ring (docs/solver.md).

* :func:`fast_newton` - ring and all rollers together, one evaluation per iteration, no roller
  sub-iterations: the path of a warm start (a message close to the last one).
* :func:`nested_newton` - every ring trial first balances every roller (:mod:`.rollers`), then
  the ring's free DOFs move by Newton on the condensed tangent, with a trust region and an
  Armijo line search: slower, and robust from a cold start.
* :func:`pseudo_transient` - every ring trial balances every roller too, and the ring flows
  toward its equilibrium by implicit pseudo-time steps: for a ring with a mode almost
  without stiffness (a light load floating in its play), where Newton's steps overshoot.

All three return an :class:`~.ring.Attempt` and step with :func:`~.ring.joint_step`. Units:
N / mm / rad.
"""

from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np

from .contact import Evaluation
from .linalg import max_abs
from .loadcase import SolverOptions
from .results import SolveStatus
from .ring import Attempt, joint_step, scales
from .rollers import ARMIJO, clip_to_ring, RollerSolver

# Ring step limits of the nested Newton at trust 1 (mm, mm, mm, rad, rad): about the
# elastic approach of a loaded roller, so that one step cannot pass over the load zone.
RING_STEP_LIMITS = np.array([0.05, 0.05, 0.05, 5e-4, 5e-4])
# Trust-region range of the nested Newton, in multiples of RING_STEP_LIMITS.
TRUST_MIN, TRUST_MAX = 0.05, 32.0
# Ring line-search halvings before the nested Newton takes the smallest step anyway.
RING_HALVINGS = 10
# A rough run (a start for the fast path) halves fewer times: its trials balance rollers
# loosely, so a good step often fails the test and more halvings only add roller work.
ROUGH_HALVINGS = 4
# Below STALL_BELOW, a ring line search with rollers frozen at the slicing limit that has
# halved this often tries the step that leaves their residual be (the rest as many halvings):
# corrected on their nearly singular tangent, a frozen roller of a few newtons can turn the
# whole ring step uphill at every length.
FROZEN_RETRY_AFTER = 3
# Smallest roller reach when the nested Newton's predictor is clipped to the ring motion [mm].
NESTED_ROLLER_REACH = 1e-6
# The fast path may step 8x as far as the nested Newton at trust 1: a warm start is near.
FAST_LIMITS = 8.0 * RING_STEP_LIMITS
# Iterations of the fast path before it gives up (a warm solve takes 2-4).
FAST_ITERATIONS = 25
# It gives up (or accepts a stall below the stall tolerance) when the ring residual fell by
# less than 1 - FAST_RATIO over FAST_SPAN iterations.
FAST_SPAN = 5
FAST_RATIO = 0.9
# Halvings of a fast step whose ring residual grew more than FAST_GROWTH times: a small growth
# comes from an edge roller moved to its rest pose or seat, which a shorter step does not undo.
FAST_HALVINGS = 3
FAST_GROWTH = 2.0
# Smallest per-roller reach of a fast step [mm]; the tilt reach is this over half a roller.
FAST_ROLLER_REACH = 0.02
# Edge rollers below SMALL_ROLLER_LOAD x F_ref may stay unbalanced (or have their tilt held)
# while their residuals add up to < SMALL_ROLLER_RESIDUAL x F_ref: 5x inside the tolerance of
# the outer-ring balance check (1e-5 F_ref).
SMALL_ROLLER_LOAD = 1e-4
SMALL_ROLLER_RESIDUAL = 5e-6
# A stuck light roller gets its tilt held from fast iteration LOCK_AFTER on and once the
# scaled ring residual is below LOCK_BELOW: earlier, the residual jump of the new load case
# itself looks like being stuck. Below it a stall on rollers beyond the budget holds them too.
LOCK_AFTER = 3
LOCK_BELOW = 1e-3
# Held tilts beyond the budget are balanced by a search at most MAX_BALANCES times per fast
# run, each to BALANCED_SHARE of the budget.
MAX_BALANCES = 3
BALANCED_SHARE = 0.1
# Stall rule of the nested Newton: the residual fell by less than 1 - STALL_RATIO over
# STALL_SPAN iterations while below STALL_BELOW (edge rollers flipping contact state).
STALL_SPAN = 5
STALL_RATIO = 0.9
STALL_BELOW = 1e-3
# Ring residual (scaled) below which rollers frozen at the slicing limit stay frozen.
PERSISTENT_FREEZE_BELOW = 1e-4
# Ring residual (scaled) below which the nested Newton's roller solves hold the tilt of any
# roller that crawls with its couple out of reach (rollers.equilibrate): one that crawls
# leaves the ring residual too noisy for the line search to accept any step. Above the
# hand-off residual (COLD_HANDOFF), so that rough runs too end with such rollers held.
CRAWL_LOCK_BELOW = 3e-2
# A rough run (a start for the fast path) gives up when after ROUGH_PATIENCE iterations the
# ring residual has not fallen by a tenth: the solver then tries a better-posed start instead.
ROUGH_PATIENCE = 12
ROUGH_PROGRESS = 0.9
# Pseudo-transient continuation (pseudo_transient): the first pseudo-time step, in
# RING_STEP_LIMITS per unit of scaled ring residual, and its growth after a step that lowered
# the residual; a step that raised it more than FAST_GROWTH times is retried with a quarter
# of it, at most PTC_RETRIES times. It gives up after PTC_PATIENCE steps without a new lowest
# residual, or after PTC_EVALUATIONS whole-bearing evaluations (the flows that converge
# mostly take 20-110; BENCHMARKS.md history).
PTC_TAU = 1.0
PTC_GROWTH = 2.0
PTC_RETRIES = 8
PTC_PATIENCE = 20
PTC_EVALUATIONS = 120.0
# Relative roller tolerance of an inexact ring trial: rollers are solved to this fraction of
# the present ring residual, never tighter than needed.
INEXACT_ROLLERS = 1e-4


def fast_newton(rollers: RollerSolver, loads, free, delta, w, target, opts: SolverOptions,
                ev: Optional[Evaluation] = None, max_iterations: int = FAST_ITERATIONS):
    """
    Simultaneous Newton on the ring and all rollers, one evaluation per iteration.

    The cheap path for warm starts: no line search, no roller sub-iterations. The prescribed
    DOFs move from ``delta`` to ``target`` within its steps, the rollers following. Rollers
    touching one raceway or none wait in their rest pose, loaded rollers off their rib are
    seated, and stuck light rollers get their tilt held (:mod:`.rollers`). Returns an
    :class:`Attempt`, FAST_FAILED when it does not converge within ``max_iterations``.
    """
    cm = rollers.contact
    g = rollers.geometry
    sc = scales(rollers, loads, free)
    small_load = SMALL_ROLLER_LOAD * sc.f_ref
    budget = SMALL_ROLLER_RESIDUAL * sc.f_ref
    w = w.copy()
    delta = delta.copy()
    if ev is None or ev.a is None:
        ev = cm.evaluate(cm.rollers, cm.u(delta) - w, w)
    history = []
    locked = np.zeros(w.shape[0], dtype=bool)
    previous_err = None
    balances = 0
    r_g = loads + cm.ring_force(ev)
    err = max_abs(r_g * sc.inverse)
    fixed = np.where(free, 0.0, target - delta)            # prescription still to reach
    moving = bool(fixed.any())

    def balanced(delta, w, ev, locked):
        # The held tilts found by a bracketing search (the ring held): (w, ev, r_g, err).
        idx = np.flatnonzero(locked)
        w_b, ev_b = rollers.balance_held_tilts(idx, cm.u(delta)[idx], w[idx],
                                               sc.roller_tolerance,
                                               BALANCED_SHARE * budget * g.r_c / idx.size)
        w = w.copy()
        w[idx] = w_b
        ev = ev.subset(np.arange(w.shape[0]))              # a copy: ``ev`` may be a cache's
        ev.take(idx, ev_b)
        r_g = loads + cm.ring_force(ev)
        return w, ev, r_g, max_abs(r_g * sc.inverse)

    for it in range(max_iterations + 1):
        load = ev.q_i + ev.q_o + ev.q_f
        roller_err = rollers.error(ev, locked)
        # A lightly loaded roller whose residual stopped falling and whose contact cannot
        # carry the friction couple has no moment equilibrium in reach: hold its tilt and
        # balance its forces only.
        if it >= LOCK_AFTER and err < LOCK_BELOW:
            lock = rollers.crawling(ev, (load >= sc.load_floor)
                                    & (roller_err > sc.roller_tolerance) & ~locked,
                                    roller_err, previous_err)
            if lock.any():
                locked |= lock
                roller_err = rollers.error(ev, locked)
        previous_err = roller_err
        unconverged = (roller_err > sc.roller_tolerance) & (load >= sc.load_floor)
        small = unconverged & (load < small_load)
        if err < opts.tolerance and not moving and not (unconverged & ~small).any():
            unbalanced = roller_err[small].sum() + rollers.held_moment(ev, locked)
            if unbalanced <= budget:
                return Attempt(delta, w, SolveStatus.CONVERGED, it, it, err, ev)
            if not unconverged.any():
                # Only held tilts are left unbalanced, beyond the budget: find their balanced
                # tilts by a bracketing search (the ring held), then go on from there.
                if balances == MAX_BALANCES:
                    return Attempt(delta, w, SolveStatus.UNRESOLVED_ROLLERS, it, it, err, ev)
                balances += 1
                w, ev, r_g, err = balanced(delta, w, ev, locked)
                continue
        heavy_left = float(roller_err[unconverged & ~small].sum())
        history.append((err, heavy_left))
        # Give up when neither the ring residual nor the heavy rollers' residual falls any more
        # (the nested Newton takes over), or accept a stall below the stall tolerance as the
        # nested Newton does. (A ring residual at its rounding floor still lets rollers settle.)
        stalled = len(history) > FAST_SPAN and err > FAST_RATIO * history[-FAST_SPAN][0] \
            and heavy_left >= FAST_RATIO * history[-FAST_SPAN][1]
        if stalled and not moving:
            if err < opts.stall_tolerance and roller_err[unconverged].sum() \
                    + rollers.held_moment(ev, locked) <= budget:
                return Attempt(delta, w, SolveStatus.CONVERGED_STALLED, it, it, err, ev)
            # Stalled on rollers that alone exceed the budget although their couple is in
            # reach by the span test: Newton steps on them crawl. Held, their balanced tilt is
            # found by the bracketing search, and the rest goes on (a new stall window).
            stuck = unconverged & ~locked & (roller_err > budget)
            if err < LOCK_BELOW and balances < MAX_BALANCES and stuck.any():
                balances += 1
                locked |= stuck
                w, ev, r_g, err = balanced(delta, w, ev, locked)
                history.clear()
                continue
        if it == max_iterations or stalled:
            break
        step, d_w, du, limited = joint_step(rollers, ev, r_g, free, sc.ring, FAST_LIMITS,
                                            fixed if moving else None,
                                            accepted=~unconverged, locked=locked)
        # Tilts too: a light roller's tilt step (small rotational stiffness) would dig its
        # ends in; the roller end may move as far as its centre may.
        d_w = clip_to_ring(du, d_w, FAST_ROLLER_REACH, 0.5 * g.l_we)
        # Backtrack the joint step while the ring residual grows by more than FAST_GROWTH (a
        # roller entering or leaving contact at the edge of the load zone makes the full step
        # overshoot).
        for halving in range(FAST_HALVINGS + 1):
            alpha = 0.5 ** halving
            delta_try = delta + alpha * step
            if not limited and halving == 0:
                delta_try[~free] = target[~free]          # exactly, not up to rounding
            u_try = cm.u(delta_try)
            w_try = settled_rollers(rollers, ev, u_try, w + alpha * d_w)
            ev_try = cm.evaluate(cm.rollers, u_try - w_try, w_try)
            r_try = loads + cm.ring_force(ev_try)
            err_try = max_abs(r_try * sc.inverse)
            # A step that moves a prescription changes the problem: nothing to compare with.
            if err_try <= FAST_GROWTH * err or halving == FAST_HALVINGS or moving:
                break
        if moving:
            fixed = np.where(free, 0.0, target - delta_try)
            moving = bool(fixed.any())
        delta, w, ev, r_g, err = delta_try, w_try, ev_try, r_try, err_try
    return Attempt(delta, w, SolveStatus.FAST_FAILED, it, it, err, ev)


def settled_rollers(rollers: RollerSolver, ev, u, w):
    """
    Return the roller motions after a joint step to ``u`` (T delta) from the state ``ev``.

    ``w`` is the stepped motion (a fresh array: it may be changed in place). Rollers that
    touched one raceway or none wait in their rest pose, loaded rollers off their rib are
    seated on it (none without a rib).
    """
    both = (ev.q_i > 0.0) & (ev.q_o > 0.0)
    unseated = np.flatnonzero(both & (ev.q_f == 0.0) & (rollers.geometry.c_f > 0.0))
    if both.all() and not unseated.size:
        return w
    if not both.all():
        w = np.where(~both[:, None], rollers.rest_pose(u), w)
    if unseated.size:
        w[unseated] = rollers.rib_seat(unseated, u[unseated], w[unseated], ev.q_o[unseated])
    return w


def followed_rollers(rollers: RollerSolver, ev, delta, w, du, d_w):
    """
    Return the roller motions after a joint step of the ring to ``delta`` from the state ``ev``.

    The roller predictor ``d_w`` is clipped to the reach of the ring's step ``du``
    (FAST_ROLLER_REACH at least), then edge rollers settle (:func:`settled_rollers`).
    """
    d_w = clip_to_ring(du, d_w, FAST_ROLLER_REACH, 0.5 * rollers.geometry.l_we)
    return settled_rollers(rollers, ev, rollers.contact.u(delta), w + d_w)


def balanced_ring(rollers: RollerSolver, loads, sc, delta, w, max_iterations):
    """
    Balance every roller at the ring motion ``delta`` (from ``w``) to its own tolerance.

    Stuck light rollers get their tilt held (``lock_below`` SMALL_ROLLER_LOAD x F_ref).
    Returns (w, ev, the ring residual R_g, its scaled max, the roller iterations).
    """
    w, ev, _, _, _, its = rollers.equilibrate(
        rollers.contact.u(delta), w, sc.roller_tolerance, max_iterations, sc.load_floor,
        lock_below=SMALL_ROLLER_LOAD * sc.f_ref)
    r_g = loads + rollers.contact.ring_force(ev)
    return w, ev, r_g, max_abs(r_g * sc.inverse), its


def accepted_rollers(rollers: RollerSolver, ev, sc):
    """Return the rollers whose residual a ring step leaves be: balanced or below the floor."""
    load = ev.q_i + ev.q_o + ev.q_f
    return (rollers.error(ev) <= sc.roller_tolerance) | (load < sc.load_floor)


def continuation(rollers: RollerSolver, loads, target, free, delta, w, cache, opts,
                 parts: int) -> Attempt:
    """
    Fast path in ``parts`` equal steps from the previous case (``cache``) to this one.

    For a jump the linear predictor cannot bridge (rollers entering or leaving contact over a
    large change of load or prescribed tilt). Returns the attempt of the last step; its
    iteration counts are the sum over all steps tried.
    """
    ev, loads0, target0 = cache.evaluation, cache.loads, cache.delta
    its = 0
    out = None
    for k in range(1, parts + 1):
        t = k / parts
        out = fast_newton(rollers, loads0 + t * (loads - loads0), free, delta, w,
                          target0 + t * (target - target0), opts, ev)
        its += out.iterations
        if not out.status.converged:
            break
        delta, w, ev = out.delta, out.w, out.evaluation
    return out._replace(iterations=its, roller_iterations=its)


def nested_newton(rollers: RollerSolver, loads, free, delta, w, opts: SolverOptions, bounds,
                  persist_freeze=0.0, rough=False, exact_rollers=False) -> Attempt:
    """
    Outer Newton on the free ring DOFs with the condensed tangent, rollers balanced inside.

    Rollers frozen at the slicing limit stay frozen once the ring residual is below
    ``persist_freeze`` (0 = never). ``rough``: stop at the ring tolerance without the final
    tightening of the rollers (a start for the fast path, not a result). ``exact_rollers``:
    balance the rollers of every trial to their own tolerance, not INEXACT_ROLLERS of the
    ring residual (dearer trials, but without friction an energy free of their noise).
    """
    cm = rollers.contact
    g = rollers.geometry
    sc = scales(rollers, loads, free)
    roller_its = 0
    held = (np.zeros(w.shape[0], dtype=bool),) * 2          # (frozen, tilt locked)

    def ring_state(delta_, w_, err_hint):
        # Near convergence, rollers frozen at the slicing limit are not iterated on again;
        # they follow the ring by the linear predictor only, so R_g(delta) stays smooth
        # (re-freezing them elsewhere in every trial made it noisy). Far from it, every
        # roller solve starts unfrozen (a roller frozen in a bad early state stays wrong).
        nonlocal roller_its
        tol = sc.roller_tolerance if exact_rollers \
            else max(sc.roller_tolerance, INEXACT_ROLLERS * err_hint * sc.f_ref)
        u = cm.u(delta_)
        keep = held if err_hint < persist_freeze else (None, None)
        w_, ev_, ok_, frozen_, locked_, its_ = rollers.equilibrate(
            u, w_, tol, opts.max_roller_iterations, sc.load_floor, keep[0], keep[1],
            SMALL_ROLLER_LOAD * sc.f_ref, lock_crawling=err_hint < CRAWL_LOCK_BELOW)
        roller_its += its_
        r_g = loads + cm.ring_force(ev_)
        err_ = max_abs(r_g * sc.inverse)
        return w_, ev_, r_g, err_, ok_ and tol <= sc.roller_tolerance, (frozen_, locked_)

    # Without friction the law is conservative and its energy convex: the line search then
    # asks the energy of the free DOFs to fall, which the residual norm may not along a good
    # step toward its one minimum.
    conservative = g.mu == 0.0

    def merit(delta_, w_, ev_, r_g_):
        if conservative:
            return cm.energy(ev_, w_) - float(loads[free] @ delta_[free])
        return _l2(r_g_, sc.inverse)

    def ring_step(accepted_rollers=None):
        # The ring step from the present state (ev, r_g, trust, held): (step, dw, limited).
        step_, dw_, du_, limited_ = joint_step(rollers, ev, r_g, free, sc.ring,
                                               RING_STEP_LIMITS * trust, locked=held[1],
                                               accepted=accepted_rollers)
        return step_, clip_to_ring(du_, dw_, NESTED_ROLLER_REACH, half_length=0.5 * g.l_we), \
            limited_

    w, ev, r_g, err, tight, held = ring_state(delta, w, 1.0)
    trust = 1.0
    history = [err]
    status = SolveStatus.MAX_ITERATIONS
    iteration = 0
    while True:
        if err < opts.tolerance:
            if tight or rough:
                status = SolveStatus.CONVERGED
                break
            if iteration >= opts.max_iterations:
                status = SolveStatus.ROLLERS_NOT_CONVERGED
                break
            iteration += 1
            w, ev, r_g, err, tight, held = ring_state(delta, w, 0.0)
            continue
        if iteration >= opts.max_iterations or (
                rough and iteration >= ROUGH_PATIENCE and err > ROUGH_PROGRESS * history[0]):
            status = SolveStatus.MAX_ITERATIONS     # (a rough start that creeps: give up)
            if not rough and err < opts.stall_tolerance:
                # Out of iterations below the stall tolerance: it stalled there, and the next
                # strategy would start over from far away.
                w, ev, r_g, err, tight, held = ring_state(delta, w, 0.0)
                if err < opts.stall_tolerance:
                    status = SolveStatus.CONVERGED_STALLED
            break
        ended = bounds.ended()
        if ended:
            status = ended                          # (TIME_LIMIT or EVALUATION_LIMIT)
            break
        iteration += 1
        step, dw, limited = ring_step()
        alpha = 1.0
        accepted = False
        here = merit(delta, w, ev, r_g)
        # Armijo: the decrease a full step promises, the energy's rate along it (-R_g . step)
        # or the residual norm itself.
        promised = max(float(r_g[free] @ step[free]), 0.0) if conservative else here
        halvings = ROUGH_HALVINGS if rough else RING_HALVINGS
        retry = err < STALL_BELOW and bool(held[0].any())
        for trial_number in range(halvings + FROZEN_RETRY_AFTER if retry else halvings):
            if retry and trial_number == FROZEN_RETRY_AFTER:
                step, dw, limited = ring_step(held[0])
                alpha = 1.0
                promised = max(float(r_g[free] @ step[free]), 0.0) if conservative else here
            trial = ring_state(delta + alpha * step, w + alpha * dw, err)
            there = merit(delta + alpha * step, trial[0], trial[1], trial[2])
            if there <= here - ARMIJO * alpha * promised:
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            if err < opts.stall_tolerance:
                w, ev, r_g, err, tight, held = ring_state(delta, w, 0.0)
                status = SolveStatus.CONVERGED_STALLED
                break
            # Take the smallest step anyway and shrink the trust region.
            trust = max(trust * 0.25, TRUST_MIN)
        delta = delta + alpha * step
        w, ev, r_g, err, tight, held = trial
        if accepted and alpha == 1.0 and limited:
            trust = min(trust * 2.0, TRUST_MAX)
        elif alpha < 1.0:
            trust = max(trust * 0.5, TRUST_MIN)
        history.append(err)
        if len(history) > STALL_SPAN and err < STALL_BELOW \
                and err > STALL_RATIO * history[-STALL_SPAN - 1] and err < opts.stall_tolerance:
            w, ev, r_g, err, tight, held = ring_state(delta, w, 0.0)
            if err < opts.stall_tolerance:
                status = SolveStatus.CONVERGED_STALLED
                break
    return Attempt(delta, w, status, iteration, roller_its, err, ev, min(history))


class _FlowState(NamedTuple):
    """A state of the pseudo-transient flow: ring, rollers, contacts, ring residual."""

    delta: np.ndarray
    w: np.ndarray
    ev: Evaluation
    r_g: np.ndarray
    err: float              # max scaled ring residual


def pseudo_transient(rollers: RollerSolver, loads, free, delta, w, target, opts: SolverOptions,
                     bounds) -> Attempt:
    """
    Pseudo-transient continuation of the ring, every roller balanced, finished by the fast path.

    The ring moves as if overdamped (d delta / d tau = R_g), by implicit steps
    (K_c - D / tau) d delta = -R_g with D the ring scale over RING_STEP_LIMITS: a short tau
    follows the unbalanced load, a long one is Newton's step. Where a mode of the ring is
    nearly without stiffness (a ring floating in its play on a few barely loaded rollers)
    Newton's step along it overshoots however it is searched, while this flow slides the
    ring along it. Every step is taken (no line search); tau grows after each that lowered
    the residual (docs/solver.md). From the lowest residual reached, the fast path finishes;
    where it fails from below the stall tolerance, that state has stalled. Returns an
    :class:`Attempt` (its counts include the flow's).
    """
    cm = rollers.contact
    sc = scales(rollers, loads, free)
    damping = sc.ring / RING_STEP_LIMITS
    unlimited = np.full(5, np.inf)
    roller_its = 0

    def balanced(delta_, w_) -> _FlowState:
        nonlocal roller_its
        w_, ev_, r_g_, err_, its = balanced_ring(rollers, loads, sc, delta_, w_,
                                                 opts.max_roller_iterations)
        roller_its += its
        return _FlowState(delta_, w_, ev_, r_g_, err_)

    spent0 = cm.evaluations
    state = best = balanced(delta, w)
    tau = PTC_TAU
    since = iteration = 0
    while state.err >= opts.tolerance and since < PTC_PATIENCE \
            and cm.evaluations - spent0 < PTC_EVALUATIONS and not bounds.ended():
        iteration += 1
        here = state
        accepted = accepted_rollers(rollers, here.ev, sc)
        for _ in range(PTC_RETRIES):
            step, d_w, du, _ = joint_step(rollers, here.ev, here.r_g, free, sc.ring, unlimited,
                                          accepted=accepted, damping=damping / tau)
            moved = here.delta + step
            state = balanced(moved, followed_rollers(rollers, here.ev, moved, here.w, du, d_w))
            if state.err < FAST_GROWTH * here.err:
                break
            tau *= 0.25
        if state.err < here.err:
            tau *= PTC_GROWTH
        if state.err < best.err:
            best, since = state, 0
        else:
            since += 1
    out = fast_newton(rollers, loads, free, best.delta, best.w, target, opts, best.ev)
    if not out.status.converged and best.err < opts.stall_tolerance:
        # (as the nested Newton's stall: docs/model.md, Convergence)
        out = Attempt(best.delta, best.w, SolveStatus.CONVERGED_STALLED, 0, 0, best.err, best.ev)
    return out._replace(iterations=out.iterations + iteration,
                        roller_iterations=out.roller_iterations + roller_its)


def _l2(r_g, inverse) -> float:
    return float(np.linalg.norm(r_g * inverse))
