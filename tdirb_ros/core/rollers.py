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
The rollers' own equilibrium, and the devices that rollers at the edge of the load zone need.

A damped Newton balances every roller at once for a given ring motion (docs/solver.md).

Each roller has three unknowns w = (radial, axial, tilt) and three equations R_w(w) = 0 (S-12).
In the middle of the load zone a plain Newton step converges in a few iterations. At the edge
it does not, for reasons of the model itself, and each device below answers one of them:

* :meth:`RollerSolver.rest_pose` - a roller touching one raceway or none has no stiffness in
  the direction it would need to move; it waits in a pose where it will enter contact cleanly.
* :meth:`RollerSolver.rib_seat` - a loaded roller off its rib has no axial stiffness at all; it
  is moved onto the rib with the rib load a balanced roller carries.
* :meth:`RollerSolver.couple_out_of_reach` - the friction law asks a moment 2 mu h_D Q of the
  raceway slices; a light roller whose contact is too short cannot give it, so its tilt is held.
* :meth:`RollerSolver.ray_steps` - a light roller touching one ring only is thrown deep into
  both by its Newton step; it goes to where its work along the step turns instead.

Units: N / mm / rad.
"""

from __future__ import annotations

import math

import numpy as np

from .contact import ContactModel, Evaluation, RollerSet
from .geometry import Geometry, rest_pose_map
from .linalg import solve_batched

# Roller step limits of one Newton step: translation [mm] and tilt [rad] (the model's
# inner step limit; a larger step jumps over the narrow contact band of a lightly loaded roller).
ROLLER_STEP_MM = 0.02
ROLLER_STEP_RAD = 5e-4
# A roller whose full step was cut by the limit may take up to this many times the limit next.
ROLLER_TRUST_MAX = 64.0
# Armijo halvings of a roller step before the roller tries its fallback direction, and as many
# again before it is frozen at the slicing limit (fewer left edge rollers unconverged).
MAX_HALVINGS = 12
# Iterations before a crawling roller's tilt is held (with ``lock_crawling``): the first steps
# of a roller after a ring step are allowed to be slow.
CRAWL_AFTER = 5
# A roller crawls when an iteration leaves more than this share of its residual.
CRAWL_RATIO = 0.5
# Armijo sufficient-decrease factor of the roller and ring line searches.
ARMIJO = 1e-4
# Balancing a held tilt: roller iterations per trial tilt, doublings of the search for a
# bracket (from 1/16 of the tilt step limit up to 256 times it) and false-position steps.
BALANCE_ITERATIONS = 30
TILT_DOUBLINGS = 13
TILT_SEARCH_STEPS = 40
# A roller lighter than this [N] whose full step overshoots goes straight to the turn of its
# work along the step (the stalled edge rollers carry ~0.2 N; at every load the bisections
# cost 17 % more evaluations over the main sweeps for nothing).
RAY_BELOW_N = 1.0
# Bisections of that step, and the share of its length the point may end off.
RAY_BISECTIONS = 40
RAY_TOLERANCE = 1e-3
# Re-solves of the active-set step before its predicted contact set must have settled.
ACTIVE_SET_SOLVES = 4


class RollerSolver:
    """Roller equilibrium of one bearing: error measures, edge devices, the roller Newton."""

    def __init__(self, contact: ContactModel):
        g = contact.geometry
        self.contact = contact
        self.geometry = g
        self.scale = np.array([1.0, 1.0, 2.0 / g.l_we])      # scaled roller norm (N, N, N mm)
        self.scale_held = self.scale * [1.0, 1.0, 0.0]       # tilt held: forces only
        self.pose_map, self.pose_offset = rest_pose_map(g)
        self.axis = np.zeros((g.n_total, 3))                  # e_zeta, to the large end
        self.axis[:, 0] = math.sin(g.alpha_m)
        self.axis[:, 1] = -g.sign * math.cos(g.alpha_m)
        self.flange_ratio = _flange_ratio(g)

    # ------------------------------------------------------------------ measures
    def error(self, ev: Evaluation, locked=None):
        """
        Scaled roller residual, min of with and without regularisation, (n,).

        Rollers in ``locked`` (n,) bool have their tilt held: only their forces count.
        """
        scale = self.scale
        if locked is not None and locked.any():
            scale = np.where(locked[:, None, None], self.scale_held, scale)
        a = np.abs(ev.residuals * scale)
        # Column by column: a reduction along an axis of 3 costs twice these two ufuncs.
        largest = np.maximum(np.maximum(a[:, :, 0], a[:, :, 1]), a[:, :, 2])
        return np.minimum(largest[:, 0], largest[:, 1])

    def merit(self, r, locked):
        """Scaled squared roller residual; a held tilt's moment does not count."""
        scaled = (r * self.scale) ** 2
        scaled[locked, 2] = 0.0
        return scaled.sum(axis=1)

    def held_moment(self, ev: Evaluation, locked) -> float:
        """Return the summed moment residual of the tilt-held rollers over r_C, as N."""
        return float(np.abs(ev.r[locked, 2]).sum()) / self.geometry.r_c if locked.any() else 0.0

    # ------------------------------------------------------------------ edge devices
    def rest_pose(self, u):
        """
        Pose of every roller for the inner-ring motion u when nothing loads it, (n, 3).

        The rib just touches the large end, the roller sits midway between the raceways and
        its tilt is half the ring's. Any pose without contact is an equilibrium (up to the
        vanishing regularisation); in this one a roller enters the load zone already at its
        rib instead of sliding there over many damped Newton steps.
        """
        return (self.pose_map @ u[:, :, None])[:, :, 0] + self.pose_offset

    def rib_seat(self, idx, u, w, q_o):
        """
        Move the loaded rollers ``idx`` along their axis onto the rib, (k, 3) new w.

        Without rib contact a roller has no axial stiffness and Newton cannot find the rib.
        The seat is the rib approach that carries Q_f = (Q_f / Q_o) Q_o of a balanced roller
        (the first two rows of S-12), for the roller's present outer load.
        """
        g = self.geometry
        seat = (self.flange_ratio[idx] * q_o / g.c_f) ** (2.0 / 3.0)
        d_f = np.einsum('ij,ij->i', u - w, self.contact.rollers.b_f[idx]) - g.flange_gap
        return w + ((seat - d_f) / math.cos(g.mu0))[:, None] * self.axis[idx]

    def couple_out_of_reach(self, ev: Evaluation, idx):
        """
        Whether rollers ``idx`` lack a moment equilibrium at their present contact (k,) bool.

        With Q_i ~ Q_o = Q, the moment row of S-12 asks M_o - M_i ~ 2 mu h_D Q of the raceway
        slices; those can give at most Q times the span between the outermost loaded slices.
        A roller whose contact spans less cannot balance the friction couple: its tilt is held
        instead. Without friction every roller can balance; with the light-load friction
        mobilisation mu is the share its load mobilises.
        """
        g = self.geometry
        loaded = (ev.slices[idx] > 0.0).any(axis=1)                      # (k, n_s)
        span = np.where(loaded, g.s_k, -np.inf).max(axis=1) \
            - np.where(loaded, g.s_k, np.inf).min(axis=1)
        mobilised = np.minimum(self.contact.mobilised(ev.q_i[idx]),
                               self.contact.mobilised(ev.q_o[idx]))
        return span < 2.0 * g.mu * mobilised * g.h_d

    def crawling(self, ev: Evaluation, candidates, err, previous):
        """
        Which of the ``candidates`` (n,) bool crawl without a moment equilibrium in reach.

        A roller crawls when its residual ``err`` kept more than CRAWL_RATIO of ``previous``
        (both (n,)); one whose couple is out of reach too (:meth:`couple_out_of_reach`) would
        crawl for every iteration it is given: its tilt is to be held. Returns (n,) bool.
        """
        crawl = candidates & (err > CRAWL_RATIO * previous)
        if crawl.any():
            crawl[crawl] = self.couple_out_of_reach(ev, np.nonzero(crawl)[0])
        return crawl

    # ------------------------------------------------------------------ roller Newton
    def equilibrate(self, u, w, tol, max_iterations, load_floor=0.0, frozen=None,
                    locked=None, lock_below=0.0, rs=None, lock_crawling=False):
        """
        Damped Newton on all rollers at once for a fixed ring motion u.

        Each roller has its own step limit, starting at ROLLER_STEP_MM / ROLLER_STEP_RAD and
        doubling (up to ROLLER_TRUST_MAX times) after every full step that the limit cut,
        halving after a backtracked one; a roller far from equilibrium (e.g. after a large ring
        step) then needs a few iterations instead of dozens. Rollers whose total contact load
        is below ``max(10 tol, load_floor)`` [N] are accepted as they are ("barely touching").

        A roller lighter than RAY_BELOW_N whose full step overshoots goes to the turn of its
        work along the step (:meth:`ray_steps`) instead of halving.
        When no descent is found along the Newton direction, a roller lighter than
        ``lock_below`` [N] gets its tilt held (``locked``: no moment equilibrium in reach) and
        only its forces are balanced; a heavier one tries the active-set direction. With
        ``lock_crawling``, a roller of any load whose residual falls by less than half per
        iteration (from CRAWL_AFTER on) and whose couple is out of reach gets its tilt held
        too, as in the fast path: it would crawl for every iteration it is given. Rollers in
        ``frozen`` (n,) bool are left where they are; rollers on which no descent is found
        either way are added to it.

        ``rs`` is the roller set of ``u`` and ``w`` (default: every roller).

        Returns (w, ev, ok, frozen, locked, iterations): ``ok`` is False when some roller hit
        the iteration cap; ``ev`` holds tangents at the returned w.
        """
        cm = self.contact
        n = w.shape[0]
        frozen = np.zeros(n, dtype=bool) if frozen is None else frozen.copy()
        locked = np.zeros(n, dtype=bool) if locked is None else locked.copy()
        floor = max(10.0 * tol, load_floor)
        rs = cm.rollers if rs is None else rs
        w = w.copy()
        ev = cm.evaluate(rs, u - w, w)
        trust = np.ones(n)
        previous = None
        for it in range(max_iterations):
            err = self.error(ev, locked)
            load = ev.q_i + ev.q_o + ev.q_f
            active = (err > tol) & (load >= floor) & ~frozen
            if lock_crawling and it >= CRAWL_AFTER:
                crawling = self.crawling(ev, active & ~locked, err, previous)
                if crawling.any():
                    locked |= crawling
                    err = self.error(ev, locked)
                    active = (err > tol) & (load >= floor) & ~frozen
            previous = err
            if not active.any():
                return w, ev, True, frozen, locked, it
            idx = np.nonzero(active)[0]
            step, limited = roller_step(ev.a[idx], ev.r[idx], locked[idx], trust[idx])
            merit0 = self.merit(ev.r[idx], locked[idx])
            sub_rs = rs.subset(idx)
            alpha = np.ones(idx.size)
            pending = np.ones(idx.size, dtype=bool)
            fallback = False
            for halving in range(2 * MAX_HALVINGS + 2):   # Armijo, factor 1/2
                p_idx = np.nonzero(pending)[0]
                w_try = w[idx[p_idx]] + alpha[p_idx, None] * step[p_idx]
                rs_try = sub_rs if p_idx.size == idx.size else sub_rs.subset(p_idx)
                ev_try = cm.evaluate(rs_try, u[idx[p_idx]] - w_try, w_try)
                merit = self.merit(ev_try.r, locked[idx[p_idx]])
                ok = merit <= (1.0 - ARMIJO * alpha[p_idx]) * merit0[p_idx]
                take = idx[p_idx[ok]]
                w[take] = w_try[ok]
                ev.take(take, ev_try.subset(ok))
                pending[p_idx[ok]] = False
                if halving == 0 and pending.any():
                    self.ray_steps(rs, u, w, ev, idx, pending, step, alpha, locked, load,
                                   ev_try.r[~ok])
                if not pending.any():
                    break
                if halving == MAX_HALVINGS and not fallback:
                    fallback = True
                    stuck = idx[pending]
                    light = (load[stuck] < lock_below) & ~locked[stuck]
                    if light.any():
                        light[light] = self.couple_out_of_reach(ev, stuck[light])
                    if light.any():
                        # Hold the tilt of light rollers and balance their forces only.
                        locked[stuck[light]] = True
                        where = np.nonzero(pending)[0][light]
                        step[where] = roller_step(ev.a[stuck[light]], ev.r[stuck[light]],
                                                  locked[stuck[light]], trust[stuck[light]])[0]
                        merit0[where] = self.merit(ev.r[stuck[light]], locked[stuck[light]])
                    if (~light).any():
                        # No descent along the Newton direction: the tangent model misses
                        # slices that the step closes (stiffness delta^(1/9) is 0 at contact)
                        # or opens. Re-solve with the contact set the step predicts.
                        heavy = stuck[~light]
                        step[np.nonzero(pending)[0][~light]] = self.active_set_direction(
                            rs.subset(heavy), u[heavy], w[heavy], ev.a[heavy], ev.r[heavy])
                    alpha[pending] = 1.0
                    continue
                if halving == 2 * MAX_HALVINGS + 1:
                    # No descent either way: the roller's contact is narrower than a slice and
                    # it rocks between slices. Leave it where it is for the rest of this solve.
                    frozen[idx[pending]] = True
                    break
                alpha[pending] *= 0.5
            grow = limited & (alpha == 1.0)
            trust[idx[grow]] = np.minimum(trust[idx[grow]] * 2.0, ROLLER_TRUST_MAX)
            shrink = alpha < 1.0
            trust[idx[shrink]] = np.maximum(trust[idx[shrink]] * 0.5, 1.0)
        err = self.error(ev, locked)
        active = (err > tol) & (ev.q_i + ev.q_o + ev.q_f >= floor) & ~frozen
        return w, ev, not active.any(), frozen, locked, max_iterations

    def ray_steps(self, rs: RollerSet, u, w, ev: Evaluation, idx, pending, step, alpha,
                  locked, load, r_full):
        """
        Send light rollers whose full step overshoots to where their work along it turns.

        A light roller touching one ring only has a nearly singular tangent: its step throws it
        deep into both raceways (kilonewtons for a roller of 0.2 N) and the residual falls only
        for steps too short to reach the other ring, so halvings freeze it. Without friction
        its equilibrium is the least potential energy, and ``r . step`` is minus the energy's
        slope along the step; with friction there is no potential, but below about 1 N the
        mobilised friction of a light bearing load is a small share of the roller's load
        (docs/model.md). Where ``r . step`` turns within the full step (``r_full``: the
        residuals there of the pending rollers), the roller goes to the turn (bisection, to
        RAY_TOLERANCE of the step). Updates ``w``, ``ev``, ``pending`` and ``alpha`` (the
        share of the step taken) in place.
        """
        p_idx = np.nonzero(pending)[0]
        at = idx[p_idx]
        rows, tilt = step[p_idx], ~locked[at]           # each pending roller's own step row

        def slope(r, d, tilt):
            return r[:, 0] * d[:, 0] + r[:, 1] * d[:, 1] + tilt * r[:, 2] * d[:, 2]

        k = np.nonzero((load[at] < RAY_BELOW_N)
                       & (slope(ev.r[at], rows, tilt) * slope(r_full, rows, tilt) < 0.0))[0]
        if k.size == 0:
            return
        sel, rows, tilt = at[k], rows[k], tilt[k]
        sub_rs, s0 = rs.subset(sel), slope(ev.r[sel], rows, tilt)
        lo, hi = np.zeros(k.size), np.ones(k.size)
        for _ in range(RAY_BISECTIONS):
            mid = 0.5 * (lo + hi)
            w_mid = w[sel] + mid[:, None] * rows
            s_mid = slope(self.contact.evaluate(sub_rs, u[sel] - w_mid, w_mid).r, rows, tilt)
            before = np.sign(s_mid) == np.sign(s0)
            lo, hi = np.where(before, mid, lo), np.where(before, hi, mid)
            if (hi - lo <= RAY_TOLERANCE * hi).all():
                break
        w[sel] += hi[:, None] * rows
        ev.take(sel, self.contact.evaluate(sub_rs, u[sel] - w[sel], w[sel]))
        pending[p_idx[k]] = False
        alpha[p_idx[k]] = hi

    def balance_held_tilts(self, idx, u, w, tol, moment_tol):
        """
        Find the tilt at which rollers ``idx``, whose tilt is held, balance their moment too.

        Such a roller's moment changes sign in a narrow window of tilt where a raceway contact
        moves from one slice to the next (two slices loaded); Newton steps jump over it. A
        bracketing search on the tilt does not: at each trial tilt the forces are balanced
        (the tilt held) and the moment residual is read, until it is below ``moment_tol``
        [N mm]. Returns (w (k, 3), ev) of the best tilt found for each roller.
        """
        rs = self.contact.rollers.subset(idx)
        held = np.ones(idx.size, dtype=bool)

        def moment(tilt, w_in):
            w_t = w_in.copy()
            w_t[:, 2] = tilt
            w_t, ev, _, _, _, _ = self.equilibrate(u, w_t, tol, BALANCE_ITERATIONS,
                                                   locked=held, rs=rs)
            return w_t, ev, ev.r[:, 2]

        w0, ev0, f0 = moment(w[:, 2], w)
        direction = -np.sign(f0 * ev0.a[:, 2, 2])
        direction[direction == 0.0] = 1.0
        lo, f_lo, w_lo = w0[:, 2].copy(), f0.copy(), w0.copy()
        hi, f_hi = lo.copy(), f_lo.copy()
        found = np.sign(f0) == 0.0
        for sweep in (1.0, -1.0):
            reach = ROLLER_STEP_RAD / 16.0
            base, f_base, w_base = lo.copy(), f_lo.copy(), w_lo.copy()
            for _ in range(TILT_DOUBLINGS):
                if found.all():
                    break
                tilt = base + sweep * direction * reach
                w_t, _, f_t = moment(tilt, w_base)
                crossed = ~found & (np.sign(f_t) != np.sign(f_base))
                hi[crossed], f_hi[crossed] = tilt[crossed], f_t[crossed]
                lo[crossed], f_lo[crossed], w_lo[crossed] = base[crossed], f_base[crossed], \
                    w_base[crossed]
                found |= crossed
                go = ~found
                base[go], f_base[go], w_base[go] = tilt[go], f_t[go], w_t[go]
                reach *= 2.0
            if found.all():
                break
        w_best, ev_best, f_best = w0, ev0, f0
        side = np.zeros(idx.size)
        for _ in range(TILT_SEARCH_STEPS):
            # Illinois false position: the end kept twice in a row has its value halved, so
            # the bracket shrinks from both sides.
            tilt = np.where(found, (lo * f_hi - hi * f_lo) / np.where(f_hi != f_lo, f_hi - f_lo,
                                                                      1.0), lo)
            w_t, ev_t, f_t = moment(tilt, np.where(found[:, None], w_lo, w0))
            better = found & (np.abs(f_t) < np.abs(f_best))
            w_best = np.where(better[:, None], w_t, w_best)
            f_best = np.where(better, f_t, f_best)
            ev_best.take(np.nonzero(better)[0], ev_t.subset(better))
            if (np.abs(f_best[found]) <= moment_tol).all():
                break
            to_hi = found & (np.sign(f_t) == np.sign(f_hi))
            to_lo = found & ~to_hi
            hi, f_hi = np.where(to_hi, tilt, hi), np.where(to_hi, f_t, f_hi)
            lo, f_lo = np.where(to_lo, tilt, lo), np.where(to_lo, f_t, f_lo)
            w_lo = np.where(to_lo[:, None], w_t, w_lo)
            f_lo = np.where(to_hi & (side == -1), 0.5 * f_lo, f_lo)
            f_hi = np.where(to_lo & (side == 1), 0.5 * f_hi, f_hi)
            side = np.where(to_hi, -1, np.where(to_lo, 1, side))
        return w_best, ev_best

    def active_set_direction(self, rs: RollerSet, u, w, a, r):
        """
        Roller Newton step whose contact model is the contact set after the step.

        Slices (and the rib) that the step separates are modelled as unloaded; those it
        brings into contact get the secant stiffness at the predicted approach; the step is
        solved again until the predicted set repeats (at most ACTIVE_SET_SOLVES solves). Used
        for rollers on which the tangent step found no descent.
        """
        cm = self.contact
        approach, d_f = cm.approaches(rs, u - w, w)
        q, k, q_f, k_f = cm.contact_law(approach, d_f)
        touching, touching_f = approach > 0.0, d_f > 0.0
        active, active_f = touching, touching_f
        step = -solve_batched(a, r)
        for _ in range(ACTIVE_SET_SOLVES):
            w_new = w + step
            predicted, predicted_f = cm.approaches(rs, u - w_new, w_new)
            new_active, new_active_f = predicted > 0.0, predicted_f > 0.0
            if np.array_equal(new_active, active) and np.array_equal(new_active_f, active_f):
                break
            active, active_f = new_active, new_active_f
            closing = active & ~touching
            k_m = np.where(active, k, 0.0)
            k_m[closing] = cm.cdl * np.cbrt(np.cbrt(predicted[closing]))   # secant
            q_m = np.where(touching, q, k_m * approach) * active
            closing_f = active_f & ~touching_f
            kf_m = np.where(active_f, k_f, 0.0)
            kf_m[closing_f] = self.geometry.c_f * np.sqrt(predicted_f[closing_f])
            qf_m = np.where(touching_f, q_f, kf_m * d_f) * active_f
            model = cm.assemble(rs, w, q_m, k_m, qf_m, kf_m)
            step = -solve_batched(model.a, model.r)
        return limit_roller_step(step, 1.0)[0]


