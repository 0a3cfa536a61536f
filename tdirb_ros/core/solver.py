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
Quasi-static sliced load distribution of a two-row tapered roller bearing (spec 5-7).

:meth:`BearingModel.solve` tries, in order, until one converges (spec 7.1 allows either):

1. warm starts only: a fast simultaneous Newton on the ring and all rollers, one evaluation
   per iteration, the joint step by block elimination of the condensed tangent (S-14); then
   the same in two half steps from the previous case to this one;
2. from cold (a cold start, or after 1. failed): the nested Newton (3.) only to a ring
   residual of COLD_HANDOFF, then the fast Newton from there;
3. the nested Newton: for a ring displacement delta every roller's 3x3 equilibrium (S-12) is
   solved by a damped Newton vectorised over all 2 Z rollers, and the ring's free DOFs move by
   Newton on the condensed tangent with a trust region and line search; the ring step carries
   the roller predictor dw = -A^-1 (R_w + P T d_delta). After a failed warm fast path it runs
   from cold first, then from the warm state.

Both paths share three devices for rollers at the edge of the load zone: a roller touching one
raceway or none restarts from its rest pose at the rib (fast path), a loaded roller off its rib
is seated on it with the rib load a balanced roller would have (fast path), and a light roller
with no moment equilibrium in reach (the friction couple needs a wider contact than it has,
spec 11) gets its tilt held and only its forces balanced.

Everything here is in N / mm / rad (see :mod:`.units`); :meth:`BearingModel.solve` takes and
returns SI.

Array axes: rollers ``(n,)`` with ``n = 2 Z`` (row-major, row 0 = paper row M = 1), in-plane
vectors ``(n, 3)`` as (r, z, rot), tangents ``(n, 3, 3)``, slices ``(n, n_s)``.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import time
from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .config import BearingConfig
from .geometry import build_geometry, Geometry
from .results import build_result, hertz_pressure, SolveResult, SolveState, WarmCache
from .units import DISPLACEMENT_TO_INTERNAL, LOAD_TO_INTERNAL, MPA_TO_PA

DOF_NAMES = ('x', 'y', 'z', 'tilt_x', 'tilt_y')
# Largest load magnitude accepted (N, or N m for moments): 1e9 N is ~100x the static rating
# of the largest bearings built; anything above is a unit mistake, not a load.
MAX_ABS_LOAD = 1e9
# Largest prescribed displacement accepted: 10 mm / 0.1 rad are far beyond the small-
# displacement kinematics of spec 1.4 (which is checked at 4 mrad).
MAX_ABS_DISPLACEMENT = (0.01, 0.01, 0.01, 0.1, 0.1)


# Fast path (simultaneous Newton), warm starts only. Iterations before it gives up, and its
# ring step limits (mm, mm, mm, rad, rad: 8x the nested solver's initial trust region).
FAST_ITERATIONS_WARM = 25
FAST_LIMITS = 8.0 * np.array([0.05, 0.05, 0.05, 5e-4, 5e-4])
# It gives up (or accepts a stall below the stall tolerance, spec 7.4) when the ring residual
# fell by less than 10 % over FAST_SPAN iterations. Tried spans 3-5 and ratios 0.5-0.9 on the
# bundled axial-sweep replay: this pair needed the fewest evaluations (7.9 per wrench then).
FAST_SPAN = 5
FAST_RATIO = 0.9
# Halvings of a fast-path step whose ring residual grew more than FAST_GROWTH times. Near
# convergence a small growth usually comes from an edge roller moved to its rest pose or seat,
# which a shorter step does not undo; backtracking then only cost evaluations. Tried 1, 2, 3,
# 4, 10 (and 0-1 halvings): 2 gave the fewest evaluations on the node-like stream (p99 15 -> 12
# per solve) and the case (b) sweep (max 57 -> 18), and no more on the replays.
FAST_HALVINGS = 3
FAST_GROWTH = 2.0
# Smallest per-roller step allowed in the fast path, mm (the spec's inner step limit); the
# tilt limit follows as this over half the roller length. Tried 0.05 and 0.1: no better.
FAST_ROLLER_REACH = 0.02
# Edge rollers below SMALL_ROLLER_LOAD x F_ref may stay unbalanced (or have their tilt held)
# while their residuals add up to < SMALL_ROLLER_RESIDUAL x F_ref: 5x inside the outer-ring
# check of spec C5 (1e-5 F_ref).
SMALL_ROLLER_LOAD = 1e-4
SMALL_ROLLER_RESIDUAL = 2e-6
# A stuck light roller gets its tilt held from iteration LOCK_AFTER on and once the scaled
# ring residual is below LOCK_BELOW (earlier, the residual jump of the new load case itself
# looks like being stuck). Tried 1, 2, 3, never and 1e-5..1: these gave the fewest
# evaluations on the bundled axial-sweep replay and the case (b) sweep.
LOCK_AFTER = 3
LOCK_BELOW = 1e-3
# A warm start the fast path cannot bridge in one go is retried in this many equal steps
# before the nested Newton (fewest evaluations on the replay and stream sweeps; (2, 4) cost
# more on the case (b) sweep and gained nothing).
CONTINUATION_STEPS = (2,)
# A cold solve runs the nested Newton only to this scaled ring residual (without tightening
# the rollers at the end), then hands over to the fast path. Tried 1e-4..100: 1e-2 and 0.1
# were best (case (a) sweep 41 -> 22 evaluation calls per solve, case (b) 112 -> 64, 30
# random load cases mean 2968 -> 113 and max 80 513 -> 352: the nested Newton's own endgame
# was where edge rollers crawled).
COLD_HANDOFF = 1e-2
# Ring residual (scaled) below which rollers frozen at the slicing limit stay frozen.
PERSISTENT_FREEZE_BELOW = 1e-4
# Armijo halvings of a roller step before the roller is frozen at the slicing limit (spec 7.3).
# Tried 6: three case (a) sweeps points then failed to converge in 60 iterations.
MAX_HALVINGS = 12


class InputError(ValueError):
    """A load case the model cannot take (non-finite, absurd, or malformed)."""


