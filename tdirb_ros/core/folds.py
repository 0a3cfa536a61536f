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
Pseudo-arc-length continuation of a one-parameter family of ring problems past its folds.

A continuation in a parameter t (docs/solver.md: the friction raised at a light load) ends
where its branch folds back: there the condensed tangent is singular and no nearby solution
exists at a larger t. Parametrised by its arc length instead, the solution curve passes the
fold and can come back to larger t (an S-shaped branch). Each point of the curve is found by
Newton on the ring's free DOFs and t together, with one more equation, the distance along the
tangent (Keller's bordered system), every roller balanced in each trial as in the nested
Newton (with the joint step of the fast path instead, rollers leaving contact on the way broke
the corrector). Units: N / mm / rad; t is dimensionless.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np

from .attempts import Bounds
from .linalg import max_abs
from .loadcase import SolverOptions
from .newton import (accepted_rollers, balanced_ring, FAST_GROWTH, FAST_HALVINGS, fast_newton,
                     followed_rollers, nested_newton, RING_STEP_LIMITS)
from .results import SolveStatus
from .ring import Attempt, condense, scales

# Step along the curve, in ring step limits (RING_STEP_LIMITS) and units of t together: the
# first, the largest and the smallest before giving up.
FIRST_ARC, MAX_ARC, MIN_ARC = 0.05, 1.0, 1e-4
# A point of the curve is found within this scaled ring residual (the end point is finished
# by the fast path to the case's own tolerance), in at most CORRECTOR_ITERATIONS: it
# converges linearly (~0.3 per iteration), so a tight tolerance only shortens the arcs.
CORRECTOR_TOLERANCE = 1e-5
CORRECTOR_ITERATIONS = 12
# The rollers of a trial are balanced in at most this many roller Newton iterations.
ROLLER_ITERATIONS = 50
# The parameter derivative is a forward difference over this step of t.
PARAMETER_STEP = 1e-6
# At most this many points of the curve, and this many whole-bearing evaluations, per
# continuation (those that reached the end took up to ~1 500; the rest wandered on).
MAX_POINTS = 400
MAX_EVALUATIONS = 2000
# A corrector move longer than this many arcs has left the neighbourhood the linearisation
# holds in (a nearly singular bordered system; it can send t hundreds of decades off): the
# arc is halved instead.
CORRECTOR_REACH = 4.0
# Where the arc has shrunk below MIN_ARC (a kink of the curve, where a roller enters or leaves
# contact), the continuation jumps ahead by JUMP_T in t with the fast path, halved up to
# JUMP_HALVINGS times, at most MAX_JUMPS times: past the kink a corrector converges again.
JUMP_T, JUMP_HALVINGS, MAX_JUMPS = 0.05, 3, 5
# A continuation that ended within NEAR_END of its end (in t) without the fast path finishing
# it gets a nested Newton of at most END_ITERATIONS there; from further off, or unbounded,
# those runs only spent work (docs/solver.md).
NEAR_END, END_ITERATIONS = 1e-2, 20


class _Point:
    """A point of the curve: ring and rollers, the parameter, the state and its residual."""

    def __init__(self, delta, w, t):
        self.delta, self.w, self.t = delta, w, t
        self.ev = self.r_g = None
        self.err = np.inf


def past_folds(rollers, family, free, start: Attempt, t_start: float, t_end: float, opts,
               bounds) -> Attempt:
    """
    Continue the solution ``start`` at ``t_start`` along its curve to ``t_end``.

    ``family(t)`` returns (loads (5,), a context manager under which the contact evaluates
    the problem at t); ``start.evaluation`` may be None (then evaluated at ``t_start``).
    Returns the attempt at ``t_end`` (the fast path's; within NEAR_END of it, where that keeps
    failing, a brief nested Newton's), or the last point reached with FAST_FAILED
    (``start`` itself where it is off the curve: its ring residual at ``t_start`` not under
    CORRECTOR_TOLERANCE); its iteration counts include the work along the curve.
    """
    spent = np.zeros(2, dtype=int)                        # ring and roller iterations
    cm = rollers.contact
    # (its own work bound, beside the solve's)
    own = Bounds(SolverOptions(max_evaluations=MAX_EVALUATIONS), lambda: cm.evaluations)
    sc = scales(rollers, family(t_start)[0], free)
    idx = np.flatnonzero(free)
    scale = np.append(RING_STEP_LIMITS[idx], 1.0)        # (free DOFs, t) in like units

    def on_curve(attempt, t):
        # The point of ``attempt`` at t, its ring residual evaluated (its contacts if unknown).
        point_ = _Point(attempt.delta, attempt.w, t)
        point_.ev = attempt.evaluation
        if point_.ev is None:
            with family(t)[1]:
                point_.ev = cm.evaluate(cm.rollers, cm.u(point_.delta) - point_.w, point_.w)
        _ring(rollers, family, point_, sc)
        return point_

    point = on_curve(start, t_start)
    if not point.err < CORRECTOR_TOLERANCE:
        return start._replace(status=SolveStatus.FAST_FAILED, evaluation=point.ev,
                              residual=point.err)
    tangent = None
    arc = FIRST_ARC

    def finished(delta, w, nested=False):
        # The fast path (or a brief nested Newton) at the end from (delta, w): its attempt
        # with all the work, or None.
        loads, context = family(t_end)
        with context:
            if nested:
                brief = dataclasses.replace(opts, max_iterations=END_ITERATIONS)
                out = nested_newton(rollers, loads, free, delta, w, brief, bounds)
            else:
                out = fast_newton(rollers, loads, free, delta, w, delta, opts)
        spent[:] += (out.iterations, out.roller_iterations)
        if not out.status.converged:
            return None
        return out._replace(iterations=int(spent[0]), roller_iterations=int(spent[1]))

    jumps = 0
    for _ in range(MAX_POINTS):
        # (below t = 0 the curve heads back to where the continuation began, not past a fold)
        if point.t < 0.0 or bounds.ended() or own.ended():
            break
        if arc < MIN_ARC:
            jumped = _jumped(rollers, family, free, point, t_end, opts, spent) \
                if jumps < MAX_JUMPS else None
            if jumped is None:
                break
            jumps += 1
            out, t = jumped
            if t >= t_end:
                return out._replace(iterations=int(spent[0]), roller_iterations=int(spent[1]))
            point, arc, tangent = on_curve(out, t), FIRST_ARC, None
            continue
        matrix, rates = _bordered(rollers, family, point, sc, idx)
        tangent = _tangent(matrix, scale, tangent)
        if point.t + arc * tangent[-1] >= t_end:
            # The end is within this step: the fast path from where the tangent meets it.
            ahead = (t_end - point.t) / tangent[-1]
            out = finished(*_predicted(rollers, point, rates, idx, ahead * tangent * scale))
            if out is not None:
                return out
            arc = 0.5 * ahead
            continue
        found = _corrected(rollers, family, point, rates, idx, sc, tangent, scale, arc, opts,
                           bounds, spent)
        if found is not None and found.t > t_end:
            # The corrector crossed the end: the fast path there from between the two points
            # (a point past the end would only head back to it, the same attempt each time).
            share = (t_end - point.t) / (found.t - point.t)
            out = finished(point.delta + share * (found.delta - point.delta),
                           point.w + share * (found.w - point.w))
            if out is not None:
                return out
            found = None
        if found is None:
            arc *= 0.5
        else:
            point, arc = found, min(2.0 * arc, MAX_ARC)
    if t_end - point.t <= NEAR_END:
        # The fast path at the end failed from every point, however close (a ring floating
        # on rollers at the load floor: its full steps overshoot): a brief nested Newton,
        # whose steps are searched, from the last point.
        out = finished(point.delta, point.w, nested=True)
        if out is not None:
            return out
    return start._replace(delta=point.delta, w=point.w, status=SolveStatus.FAST_FAILED,
                          evaluation=point.ev, iterations=int(spent[0]),
                          roller_iterations=int(spent[1]), residual=point.err)


def _jumped(rollers, family, free, point, t_end, opts, spent):
    """Solve by the fast path JUMP_T past ``point`` in t (halved when it fails): (attempt, t)."""
    step = min(JUMP_T, t_end - point.t)
    for _ in range(JUMP_HALVINGS + 1):
        loads, context = family(point.t + step)
        with context:
            out = fast_newton(rollers, loads, free, point.delta, point.w, point.delta, opts)
        spent[:] += (out.iterations, out.roller_iterations)
        if out.status.converged:
            return out, point.t + step
        step *= 0.5
    return None


def _ring(rollers, family, point, sc):
    loads, _ = family(point.t)
    point.r_g = loads + rollers.contact.ring_force(point.ev)
    point.err = max_abs(point.r_g * sc.inverse)


def _balanced(rollers, family, point, sc, spent):
    """Balance every roller at the point's ring motion and parameter; returns the point."""
    loads, context = family(point.t)
    with context:
        point.w, point.ev, point.r_g, point.err, its = balanced_ring(
            rollers, loads, sc, point.delta, point.w, ROLLER_ITERATIONS)
    spent[1] += its
    return point


def _bordered(rollers, family, point, sc, idx):
    """
    Linearise at ``point``.

    Returns the (k, k+1) matrix [K_c  -c] of the free DOFs and t, and what the rollers' step
    needs: the condensed right-hand side, x of :func:`.ring.condense` and A^-1 dR_w/dt.
    """
    cm = rollers.contact
    loads, context = family(point.t + PARAMETER_STEP)
    with context:
        shifted = cm.evaluate(cm.rollers, cm.u(point.delta) - point.w, point.w, jacobian=False)
    b = (shifted.r - point.ev.r) / PARAMETER_STEP
    g_t = (loads + cm.ring_force(shifted) - point.r_g) / PARAMETER_STEP
    k_c, condensed_r, x = condense(rollers, point.ev, accepted_rollers(rollers, point.ev, sc))
    # Every loaded roller answers the parameter, balanced or not (``accepted`` only keeps a
    # balanced roller's residual out of the right-hand side).
    load = point.ev.q_i + point.ev.q_o + point.ev.q_f
    _, condensed_b, x_b = condense(rollers, SimpleNamespace(a=point.ev.a, p=point.ev.p, r=b),
                                   load < sc.load_floor)
    matrix = np.concatenate([k_c[np.ix_(idx, idx)], -(condensed_b - g_t)[idx, None]], axis=1)
    return matrix, (condensed_r - point.r_g, x, x_b[:, :, 5])


def _tangent(matrix, scale, previous):
    """Return the unit null vector of ``matrix`` (scaled units), turned like ``previous``."""
    v = np.linalg.svd(matrix * scale)[2][-1]
    reference = previous if previous is not None else np.append(np.zeros(v.size - 1), 1.0)
    return v if v @ reference >= 0.0 else -v


def _predicted(rollers, point, rates, idx, move):
    """Return ring and rollers moved by ``move`` (free DOFs, t) along the linearisation."""
    _, x, x_b = rates
    step = np.zeros(6)
    step[idx] = move[:-1]
    step[5] = 1.0
    d_w = -(x @ step) - x_b * move[-1]
    delta = point.delta + step[:5]
    return delta, followed_rollers(rollers, point.ev, delta, point.w,
                                   rollers.contact.u(step[:5]), d_w)


def _corrected(rollers, family, point, rates, idx, sc, tangent, scale, arc, opts, bounds, spent):
    """Return the point of the curve at ``arc`` along ``tangent`` from ``point``, or None."""
    aim = np.append(point.delta[idx], point.t) / scale + arc * tangent
    delta, w = _predicted(rollers, point, rates, idx, arc * tangent * scale)
    trial = _balanced(rollers, family, _Point(delta, w, point.t + arc * tangent[-1]), sc,
                      spent)
    for _ in range(CORRECTOR_ITERATIONS):
        if trial.err < CORRECTOR_TOLERANCE:
            return trial
        if bounds.ended():
            return None
        spent[0] += 1
        matrix, rates = _bordered(rollers, family, trial, sc, idx)
        here = np.append(trial.delta[idx], trial.t) / scale
        try:
            move = np.linalg.solve(np.vstack([matrix, tangent / scale]),
                                   np.append(rates[0][idx], (aim - here) @ tangent))
        except np.linalg.LinAlgError:
            return None
        if not np.linalg.norm(move / scale) <= CORRECTOR_REACH * arc:    # (NaN too)
            return None
        # Shorter while the ring residual grows more than FAST_GROWTH times (a roller entering
        # or leaving contact makes the full step overshoot), as in the fast path.
        for halving in range(FAST_HALVINGS + 1):
            share = 0.5 ** halving
            delta, w = _predicted(rollers, trial, rates, idx, share * move)
            step = _balanced(rollers, family, _Point(delta, w, trial.t + share * move[-1]), sc,
                             spent)
            if step.err <= FAST_GROWTH * trial.err:
                break
        trial = step
    return None