def _flange_ratio(g: Geometry):
    """Q_f / Q_o of a balanced roller from rows 1-2 of S-12, (n,)."""
    lhs = np.stack([g.n_i + g.mu * g.f_i[:, :2], g.b_f[:, :2]], axis=2)   # columns Q_i, Q_f
    rhs = g.n_o - g.mu * g.f_o[:, :2]
    return np.linalg.solve(lhs, rhs[:, :, None])[:, 1, 0]


def roller_step(a, r, locked, trust):
    """
    Newton step -A^-1 R of each roller (n, 3), limited to trust times the roller step limits.

    Rollers in ``locked`` keep their tilt: their step solves the translational 2x2 block.
    Returns (step, limited).
    """
    step = -solve_batched(a, r)
    if locked.any():
        step[locked, :2] = -solve_batched(a[locked, :2, :2], r[locked, :2])
        step[locked, 2] = 0.0
    return limit_roller_step(step, trust)


def limit_roller_step(step, trust):
    """Scale each roller step (n, 3) to trust times the roller step limits: (step, cut)."""
    limit = trust * np.minimum(
        ROLLER_STEP_MM / np.maximum(np.abs(step[:, :2]).max(axis=1), 1e-300),
        ROLLER_STEP_RAD / np.maximum(np.abs(step[:, 2]), 1e-300))
    return step * np.minimum(limit, 1.0)[:, None], limit < 1.0


def clip_to_ring(du, dw, min_reach, half_length=None):
    """
    Scale each roller's predicted step dw (n, 3) to at most the ring's own motion du there.

    A roller touching one raceway only (or just entering contact) has a nearly singular A:
    only the regularisation resists, and its predictor would throw it far off. Translations
    are limited to max(|du_translation|, ``min_reach``) [mm]; with ``half_length`` [mm] the
    tilt is limited too, to max(|du_rot|, reach / half_length).
    """
    a_u, a_w = np.abs(du), np.abs(dw)
    reach = np.maximum(np.maximum(a_u[:, 0], a_u[:, 1]), min_reach)
    excess = np.maximum(a_w[:, 0], a_w[:, 1]) / reach   # > 1 where the roller goes too far
    if half_length is not None:
        excess = np.maximum(excess, a_w[:, 2] / np.maximum(a_u[:, 2], reach / half_length))
    if np.maximum.reduce(excess) <= 1.0:
        return dw                                    # the usual case: nothing to clip
    return dw / np.maximum(excess, 1.0)[:, None]