@dataclass(frozen=True)
class LoadCase:
    """
    One load case in SI, with mixed control per DOF (spec 2.1).

    ``loads`` are (Fx, Fy, Fz [N], Mx, My [N m]) on the inner ring. ``prescribed`` has one
    entry per DOF (x, y, z [m], tilt_x, tilt_y [rad]): ``None`` means the DOF is load-controlled
    (free), a number means it is displacement-controlled and its load is a reaction output.
    """

    loads: tuple = (0.0, 0.0, 0.0, 0.0, 0.0)
    prescribed: tuple = (None, None, None, None, None)

    def __post_init__(self) -> None:
        if len(self.loads) != 5 or len(self.prescribed) != 5:
            raise InputError('loads and prescribed must have 5 entries (x, y, z, tilt_x, tilt_y)')
        names = ('fx', 'fy', 'fz', 'mx', 'my')
        for name, value in zip(names, self.loads):
            _check_number(name, value, MAX_ABS_LOAD, 'N' if name[0] == 'f' else 'N m')
        for name, value, limit in zip(DOF_NAMES, self.prescribed, MAX_ABS_DISPLACEMENT):
            if value is not None:
                _check_number(name, value, limit, 'm' if len(name) == 1 else 'rad')
        object.__setattr__(self, 'loads', tuple(float(v) for v in self.loads))
        object.__setattr__(self, 'prescribed', tuple(
            None if v is None else float(v) for v in self.prescribed))

    @classmethod
    def from_components(cls, fx=0.0, fy=0.0, fz=0.0, mx=0.0, my=0.0, x=None, y=None, z=None,
                        tilt_x=None, tilt_y=None) -> 'LoadCase':
        """Build a case from named components (SI); a given tilt or displacement is prescribed."""
        return cls((fx, fy, fz, mx, my), (x, y, z, tilt_x, tilt_y))

    @property
    def free(self) -> NDArray[np.bool_]:
        """Mask of the load-controlled DOFs, (5,)."""
        return np.array([p is None for p in self.prescribed])


