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
Light loads (below LIGHT_LOAD): the strategies that carry a solve to them.

Under a light load few rollers touch, barely, and with play the ring floats in it; the friction
law then has several equilibria on branches that fold (docs/model.md, known limits). A warm
start with play is carried from the case before; from cold, without friction,
:func:`from_rigid_stop` starts where a rigid ring would rest in its play, and with it two
continuations reach them from a state the cold strategies find (docs/solver.md, strategies
2a-3a):

* :func:`carried_warm` - a warm start with play: from the case before, the load in steps;
* :func:`friction_raised` - from the frictionless equilibrium (a twin model), the friction
  taken at once, by a pseudo-transient flow, or raised to the case's own (its loads on a
  small detour), past the folds of its branch where needed;
* :func:`lowered_load` - from the same case at :func:`start_load`, the load lowered.

All take the :class:`~.solver.BearingModel` whose solve they serve; the continuations use its
play and hand-off strategies.
"""

from __future__ import annotations

import math

import numpy as np

from .attempts import in_steps
from .folds import past_folds
from .newton import fast_newton, nested_newton, PERSISTENT_FREEZE_BELOW, pseudo_transient, \
    STALL_BELOW
from .ring import cold_start, load_measure, rigid_stop, scales

# A load below this (N; the largest of |F| and |M| / r_C) is first solved at a heavier one and
# then lowered: from cold, light loads creep (BENCHMARKS.md).
LIGHT_LOAD = 10e3
# Without play the heavier load is this (with play see STRIBECK_SHARE): above the light load,
# where the friction law is the paper's (the shortest tails of 10-30 kN: docs/solver.md).
START_LOAD = 20e3
# With play the start is heavier, where the play is small beside the elastic approach (taking
# up the play from 10 kN was most of a light load's work): the load of Z / STRIBECK_SHARE
# rollers (Stribeck's peak-load share of a radially loaded roller bearing) each at
# PLAY_START_APPROACH_MM along its whole length, about the approach under the heavy loads of
# the sweeps (0.7 MN for the paper bearing; a small bearing keeps 10 kN).
STRIBECK_SHARE = 5.0
PLAY_START_APPROACH_MM = 0.01
# Where the start load itself defeats the cold strategies, this many times it is tried.
HEAVIER_START = 2.0
# Lowering that load: the smallest step still tried, in decades. Small: with play the
# friction-held branch can be steep (the ring sliding ~100 um per 2.5 % of load; docs/model.md).
MIN_DECADE_STEP = 1.0 / 256.0
# The friction of a light load with play is raised from a mobilisation load this many decades
# above its own (each roller's friction then under 3 mu Q / (10^3 Q_m) of its load: barely
# off the frictionless state it starts from).
FRICTION_RAISE_DECADES = 3.0
# On its way the raise's load is off the case's by this share of F_ref (F_ref r_C for the
# moments) along this direction (any not special to the bearing): a path through loads of its
# own passes the points where branches of the raise cross (a bordered matrix with two null
# directions, where the continuation stops), as a perturbed homotopy does (Chow,
# Mallet-Paret & Yorke, 1978). Small: it need only make the path generic.
DETOUR_SHARE = 1.4e-4
DETOUR_DIRECTION = np.array([0.146, -0.153, 0.744, 0.122, -0.622])
# A warm light load with play that the fast path cannot reach from the case before is carried
# there in steps of the load: the first a quarter of the way, the smallest 1/64 (1/256 gave the
# same median on the light walk at 100 um: BENCHMARKS.md history).
CARRY_FIRST_STEP = 0.25
CARRY_MIN_STEP = 1.0 / 64.0


def own_friction(model, loads, free):
    """Evaluate with the light-load friction mobilisation of ``loads`` themselves (a block)."""
    f_ref = scales(model.rollers, loads, free).f_ref
    return model.contact.mobilised_friction(model.contact.light_load_mobilisation(f_ref))


def start_load(geometry) -> float:
    """Return the load [N] a light case is first solved at (then lowered): see START_LOAD."""
    if geometry.clearance <= 0.0:
        return START_LOAD
    roller = geometry.c_slice * geometry.dl * geometry.n_slices \
        * PLAY_START_APPROACH_MM ** (10.0 / 9.0)                  # q = c dl d^(10/9), Eq. (12)
    return max(LIGHT_LOAD, geometry.n_total / STRIBECK_SHARE * roller)


def from_rigid_stop(model, loads, free, prescribed, target, opts, bounds, log):
    """
    Solve a light load with play and without friction from where a rigid bearing would rest.

    Without friction such a load puts the ring at the rigid stop of its play plus the elastic
    approach (check C11). :func:`.ring.rigid_stop` finds that stop by a linear program, and the
    pseudo-transient flow takes the ring on to its elastic equilibrium (Newton's steps there
    overshoot along the modes of a ring held by a few barely loaded rollers). Returns the
    attempt (in ``log``), or None where the program has no optimum.
    """
    stop = rigid_stop(model.rollers, loads, free, prescribed)
    if stop is None:
        return None
    delta, w = stop
    return log.add(pseudo_transient(model.rollers, loads, free, delta, w, target, opts, bounds))


def carried_warm(model, cache, loads, free, start, target, opts, bounds, log):
    """
    Solve a warm light load with play by carrying the case before (``cache``) to it in steps.

    With play, light loads are often held by a ring tilted across its play, a state that moves
    steeply with the load (docs/model.md): the fast path's one jump from the case before
    misses it, and the cold strategies take hundreds of evaluations or more. Here the loads
    (and the prescriptions) go from the case before to this one in adaptive steps
    (:func:`.attempts.in_steps`, secant predictor), each a fast solve with the friction
    mobilisation of its own load, from ``start`` (that case's attempt). Returns the attempt
    at the case (in ``log``) or None.
    """
    before, before_target = cache.loads, cache.delta

    def carry(prev, _, to):
        step_loads = before + to * (loads - before)
        with own_friction(model, step_loads, free):
            return fast_newton(model.rollers, step_loads, free, prev.delta, prev.w,
                               before_target + to * (target - before_target), opts)

    out, done = in_steps(start, 1.0, CARRY_MIN_STEP, carry, log, bounds,
                         first=CARRY_FIRST_STEP, secant=True)
    return log.add(out) if done == 1.0 else None


def friction_raised(model, case, loads, free, target, q_m, opts, bounds, log):
    """
    Solve a light load without raceway friction, then raise the friction to its own.

    With play, light loads have several equilibria where the friction holds a few
    rollers (docs/model.md), on branches that slide steeply or fold: a lowering from a
    heavier load often ends at such a fold. Without friction (solved by a twin model) the
    ring goes where its play lets it; from there the fast path takes the friction at once,
    else the ring flows to it (:func:`.newton.pseudo_transient`: a ring floating on a few
    barely loaded rollers has a mode almost without stiffness, along which Newton's steps
    overshoot), else the friction comes in as the
    mobilisation load falls from FRICTION_RAISE_DECADES above the case's ``q_m``, each
    step a warm fast solve from the secant prediction, halved when it fails; where that
    branch folds back too, along its curve past the fold (:func:`.folds.past_folds`).
    Returns (the converged attempt at ``q_m`` (in ``log``) or None, the frictionless
    result when it converged, else None, and whether the first step failed: then
    :func:`friction_raised_again` may begin once more from that result).
    """
    twin = model.frictionless_twin()
    left = bounds.left(opts)
    if left is None:
        return None, None, False
    evaluated0 = twin.contact.evaluated_rollers
    plain = twin.solve(case, options=left)
    model.contact.evaluated_rollers += twin.contact.evaluated_rollers - evaluated0
    log.spent += (plain.iterations, plain.roller_iterations)
    if not plain.converged:
        return None, None, False
    out = fast_newton(model.rollers, loads, free, plain.state.delta, plain.state.w, target,
                      opts)
    if log.add(out).status.converged:
        return out, plain, False
    out = pseudo_transient(model.rollers, loads, free, plain.state.delta, plain.state.w, target,
                           opts, bounds)
    if log.add(out).status.converged:
        return out, plain, False
    family = raise_family(model, loads, q_m)
    step = _raise_step(model, family, free, target, opts)
    out = step(plain.state, 0.0, 0.0)
    log.count(out)
    if not out.status.converged:
        return None, plain, True
    return _raised_on(model, family, step, free, out, opts, bounds, log), plain, False


def friction_raised_again(model, plain, loads, free, target, q_m, opts, bounds, log):
    """
    Raise the friction as :func:`friction_raised` does, from ``plain``, its first step searched.

    For a raise whose first step failed: a ring floating in its play can have almost no
    stiffness along the push of even that little friction, and the fast path's full steps
    overshoot, so that step is taken by the nested Newton. Returns the converged attempt at
    ``q_m`` (in ``log``) or None.
    """
    family = raise_family(model, loads, q_m)
    with family(0.0)[1]:
        out = nested_newton(model.rollers, loads, free, plain.state.delta, plain.state.w,
                            opts, bounds, PERSISTENT_FREEZE_BELOW)
        if not out.status.converged and out.residual < STALL_BELOW:
            log.count(out)
            out = fast_newton(model.rollers, loads, free, out.delta, out.w, target, opts,
                              out.evaluation)
    log.count(out)
    if not out.status.converged:
        return None
    return _raised_on(model, family, _raise_step(model, family, free, target, opts), free,
                      out, opts, bounds, log)


def _raise_step(model, family, free, target, opts):
    # One step of the raise: the fast path from ``prev`` with the friction raised to ``to``.
    def step(prev, _, to):
        loads, friction = family(to)
        with friction:
            return fast_newton(model.rollers, loads, free, prev.delta, prev.w, target, opts)
    return step


def _raised_on(model, family, step, free, out, opts, bounds, log):
    # The raise from its first step ``out`` (at t = 0) to the case's own friction, in steps,
    # past a fold of its branch where there is one: the converged attempt (in ``log``) or None.
    out, done = in_steps(out, FRICTION_RAISE_DECADES, MIN_DECADE_STEP, step, log, bounds,
                         secant=True)
    if done < FRICTION_RAISE_DECADES:
        # Its branch folds back short of the case's own friction: along the curve past it.
        out = past_folds(model.rollers, family, free, out, done, FRICTION_RAISE_DECADES,
                         opts, bounds)
        if not out.status.converged:
            log.count(out)
            return None
    return log.add(out)


def raise_family(model, loads, q_m):
    """
    Return the raise's family: t -> (loads, the friction raised by t decades).

    At t = 0 the mobilisation load is FRICTION_RAISE_DECADES above ``q_m``; at t =
    FRICTION_RAISE_DECADES it is the case's own. On the way, not at either end, the loads
    are off the case's by up to DETOUR_SHARE of the ring scale along DETOUR_DIRECTION, most
    halfway.
    """
    total = FRICTION_RAISE_DECADES
    sc = scales(model.rollers, loads, np.ones(5, dtype=bool))
    detour = DETOUR_SHARE * sc.ring * DETOUR_DIRECTION

    def family(t):
        bulge = 4.0 * t * (total - t) / (total * total)     # 0 at both ends, exactly
        return loads + bulge * detour, model.contact.mobilised_friction(
            q_m * 10.0 ** (total - t))
    return family


def lowered_load(model, loads, free, prescribed, target, opts, bounds, log, brief, handoff):
    """
    Solve a light load from a heavier one in the same direction (the start), lowered.

    Under a light load few rollers touch, barely (with play the ring floats in it), and
    the cold strategies creep. At :func:`start_load` (failing that, HEAVIER_START times it)
    the case is robust; from its solution the load goes down
    in steps of up to a decade (halved when one fails), each a warm fast solve with the
    friction mobilisation of its own load. Without play a step the fast path cannot take
    gets, before it is halved, the pseudo-transient flow from the same start
    (:func:`.newton.pseudo_transient`), then a rough nested run from that start and the fast
    path from where it ends (a full nested run there took seconds of roller work); a start already
    within the rough tolerance gets a brief nested Newton instead. (With play those runs creep:
    measured 7 -> 27 failures in 40 light cases at 10 um.) With play and without friction
    (the frictionless twin, frictionless presets) such a step gets the flow only; with play
    and friction none of these (the flow there traded the rescues of the curve past the fold
    for as many others). ``brief``: the options of those
    brief nested runs; ``handoff``: the ring residual at which the start and the rough runs
    hand over to the fast path. Returns (the attempt at the load itself or None, the attempt
    at the lowest load reached or None, and where the steps ended short, a function that
    continues from there along the curve past its fold (:func:`.folds.past_folds`) and
    returns that attempt, else None).
    """
    factor = start_load(model.geometry) / load_measure(loads, model.geometry.r_c)
    for start in (factor, HEAVIER_START * factor):
        with own_friction(model, loads * start, free):
            if model.geometry.clearance > 0.0:
                # (the start of a lowering hands over later: with PLAY_HANDOFF a
                # moment of 1 kN m at 100 um took 305 evaluations instead of 111)
                out, _ = model._open_play(loads * start, free, prescribed, target, opts,
                                          bounds, log, handoff)
            else:
                out, _ = model._cold_handoff(loads * start, free, *cold_start(
                    model.rollers, loads * start, free, prescribed), opts, bounds, handoff)
                log.count(out)
                out = out if out.status.converged else None
        if out is not None:
            break
    if out is None:
        return None, None, None
    decades = math.log10(start)

    def lower(prev, _, to):
        scale = 10.0 ** (decades - to) if to < decades else 1.0
        with own_friction(model, loads * scale, free):
            out = fast_newton(model.rollers, loads * scale, free, prev.delta, prev.w,
                              target, opts)
            play = model.geometry.clearance > 0.0
            if out.status.converged or (play and model.geometry.mu > 0.0):
                return out
            log.count(out)
            flow = pseudo_transient(model.rollers, loads * scale, free, prev.delta, prev.w,
                                    target, opts, bounds)
            if flow.status.converged or play:
                return flow
            log.count(flow)
            rough = model._rough(loads * scale, free, prev.delta, prev.w, brief, bounds,
                                 handoff)
            if not rough.status.converged:      # (a nested run from here would creep)
                return rough
            log.count(rough)
            if rough.iterations:
                return fast_newton(model.rollers, loads * scale, free, rough.delta, rough.w,
                                   target, opts, rough.evaluation)
            return nested_newton(model.rollers, loads * scale, free, prev.delta, prev.w,
                                 brief, bounds, PERSISTENT_FREEZE_BELOW)

    out, lowered = in_steps(out, decades, MIN_DECADE_STEP, lower, log, bounds)
    if lowered == decades:
        return out, out, None

    def onward():
        # Along the lowering's curve past the fold where its steps ended (the load the
        # parameter, its own friction mobilisation at each).
        def family(t):
            scale = 10.0 ** (decades - t) if t < decades else 1.0
            return loads * scale, own_friction(model, loads * scale, free)
        past = past_folds(model.rollers, family, free, out, lowered, decades, opts, bounds)
        log.count(past)
        return past

    return None, out, onward