def _check_number(name: str, value, limit: float, unit: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputError(f'{name} must be a number [{unit}], not {value!r}')
    if not math.isfinite(value):
        raise InputError(f'{name} is not finite ({value!r})')
    if abs(value) > limit:
        raise InputError(f'{name} = {value:g} {unit} is beyond the accepted magnitude '
                         f'{limit:g} {unit} (a unit mistake?)')


@dataclass(frozen=True)
class SolverOptions:
    """Bounds and tolerances of a solve (spec 7.3-7.4)."""

    max_iterations: int = 60          # outer (ring) iterations
    tolerance: float = 1e-7           # max scaled ring residual (spec 7.4)
    stall_tolerance: float = 1e-5     # accepted when the iteration stalls below this (7.4)
    max_roller_iterations: int = 40   # per roller solve (spec 7.3)
    max_time_s: Optional[float] = None  # wall-clock budget; None = unbounded time


class _Eval:
    """Roller contact state for a set of rollers: residuals, loads and tangents (S-11..S-14)."""

    __slots__ = ('residuals', 'a', 'p', 'ring', 'q_i', 'q_o', 'q_f', 'slices')
    _per_roller = __slots__

    @property
    def r(self):
        """Roller residual R_w (n, 3), S-12 (``residuals[:, 1]`` is it without k_reg w)."""
        return self.residuals[:, 0]

    def take(self, idx, other: '_Eval') -> None:
        """Copy the per-roller arrays of ``other`` into rows ``idx`` of this state."""
        for name in self._per_roller:
            getattr(self, name)[idx] = getattr(other, name)


class _RollerSet:
    """
    Per-roller constant matrices of a set of rollers: every evaluation is three small matmuls.

    ``approach_basis`` (n, 6, 2 n_s + 1) maps x = (u - w, w) to the raceway slice approaches
    (inner slices, outer slices) and the flange approach before the gaps (S-11): slice k of
    contact c has b_ck = a_c + l_k e3 with a_c = (n_c,r, n_c,z, 0) and l_k = -s s_k.

    ``response_basis`` (n, 18, 27) maps the contact moments (Q_c, M_c = sum q s_k, sum q s_k^2,
    S0..S2 = sum k (1, s_k, s_k^2) for c = i, o, then Q_f, k_f), the roller motion w and a 1 to
    the ring force G_i + G_f + mu Q_i f_i (3), the roller residual R_w (3, S-12), the same
    without the regularisation -k_reg w (3), and the tangents P and A (9 + 9, S-14; A with the
    regularisation); K_c = S0 a a^T + S1 (a e^T + e a^T) + S2 e e^T and grad Q_c = S0 a + S1 e
    with e = (0, 0, l). ``force_basis`` is its first 9 columns (ring force and residuals).
    """

    __slots__ = ('approach_basis', 'response_basis', 'force_basis', 'b_f', 'per_row')

    def __init__(self, geo: Geometry):
        n, n_s = geo.n_total, geo.s_k.size
        mu = geo.mu
        a_i, a_o = _raceway_normals(geo)
        e = np.zeros((n, 3))
        e[:, 2] = -geo.sign                                   # lever sign folded in
        lever_k = e[:, :, None] * geo.s_k                     # (n, 3, n_s): l_k e3
        basis = np.zeros((n, 6, 2 * n_s + 1))
        basis[:, :3, :n_s] = a_i[:, :, None] + lever_k
        basis[:, 3:, n_s:2 * n_s] = a_o[:, :, None] + lever_k
        basis[:, :3, 2 * n_s] = geo.b_f
        self.approach_basis = basis

        def outer(x, y):
            return (x[:, :, None] * y[:, None, :]).reshape(n, 9)

        f_i, f_o, b_f = geo.f_i, geo.f_o, geo.b_f
        resp = np.zeros((n, 18, 27))
        ring_i = a_i + mu * f_i                              # per unit Q_i
        resp[:, 0, 0:3] = ring_i                             # Q_i
        resp[:, 1, 0:3] = e                                  # M_i
        resp[:, 12, 0:3] = b_f                               # Q_f
        resp[:, :, 3:6] = resp[:, :, 0:3]
        resp[:, 3, 3:6] = -(a_o - mu * f_o)                  # Q_o
        resp[:, 4, 3:6] = -e                                 # M_o
        p_rows = {6: outer(a_i, a_i) + mu * outer(f_i, a_i),
                  7: outer(a_i, e) + outer(e, a_i) + mu * outer(f_i, e),
                  8: outer(e, e),
                  13: outer(b_f, b_f)}
        for row, value in p_rows.items():
            resp[:, row, 6:15] = value
            resp[:, row, 15:24] = -value
        resp[:, 9, 15:24] = -(outer(a_o, a_o) - mu * outer(f_o, a_o))
        resp[:, 10, 15:24] = -(outer(a_o, e) + outer(e, a_o) - mu * outer(f_o, e))
        resp[:, 11, 15:24] = -outer(e, e)
        resp[:, 17, 15:24] = -np.diag(geo.k_reg).ravel()         # A - k_reg (rows 14-16: w)
        resp[:, :, 24:27] = resp[:, :, 3:6]
        resp[:, 14:17, 24:27] = -np.diag(geo.k_reg)              # R - k_reg w
        # Order the outputs as ring force, R_w, R_w without regularisation, P, A.
        resp = np.ascontiguousarray(resp[:, :, np.r_[0:3, 24:27, 3:24]])
        self.response_basis = resp
        self.force_basis = np.ascontiguousarray(resp[:, :, :9])
        self.b_f = b_f
        # The bases differ only between the two rows (azimuth enters through T, not here):
        # for the whole bearing, one matmul per row instead of one per roller.
        z = n // 2
        self.per_row = tuple(np.ascontiguousarray(b[::z]) for b in
                             (self.approach_basis, self.response_basis, self.force_basis))

    def subset(self, idx) -> '_RollerSet':
        new = object.__new__(_RollerSet)
        for name in ('approach_basis', 'response_basis', 'force_basis', 'b_f'):
            setattr(new, name, getattr(self, name)[idx])
        new.per_row = None
        return new

    def apply(self, which: int, x):
        """Return x (n, k) times basis ``which`` (0 approach, 1 response, 2 force), (n, m)."""
        if self.per_row is not None:
            basis = self.per_row[which]
            return (x.reshape(2, -1, x.shape[1]) @ basis).reshape(x.shape[0], basis.shape[2])
        basis = (self.approach_basis, self.response_basis, self.force_basis)[which]
        return (x[:, None, :] @ basis)[:, 0, :]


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
        g = self.geometry
        self._all = _RollerSet(g)
        self._t_flat = g.t_matrix.reshape(-1, 5)          # (3n, 5) for u = T delta, T^T g
        self._t_flat_t = np.ascontiguousarray(self._t_flat.T)
        self._cdl = g.c_slice * g.dl
        self._dcdl = 10.0 / 9.0 * self._cdl                 # slice tangent factor (S-14)
        self._moments = np.column_stack([np.ones_like(g.s_k), g.s_k, g.s_k ** 2])  # (n_s, 3)
        crown_gap = g.h_k + g.clearance
        self._gaps = np.concatenate([crown_gap, crown_gap, [g.flange_gap]])   # (2 n_s + 1,)
        self._ones = np.ones((g.n_total, 1))                 # the constant column of coef
        self._roller_scale = np.array([1.0, 1.0, 2.0 / g.l_we])   # spec 7.3 scaled norm
        self._roller_scale_held = self._roller_scale * [1.0, 1.0, 0.0]   # tilt held
        self._pose_map, self._pose_offset = _rest_pose(g)
        # Hertz pressure squared per newton of slice load, Pa^2/N (p0 is sqrt(q) times its
        # square root), for the slice loads laid out (row, roller, contact, slice).
        r_eq = np.stack([g.r_eq_i, g.r_eq_o], axis=1)[:, None]          # (2, 1, 2, n_s)
        self._pressure_factor = (hertz_pressure(1.0 / g.dl, r_eq, g.e_star) * MPA_TO_PA) ** 2
        self._axis = np.zeros((g.n_total, 3))                  # e_zeta, to the large end
        self._axis[:, 0] = math.sin(g.alpha_m)
        self._axis[:, 1] = -g.sign * math.cos(g.alpha_m)
        self._flange_ratio = _flange_ratio(g)

    # ------------------------------------------------------------------ public API (SI)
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
            Iteration and time bounds.

        Returns
        -------
        SolveResult
            Always returned; ``converged`` and ``status`` tell whether it is an equilibrium.

        """
        opts = options if options is not None else SolverOptions()
        t0 = time.perf_counter()
        loads = np.array(case.loads) * LOAD_TO_INTERNAL
        free = case.free
        prescribed = np.array([0.0 if p is None else p for p in case.prescribed]) \
            * DISPLACEMENT_TO_INTERNAL
        delta, w, previous = self._initial_state(loads, free, prescribed, start)
        # Strategies in order, each bounded by opts (iterations, time); the first that
        # converges wins (numbers as in the module docstring). Warm: (1) the fast simultaneous
        # Newton, then the same in two half steps from the previous case. Then, and for a cold
        # start: (2) from cold, the nested Newton to COLD_HANDOFF and the fast Newton from
        # there; (3) the nested Newton to the end from cold (and, warm, from the warm state),
        # freezing unresolvable rollers for the rest of the solve once near convergence, then
        # without that (one random case needs it).
        spent = np.zeros(2, dtype=int)         # outer and roller iterations of every strategy
        # The fast path starts from the previous state itself (old prescribed values) and
        # moves the prescribed DOFs within its Newton steps, rollers following.
        warm = previous is not None
        out = None
        plans = [(delta, w, PERSISTENT_FREEZE_BELOW), (delta, w, 0.0)]
        cold = None if warm else (delta, w)
        converged = False
        if warm:
            # The state's own final evaluation (same model, same point) saves the first one.
            cache = start.cache if start.cache is not None \
                and start.cache.geometry is self.geometry else None
            out = self._newton_fast(loads, free, previous, w, FAST_ITERATIONS_WARM, delta,
                                    opts.stall_tolerance, cache and cache.evaluation)
            spent += out[3:5]
            if not out[2].startswith('converged') and CONTINUATION_STEPS and cache is not None \
                    and np.array_equal(cache.free, free):
                out = self._continuation(loads, delta, free, previous, w, cache, opts)
                spent += out[3:5]
            converged = out[2].startswith('converged')
            if not converged:
                # After a failed fast path the nested Newton runs from cold first: a warm state
                # that defeated the fast path tends to mislead it too (3 -> 4 mrad in case (b):
                # 16 s from warm, 47 ms from cold); the warm nested runs come after.
                cold = self._initial_state(loads, free, prescribed, None)[:2]
                plans.insert(0, (*cold, PERSISTENT_FREEZE_BELOW))
        if not converged and COLD_HANDOFF and (out is None or out[2] != 'time_limit'):
            out, used = self._cold_handoff(loads, free, *cold, opts, t0)
            spent += used
            converged = out[2].startswith('converged')
        for plan_delta, plan_w, persist in plans:
            if converged or (out is not None and out[2] == 'time_limit'):
                break
            out = self._newton(loads, free, plan_delta, plan_w, opts, t0, persist)
            spent += out[3:5]
            converged = out[2].startswith('converged')
        delta, w, status, _, _, residual, ev = out
        cache = WarmCache(self.geometry, ev, loads, free, delta.copy())
        return build_result(self, case, delta, w, ev, status, int(spent[0]), int(spent[1]),
                            residual, time.perf_counter() - t0, cache)

    # ------------------------------------------------------------------ internals (N mm)
    def _cold_handoff(self, loads, free, delta, w, opts, t0):
        """
        Nested Newton from a cold start to COLD_HANDOFF, then the fast path from there.

        Returns (the fast-path tuple, or the nested one if that did not get there; the outer
        and roller iterations spent).
        """
        rough = self._newton(loads, free, delta, w, SolverOptions(
            max_iterations=opts.max_iterations, tolerance=COLD_HANDOFF,
            stall_tolerance=COLD_HANDOFF, max_roller_iterations=opts.max_roller_iterations,
            max_time_s=opts.max_time_s), t0, PERSISTENT_FREEZE_BELOW, rough=True)
        spent = np.array(rough[3:5])
        if not rough[2].startswith('converged'):
            return rough, spent
        out = self._newton_fast(loads, free, rough[0], rough[1], FAST_ITERATIONS_WARM, delta,
                                opts.stall_tolerance, rough[6])
        return out, spent + out[3:5]

    def _u(self, delta):
        """Inner-ring motion at every roller centre, u = T delta (S-10), (n, 3)."""
        return (self._t_flat @ delta).reshape(-1, 3)

    def _pose(self, u):
        """Rest pose of every roller for the inner-ring motion u (see _rest_pose), (n, 3)."""
        return (self._pose_map @ u[:, :, None])[:, :, 0] + self._pose_offset

    def _ring_force(self, ev: _Eval):
        """Sum over rollers of T^T g_j with g_j = -(G_i + G_f + mu Q_i f_i)  (S-13), (5,)."""
        return -(self._t_flat_t @ ev.ring.reshape(-1))

    def _initial_state(self, loads, free, prescribed, start):
        """
        Return the start (delta, w, previous_delta).

        delta and w are the starting state with the prescribed DOFs set; previous_delta is
        the warm start's own ring displacement (None for a cold or unusable ``start``).
        """
        n = self.geometry.n_total
        previous = None
        if start is not None and start.delta.shape == (5,) and start.w.shape == (n, 3) \
                and np.all(np.isfinite(start.delta)) and np.all(np.isfinite(start.w)):
            delta = start.delta.copy()
            previous = start.delta.copy()
            w = start.w.copy()
        else:
            # Cold start (spec 7.4): free translations 0.03 mm along the applied force, w = 0.
            delta = np.zeros(5)
            w = np.zeros((n, 3))
            force = np.where(free[:3], loads[:3], 0.0)
            norm = np.linalg.norm(force)
            if norm > 0.0:
                delta[:3] = 0.03 * force / norm
        delta[~free] = prescribed[~free]
        return delta, w, previous

    def _approaches(self, rs: _RollerSet, d, w):
        """Raceway slice approaches (n, 2, n_s) and flange approach (n,), not clipped (S-11)."""
        full = rs.apply(0, np.concatenate([d, w], axis=1)) - self._gaps  # (n, 2 n_s + 1)
        n_s = self._gaps.size // 2
        return full[:, :2 * n_s].reshape(-1, 2, n_s), full[:, 2 * n_s]

    def _contact_law(self, approach, d_f):
        """Slice loads q and tangents k (S-6, S-14); flange load and tangent (S-8)."""
        pos = np.maximum(approach, 0.0)
        root = np.cbrt(np.cbrt(pos))                 # delta^(1/9), 2x faster than ** (1/9)
        q = self._cdl * pos * root                   # q = c dl <delta>^(10/9)   Eq. (12), S-6
        pos_f = np.maximum(d_f, 0.0)
        sqrt_f = np.sqrt(pos_f)
        c_f = self.geometry.c_f
        return q, self._dcdl * root, c_f * pos_f * sqrt_f, 1.5 * c_f * sqrt_f   # Eq. (15)

    def _evaluate(self, rs: _RollerSet, d, w, jacobian=True) -> _Eval:
        """
        Contact state of a set of rollers for relative motion d = u - w and roller motion w.

        Implements the approaches (S-11), the slice law (S-6), the flange law (S-8), the
        roller residual (S-12) and, with ``jacobian``, the tangents P and A (S-14). The slice
        loads are kept in ``ev.slices`` (n, 2, n_s).
        """
        approach, d_f = self._approaches(rs, d, w)
        q, k, q_f, k_f = self._contact_law(approach, d_f)
        ev = self._assemble(rs, w, q, k, q_f, k_f, jacobian)
        ev.slices = q
        return ev

    def _assemble(self, rs: _RollerSet, w, q, k, q_f, k_f, jacobian=True) -> _Eval:
        """Roller residual (S-12) and tangents (S-14) from slice and flange loads/tangents."""
        n = w.shape[0]
        n_s = q.shape[2]
        moments = (np.concatenate([q, k], axis=1).reshape(-1, n_s) @ self._moments) \
            .reshape(n, 12)
        coef = np.concatenate([moments, q_f[:, None], k_f[:, None], w, self._ones[:n]], axis=1)
        out = rs.apply(1 if jacobian else 2, coef)
        ev = _Eval()
        ev.ring = out[:, 0:3]
        ev.residuals = out[:, 3:9].reshape(n, 2, 3)            # S-12, with and without k_reg w
        ev.q_i, ev.q_o, ev.q_f = moments[:, 0], moments[:, 3], q_f
        if not jacobian:
            ev.a = ev.p = None
            return ev
        ev.p = out[:, 9:18].reshape(n, 3, 3)
        ev.a = out[:, 18:27].reshape(n, 3, 3)
        return ev

    def _active_set_direction(self, rs: _RollerSet, u, w, a, r):
        """
        Roller Newton step whose contact model is the contact set after the step.

        Slices (and the flange) that the step separates are modelled as unloaded; those it
        brings into contact get the secant stiffness at the predicted approach; the step is
        solved again until the predicted set repeats (at most 4 solves). Used for rollers on
        which the tangent step found no descent.
        """
        approach, d_f = self._approaches(rs, u - w, w)
        q, k, q_f, k_f = self._contact_law(approach, d_f)
        touching, touching_f = approach > 0.0, d_f > 0.0
        active, active_f = touching, touching_f
        step = -_solve_batched(a, r)
        for _ in range(4):
            w_new = w + step
            predicted, predicted_f = self._approaches(rs, u - w_new, w_new)
            new_active, new_active_f = predicted > 0.0, predicted_f > 0.0
            if np.array_equal(new_active, active) and np.array_equal(new_active_f, active_f):
                break
            active, active_f = new_active, new_active_f
            closing = active & ~touching
            k_m = np.where(active, k, 0.0)
            k_m[closing] = self._cdl * np.cbrt(np.cbrt(predicted[closing]))   # secant
            q_m = np.where(touching, q, k_m * approach) * active
            closing_f = active_f & ~touching_f
            kf_m = np.where(active_f, k_f, 0.0)
            kf_m[closing_f] = self.geometry.c_f * np.sqrt(predicted_f[closing_f])
            qf_m = np.where(touching_f, q_f, kf_m * d_f) * active_f
            model = self._assemble(rs, w, q_m, k_m, qf_m, kf_m)
            step = -_solve_batched(model.a, model.r)
        return _limit_roller_step(step, 1.0)[0]

    def _roller_error(self, ev: _Eval, locked=None):
        """
        Scaled roller residual, min of with and without regularisation (spec 7.3), (n,).

        Rollers in ``locked`` (n,) bool have their tilt held: only their forces count.
        """
        scale = self._roller_scale
        if locked is not None and locked.any():
            scale = np.where(locked[:, None, None], self._roller_scale_held, scale)
        return np.minimum.reduce(np.maximum.reduce(np.abs(ev.residuals * scale), axis=2), axis=1)

    def _equilibrate(self, u, w, tol, max_iterations, load_floor=0.0, frozen=None,
                     locked=None, lock_below=0.0):
        """
        Damped Newton on all rollers at once for a fixed ring motion u (spec 7.3).

        Each roller has its own step limit, starting at the spec's 0.02 mm / 5e-4 rad and
        doubling (up to 64x) after every full step that the limit cut, halving after a
        backtracked one; a roller far from equilibrium (e.g. after a large ring step) then
        needs a few iterations instead of dozens. Rollers whose total contact load is below
        ``max(10 tol, load_floor)`` [N] are accepted as they are ("barely touching").

        When no descent is found along the Newton direction, a roller lighter than
        ``lock_below`` [N] gets its tilt held (``locked``: it has no moment equilibrium in
        reach, spec 11) and only its forces are balanced; a heavier one tries the active-set
        direction. Rollers in ``frozen`` (n,) bool are left where they are; rollers on which
        no descent is found either way are added to it.

        Returns (w, ev, ok, frozen, locked, iterations): ``ok`` is False when some roller hit
        the iteration cap; ``ev`` holds tangents at the returned w.
        """
        n = w.shape[0]
        frozen = np.zeros(n, dtype=bool) if frozen is None else frozen.copy()
        locked = np.zeros(n, dtype=bool) if locked is None else locked.copy()
        floor = max(10.0 * tol, load_floor)
        rs = self._all
        w = w.copy()
        ev = self._evaluate(rs, u - w, w)
        trust = np.ones(n)
        for it in range(max_iterations):
            err = self._roller_error(ev, locked)
            load = ev.q_i + ev.q_o + ev.q_f
            active = (err > tol) & (load >= floor) & ~frozen
            if not active.any():
                return w, ev, True, frozen, locked, it
            idx = np.nonzero(active)[0]
            step, limited = _roller_step(ev.a[idx], ev.r[idx], locked[idx], trust[idx])
            merit0 = self._roller_merit(ev.r[idx], locked[idx])
            sub_rs = rs.subset(idx)
            alpha = np.ones(idx.size)
            pending = np.ones(idx.size, dtype=bool)
            fallback = False
            for halving in range(2 * MAX_HALVINGS + 2):   # Armijo, factor 1/2
                p_idx = np.nonzero(pending)[0]
                w_try = w[idx[p_idx]] + alpha[p_idx, None] * step[p_idx]
                rs_try = sub_rs if p_idx.size == idx.size else sub_rs.subset(p_idx)
                ev_try = self._evaluate(rs_try, u[idx[p_idx]] - w_try, w_try)
                merit = self._roller_merit(ev_try.r, locked[idx[p_idx]])
                ok = merit <= (1.0 - 1e-4 * alpha[p_idx]) * merit0[p_idx]
                take = idx[p_idx[ok]]
                w[take] = w_try[ok]
                ev.take(take, _subset_eval(ev_try, ok))
                pending[p_idx[ok]] = False
                if not pending.any():
                    break
                if halving == MAX_HALVINGS and not fallback:
                    fallback = True
                    stuck = idx[pending]
                    light = (load[stuck] < lock_below) & ~locked[stuck]
                    if light.any():
                        light[light] = self._couple_out_of_reach(ev, stuck[light])
                    if light.any():
                        # Hold the tilt of light rollers and balance their forces only.
                        locked[stuck[light]] = True
                        where = np.nonzero(pending)[0][light]
                        step[where] = _roller_step(ev.a[stuck[light]], ev.r[stuck[light]],
                                                   locked[stuck[light]], trust[stuck[light]])[0]
                        merit0[where] = self._roller_merit(ev.r[stuck[light]],
                                                           locked[stuck[light]])
                    if (~light).any():
                        # No descent along the Newton direction: the tangent model misses
                        # slices that the step closes (stiffness delta^(1/9) is 0 at contact)
                        # or opens. Re-solve with the contact set the step predicts.
                        heavy = stuck[~light]
                        step[np.nonzero(pending)[0][~light]] = self._active_set_direction(
                            rs.subset(heavy), u[heavy], w[heavy], ev.a[heavy], ev.r[heavy])
                    alpha[pending] = 1.0
                    continue
                if halving == 2 * MAX_HALVINGS + 1:
                    # No descent either way: the roller's contact is narrower than a slice and
                    # it rocks between slices (spec 7.3, 11). Leave it where it is for the rest
                    # of this roller solve.
                    frozen[idx[pending]] = True
                    break
                alpha[pending] *= 0.5
            grow = limited & (alpha == 1.0)
            trust[idx[grow]] = np.minimum(trust[idx[grow]] * 2.0, 64.0)
            shrink = alpha < 1.0
            trust[idx[shrink]] = np.maximum(trust[idx[shrink]] * 0.5, 1.0)
        err = self._roller_error(ev, locked)
        active = (err > tol) & (ev.q_i + ev.q_o + ev.q_f >= floor) & ~frozen
        return w, ev, not active.any(), frozen, locked, max_iterations

    def _couple_out_of_reach(self, ev: _Eval, idx):
        """
        Whether rollers ``idx`` lack a moment equilibrium at their present contact (k,) bool.

        With Q_i ~ Q_o = Q, the moment row of S-12 asks M_o - M_i ~ 2 mu h_D Q of the raceway
        slices; those can give at most Q times the span between the outermost loaded slices.
        A roller whose contact spans less cannot balance the friction couple (spec 11): its
        tilt is held instead. Without friction every roller can balance.
        """
        g = self.geometry
        loaded = (ev.slices[idx] > 0.0).any(axis=1)                      # (k, n_s)
        span = np.where(loaded, g.s_k, -np.inf).max(axis=1) \
            - np.where(loaded, g.s_k, np.inf).min(axis=1)
        return span < 2.0 * g.mu * g.h_d

    def _held_moment(self, ev: _Eval, locked):
        """Return the summed moment residual of the tilt-held rollers over r_C, as N."""
        return float(np.abs(ev.r[locked, 2]).sum()) / self.geometry.r_c if locked.any() else 0.0

    def _roller_merit(self, r, locked):
        """Scaled squared roller residual (spec 7.3); a held tilt's moment does not count."""
        scaled = (r * self._roller_scale) ** 2
        scaled[locked, 2] = 0.0
        return scaled.sum(axis=1)

    def _scales(self, loads, free):
        """
        Return F_ref, the ring scale and its inverse, the roller tolerance and load floor.

        The inverse scale is 0 on the prescribed DOFs: the scaled ring error (spec 7.4) is
        max |R_g * inverse|. Tolerance and floor follow spec 7.3.
        """
        g = self.geometry
        fx, fy, fz, mx, my = loads.tolist()
        f_ref = max(math.sqrt(fx * fx + fy * fy + fz * fz), math.hypot(mx, my) / g.r_c, 1000.0)
        scale = np.array([f_ref] * 3 + [f_ref * g.r_c] * 2)
        tol_r = max(1e-8 * f_ref, 1e-5)
        # Rollers below 10 tol_r = 1e-7 F_ref are accepted as they are (spec 7.3). A larger
        # floor (tried: 1e-6 F_ref) makes the ring residual noisy above the 1e-7 tolerance.
        return f_ref, scale, np.where(free, 1.0 / scale, 0.0), tol_r, 10.0 * tol_r

    def _step(self, ev, r_g, free, scale, limits, fixed=None, accepted=None, locked=None):
        """
        Newton step of ring and rollers together by block elimination (S-14).

        ``fixed`` (5,) gives the step of the displacement-controlled DOFs (a changed
        prescription; default 0): the free DOFs and the rollers then follow it consistently
        (the first-order predictor of spec 7.3). Returns (d_delta, d_w, d_u, limited) with
        d_delta limited to ``limits`` (whole step scaled), or the unbalanced-load direction
        when the condensed tangent is singular. Rollers in ``accepted`` (n,) bool keep their
        residual (barely touching or frozen at the slicing limit: correcting it would move
        them far on their nearly singular A); they only follow the ring. Rollers in ``locked``
        keep their tilt (their tangent is condensed over the translations only).
        """
        # Block elimination in one pass: x = A^-1 [P T | R] (n, 3, 6) and y = P x give the
        # condensed tangent T^T P (I + A^-1 P) T and T^T P A^-1 R together, and the roller
        # predictor dw = -A^-1 (R + P T d_delta) = -x [d_delta; 1].
        p_t = ev.p @ self.geometry.t_matrix                          # (n, 3, 5)
        x = _inverse_batched(ev.a, locked) @ np.concatenate([p_t, ev.r[:, :, None]], axis=2)
        if accepted is not None:
            x[accepted, :, 5] = 0.0
        y = ev.p @ x
        y[:, :, :5] += p_t
        condensed = self._t_flat_t @ y.reshape(-1, 6)                 # (5, 6)
        k_c = -condensed[:, :5]
        rhs = condensed[:, 5] - r_g
        extended = np.zeros(6)                                        # (d_delta, 1)
        extended[5] = 1.0
        step = extended[:5]
        if fixed is not None:
            step[~free] = fixed[~free]
            rhs -= k_c @ step
        try:
            step[free] = np.linalg.solve(k_c[free][:, free], rhs[free])
            if not math.isfinite(float(step.sum())):
                raise np.linalg.LinAlgError
        except np.linalg.LinAlgError:
            # No stiffness yet (nothing in contact): push along the unbalanced load.
            step[free] = r_g[free] / scale[free]
        ratio = float((np.abs(step) / limits).max())
        if ratio > 1.0:
            step /= ratio
        du = self._u(step)
        d_w = -(x @ extended)
        return step, d_w, du, ratio > 1.0

    def _continuation(self, loads, target, free, delta, w, cache, opts):
        """
        Fast path in CONTINUATION_STEPS equal steps from the previous case to this one.

        For a jump the linear predictor cannot bridge (rollers entering or leaving contact
        over a large change of load or prescribed tilt). Returns the fast-path tuple of the
        last step; its iteration counts are the sum over all steps tried.
        """
        ev0, loads0, target0 = cache.evaluation, cache.loads, cache.delta
        its = 0
        out = None
        for parts in CONTINUATION_STEPS:
            d, w_k, ev = delta, w, ev0
            for k in range(1, parts + 1):
                t = k / parts
                out = self._newton_fast(loads0 + t * (loads - loads0), free, d, w_k,
                                        FAST_ITERATIONS_WARM, target0 + t * (target - target0),
                                        opts.stall_tolerance, ev)
                its += out[3]
                if not out[2].startswith('converged'):
                    break
                d, w_k, ev = out[0], out[1], out[6]
            if out[2].startswith('converged'):
                break
        return out[:3] + (its, its) + out[5:]

    def _newton_fast(self, loads, free, delta, w, max_iterations, target, stall_tolerance,
                     ev=None):
        """
        Simultaneous Newton on the ring and all rollers, one evaluation per iteration.

        The cheap path for warm starts (a new message close to the last one): no line search,
        no roller sub-iterations. Returns the same tuple as :meth:`_newton`; the status is
        ``'fast_failed'`` when it did not meet the same convergence test within
        ``max_iterations`` (the caller then starts again from cold, see :meth:`solve`).
        """
        f_ref, scale, inv_scale, tol_r, floor = self._scales(loads, free)
        small_load = SMALL_ROLLER_LOAD * f_ref
        budget = SMALL_ROLLER_RESIDUAL * f_ref
        w = w.copy()
        delta = delta.copy()
        if ev is None or ev.a is None:
            ev = self._evaluate(self._all, self._u(delta) - w, w)
        history = []
        locked = np.zeros(w.shape[0], dtype=bool)
        previous_err = None
        r_g = loads + self._ring_force(ev)
        err = _max_abs(r_g * inv_scale)
        fixed = np.where(free, 0.0, target - delta)            # prescription still to reach
        moving = bool(fixed.any())
        for it in range(max_iterations + 1):
            load = ev.q_i + ev.q_o + ev.q_f
            roller_err = self._roller_error(ev, locked)
            # A lightly loaded roller whose residual stopped falling and whose contact cannot
            # carry the friction couple has no moment equilibrium in reach (spec 11): hold its
            # tilt and balance its forces only.
            if it >= LOCK_AFTER and err < LOCK_BELOW:
                lock = (load >= floor) & (load < small_load) & (roller_err > tol_r) \
                    & (roller_err > 0.5 * previous_err) & ~locked
                if lock.any():
                    lock[lock] = self._couple_out_of_reach(ev, np.nonzero(lock)[0])
                    if lock.any():
                        locked |= lock
                        roller_err = self._roller_error(ev, locked)
            previous_err = roller_err
            unconverged = (roller_err > tol_r) & (load >= floor)
            # Edge rollers carrying < SMALL_ROLLER_LOAD F_ref are tolerated unbalanced while
            # their residuals (and the held tilts' moments) add up to < SMALL_ROLLER_RESIDUAL
            # F_ref (5x inside the outer-ring check of spec C5, 1e-5 F_ref).
            small = unconverged & (load < small_load)
            if err < 1e-7 and not moving and not (unconverged & ~small).any():
                unbalanced = roller_err[small].sum() + self._held_moment(ev, locked)
                if unbalanced <= budget:
                    return delta, w, 'converged', it, it, err, ev
                if not unconverged.any():
                    break        # only held tilts are left unbalanced: iterating cannot help
            history.append(err)
            # Give up when the residual stops falling (the nested solver takes over) or accept
            # a stall below the stall tolerance as the nested solver does (spec 7.4).
            stalled = it >= FAST_SPAN and err > FAST_RATIO * history[-FAST_SPAN]
            if stalled and err < stall_tolerance and not moving \
                    and roller_err[unconverged].sum() + self._held_moment(ev, locked) <= budget:
                return delta, w, 'converged_stalled', it, it, err, ev
            if it == max_iterations or stalled:
                break
            step, d_w, du, limited = self._step(ev, r_g, free, scale, FAST_LIMITS,
                                                fixed if moving else None,
                                                accepted=~unconverged, locked=locked)
            # Tilts too: a light roller's tilt step (small rotational stiffness) would dig
            # its ends in; the roller end may move as far as its centre may.
            d_w = _clip_to_ring(du, d_w, FAST_ROLLER_REACH, 0.5 * self.geometry.l_we)
            # Rollers touching one raceway or none wait in their rest pose; loaded rollers
            # off the rib are seated with a balanced roller's rib load.
            both = (ev.q_i > 0.0) & (ev.q_o > 0.0)
            idle = None if both.all() else ~both[:, None]
            unseated = np.flatnonzero(both & (ev.q_f == 0.0))
            if unseated.size:
                seat = (self._flange_ratio[unseated] * ev.q_o[unseated] / self.geometry.c_f) \
                    ** (2.0 / 3.0)
            # Backtrack the joint step while the ring residual grows by more than FAST_GROWTH (a
            # roller entering or leaving contact at the edge of the load zone makes the full
            # step overshoot).
            for halving in range(FAST_HALVINGS + 1):
                alpha = 0.5 ** halving
                delta_try = delta + alpha * step
                if not limited and halving == 0:
                    delta_try[~free] = target[~free]          # exactly, not up to rounding
                w_try = w + alpha * d_w
                u_try = self._u(delta_try)
                if idle is not None:
                    w_try = np.where(idle, self._pose(u_try), w_try)
                if unseated.size:
                    d_f = np.einsum('ij,ij->i', u_try[unseated] - w_try[unseated],
                                    self._all.b_f[unseated]) - self.geometry.flange_gap
                    w_try[unseated] += ((seat - d_f) / math.cos(self.geometry.mu0))[:, None] \
                        * self._axis[unseated]
                ev_try = self._evaluate(self._all, u_try - w_try, w_try)
                r_try = loads + self._ring_force(ev_try)
                err_try = _max_abs(r_try * inv_scale)
                # A step that moves a prescription changes the problem: nothing to compare with.
                if err_try <= FAST_GROWTH * err or halving == FAST_HALVINGS or moving:
                    break
            if moving:
                fixed = np.where(free, 0.0, target - delta_try)
                moving = bool(fixed.any())
            delta, w, ev, r_g, err = delta_try, w_try, ev_try, r_try, err_try
        return delta, w, 'fast_failed', it, it, err, ev

    def _newton(self, loads, free, delta, w, opts: SolverOptions, t0, persist_freeze=0.0,
                rough=False):
        """
        Outer Newton on the free ring DOFs with the condensed tangent (spec 7.4).

        Rollers frozen at the slicing limit stay frozen once the ring residual is below
        ``persist_freeze`` (0 = never). ``rough``: stop at the ring tolerance without the
        final tightening of the rollers (a start for the fast path, not a result).
        """
        g = self.geometry
        f_ref, scale, inv_scale, tol_r, load_floor = self._scales(loads, free)
        limits = np.array([0.05, 0.05, 0.05, 5e-4, 5e-4])      # mm, mm, mm, rad, rad
        roller_its = 0

        held = (np.zeros(w.shape[0], dtype=bool),) * 2          # (frozen, tilt locked)

        def ring_state(delta_, w_, err_hint):
            # Near convergence, rollers frozen at the slicing limit are not iterated on again;
            # they follow the ring by the linear predictor only, so R_g(delta) stays smooth
            # (re-freezing them elsewhere in every trial made it noisy). Far from it, every
            # roller solve starts unfrozen (a roller frozen in a bad early state stays wrong).
            nonlocal roller_its
            tol = max(tol_r, 1e-4 * err_hint * f_ref)            # inexact Newton (spec 7.3)
            u = self._u(delta_)
            keep = held if err_hint < persist_freeze else (None, None)
            w_, ev_, ok_, frozen_, locked_, its_ = self._equilibrate(
                u, w_, tol, opts.max_roller_iterations, load_floor, keep[0], keep[1],
                SMALL_ROLLER_LOAD * f_ref)
            roller_its += its_
            r_g = loads + self._ring_force(ev_)
            err_ = _max_abs(r_g * inv_scale)
            return w_, ev_, r_g, err_, ok_ and tol <= tol_r, (frozen_, locked_)

        w, ev, r_g, err, tight, held = ring_state(delta, w, 1.0)
        trust = 1.0
        history = [err]
        status = 'max_iterations'
        iteration = 0
        while True:
            if err < opts.tolerance:
                if tight or rough:
                    status = 'converged'
                    break
                if iteration >= opts.max_iterations:
                    status = 'rollers_not_converged'
                    break
                iteration += 1
                w, ev, r_g, err, tight, held = ring_state(delta, w, 0.0)
                continue
            if iteration >= opts.max_iterations:
                status = 'max_iterations'
                break
            if opts.max_time_s is not None and time.perf_counter() - t0 > opts.max_time_s:
                status = 'time_limit'
                break
            iteration += 1
            step, dw, du, limited = self._step(ev, r_g, free, scale, limits * trust,
                                               locked=held[1])
            dw = _clip_to_ring(du, dw, 1e-6, half_length=0.5 * g.l_we)
            alpha = 1.0
            accepted = False
            for _ in range(10):                                  # Armijo on the max-norm
                trial = ring_state(delta + alpha * step, w + alpha * dw, err)
                if trial[3] <= (1.0 - 1e-4 * alpha) * err:
                    accepted = True
                    break
                alpha *= 0.5
            if not accepted:
                if err < opts.stall_tolerance:
                    w, ev, r_g, err, tight, held = ring_state(delta, w, 0.0)
                    status = 'converged_stalled'
                    break
                # Take the smallest step anyway and shrink the trust region.
                trust = max(trust * 0.25, 0.05)
            delta = delta + alpha * step
            w, ev, r_g, err, tight, held = trial
            if accepted and alpha == 1.0 and limited:
                trust = min(trust * 2.0, 32.0)
            elif alpha < 1.0:
                trust = max(trust * 0.5, 0.05)
            history.append(err)
            # Stall (spec 7.4): < 10 % progress over 5 iterations while below 1e-3.
            if len(history) > 5 and err < 1e-3 and err > 0.9 * history[-6] \
                    and err < opts.stall_tolerance:
                w, ev, r_g, err, tight, held = ring_state(delta, w, 0.0)
                if err < opts.stall_tolerance:
                    status = 'converged_stalled'
                    break
        return delta, w, status, iteration, roller_its, err, ev

    # ------------------------------------------------------------------ checks / tests
    def ring_residual(self, delta_si: Sequence[float], loads_si: Sequence[float] = (0,) * 5,
                      start: Optional[SolveState] = None):
        """
        Ring residual and condensed tangent at a given ring displacement (for checks C6/C7).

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
        delta = np.asarray(delta_si, dtype=float) * DISPLACEMENT_TO_INTERNAL
        loads = np.asarray(loads_si, dtype=float) * LOAD_TO_INTERNAL
        n = self.geometry.n_total
        w0 = start.w.copy() if start is not None else np.zeros((n, 3))
        w, ev, _, _, _, _ = self._equilibrate(self._u(delta), w0, 1e-9, 200)
        a_inv_p = _solve_batched(ev.a, ev.p)
        m = ev.p + ev.p @ a_inv_p
        k_c = -self._t_flat.T @ (m @ self.geometry.t_matrix).reshape(-1, 5)
        return loads + self._ring_force(ev), k_c


def _raceway_normals(g: Geometry):
    """In-plane generalised raceway normals a_c = (n_c,r, n_c,z, 0), inner and outer, (n, 3)."""
    a_i = np.zeros((g.n_total, 3))
    a_i[:, :2] = g.n_i
    a_o = np.zeros((g.n_total, 3))
    a_o[:, :2] = g.n_o
    return a_i, a_o


def _rest_pose(g: Geometry):
    """
    Linear map u -> w of the pose a roller takes when nothing loads it: w = M u + m0.

    The rib just touches the large end (delta_f = 0), the roller sits midway between the
    raceways (equal mid-slice approaches) and its tilt is half the ring's. Any pose without
    contact is an equilibrium up to the vanishing regularisation (spec 7.3 accepts it); this one
    is where an unloaded roller waits, so that it enters the load zone already at the rib
    instead of sliding there from w = 0 over many damped Newton steps.
    """
    a_i, a_o = _raceway_normals(g)
    e3 = np.zeros((g.n_total, 3))
    e3[:, 2] = 1.0
    lhs = np.stack([g.b_f, a_i + a_o, e3], axis=1)               # (n, 3, 3)
    rhs_u = np.stack([g.b_f, a_i, 0.5 * e3], axis=1)              # rows act on u = T delta
    lhs_inv = np.linalg.inv(lhs)
    pose_map = lhs_inv @ rhs_u                                    # (n, 3, 3)
    offset = lhs_inv @ np.array([-g.flange_gap, 0.0, 0.0])        # (n, 3)
    return pose_map, offset


def _flange_ratio(g: Geometry):
    """Q_f / Q_o of a balanced roller from rows 1-2 of S-12 (spec 6.1), (n,)."""
    lhs = np.stack([g.n_i + g.mu * g.f_i[:, :2], g.b_f[:, :2]], axis=2)   # columns Q_i, Q_f
    rhs = g.n_o - g.mu * g.f_o[:, :2]
    return np.linalg.solve(lhs, rhs[:, :, None])[:, 1, 0]


def _roller_step(a, r, locked, trust):
    """
    Newton step -A^-1 R of each roller (n, 3), limited to trust x (0.02 mm, 5e-4 rad) (7.3).

    Rollers in ``locked`` keep their tilt: their step solves the translational 2x2 block.
    Returns (step, limited).
    """
    step = -_solve_batched(a, r)
    if locked.any():
        step[locked, :2] = -_solve_batched(a[locked, :2, :2], r[locked, :2])
        step[locked, 2] = 0.0
    return _limit_roller_step(step, trust)


def _limit_roller_step(step, trust):
    """Scale each roller step (n, 3) to trust x (0.02 mm, 5e-4 rad) (spec 7.3): (step, cut)."""
    limit = trust * np.minimum(
        0.02 / np.maximum(np.abs(step[:, :2]).max(axis=1), 1e-300),
        5e-4 / np.maximum(np.abs(step[:, 2]), 1e-300))
    return step * np.minimum(limit, 1.0)[:, None], limit < 1.0


def _clip_to_ring(du, dw, min_reach, half_length=None):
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


def _max_abs(v) -> float:
    """Largest |v_i| of a short vector (the 5 ring DOFs), NaN if any is; no numpy overhead."""
    values = [abs(x) for x in v.tolist()]
    return max(values) if sum(values) == sum(values) else math.nan     # NaN != NaN


def _adjugate_index():
    """
    Gather index of the adjugate of a flattened 3x3 a: adj = a[i0] a[i1] - a[i2] a[i3].

    Returned as one (36,) index into the 9 entries, rows i0..i3 of 9 each.
    """
    rows = [[], [], [], []]
    for i in range(3):
        for j in range(3):           # inverse[i][j] = cofactor[j][i] / det
            r1, r2, c1, c2 = (j + 1) % 3, (j + 2) % 3, (i + 1) % 3, (i + 2) % 3
            for row, k in zip(rows, (3 * r1 + c1, 3 * r2 + c2, 3 * r1 + c2, 3 * r2 + c1)):
                row.append(k)
    return np.array(rows).ravel()


_ADJ = _adjugate_index()


def _inverse_batched(a, locked=None):
    """
    Inverse of a stack of 3x3 matrices (n, 3, 3) by the adjugate (one vectorised pass).

    A roller matrix can be numerically singular (a near-rigid rib next to the 1e-3 N/mm
    regularisation); those rollers get the pseudo-inverse. Rows in ``locked`` (n,) bool get
    the inverse of their translational 2x2 block, padded with zeros (tilt held).
    """
    if locked is not None and locked.any():
        a = a.copy()
        a[locked, 2, :2] = a[locked, :2, 2] = 0.0
        a[locked, 2, 2] = 1.0
        inv = _inverse_batched(a)
        inv[locked, 2, 2] = 0.0
        return inv
    f = a.reshape(-1, 9)
    g = f[:, _ADJ].reshape(-1, 4, 9)
    adj = g[:, 0] * g[:, 1] - g[:, 2] * g[:, 3]
    det = np.add.reduce(f[:, :3] * adj[:, ::3], axis=1)
    if np.minimum.reduce(np.abs(det)) > 0.0 and math.isfinite(np.add.reduce(det)):
        return (adj / det[:, None]).reshape(-1, 3, 3)
    with np.errstate(divide='ignore', invalid='ignore'):
        inv = adj / det[:, None]
    bad = ~np.isfinite(inv).all(axis=1)
    inv[bad] = np.linalg.pinv(a[bad]).reshape(-1, 9)
    return inv.reshape(-1, 3, 3)


def _solve_batched(a, b):
    """
    Solve A x = b for a stack of 3x3 A; b is (n, 3) or (n, 3, k) (LU, backward stable).

    Rollers whose matrix is numerically singular fall back to the least-squares solution.
    The roller line searches keep LU; the joint step uses the cheaper adjugate
    (:func:`_inverse_batched`). Using the adjugate here too moved one seeded case over a stall
    boundary (outer-ring check C5 failed by 14 N against a 9 N tolerance).
    """
    vector = b.ndim == 2
    rhs = b[:, :, None] if vector else b
    try:
        x = np.linalg.solve(a, rhs)
    except np.linalg.LinAlgError:
        x = np.stack([np.linalg.lstsq(a_j, b_j, rcond=None)[0] for a_j, b_j in zip(a, rhs)])
    return x[:, :, 0] if vector else x


def _subset_eval(ev: _Eval, mask) -> _Eval:
    out = _Eval()
    for name in _Eval._per_roller:
        setattr(out, name, getattr(ev, name)[mask])
    return out
