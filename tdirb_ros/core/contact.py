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
Contact mechanics of every roller at once: approaches, contact laws, residuals, tangents.

The slice and rib laws and the roller residuals and tangents they add up to are those of
docs/model.md ("Contact" and "Equilibrium").

One evaluation of all 2 Z rollers is three small matmuls over bases that depend only on the
geometry: the approach basis maps a roller's relative motion to its slice and rib approaches,
the power laws give slice and rib loads, and the response basis maps a dozen moments of those
loads to the ring force, the roller residual and the tangents.

Units: N / mm / rad. Array axes: rollers ``(n,)`` with ``n = 2 Z`` (row-major, row 0 = the
paper's row M = 1), in-plane vectors ``(n, 3)`` as (r, z, rot), tangents ``(n, 3, 3)``, slices
``(n, 2, n_s)`` as (inner, outer) raceway.
"""

from __future__ import annotations

from contextlib import contextmanager
import math

import numpy as np

from .geometry import Geometry, raceway_normals
from .units import MPA_TO_PA

# Coefficients of one roller's contact state, the columns an evaluation reduces the slices
# and the rib to (for the inner contact c = i and the outer c = o):
# Q_c = sum q, M_c = sum q s_k, sum q s_k^2 (unused), S_c = sum k (1, s_k, s_k^2) with the
# slice tangents k; then the rib load Q_f and tangent k_f, the roller motion w, and a 1.
Q_I, M_I, Q_O, M_O = 0, 1, 3, 4
S_I, S_O = (6, 7, 8), (9, 10, 11)
Q_F, K_F = 12, 13
W = slice(14, 17)
ONE = 17
N_COEFFICIENTS = 18
# What the response basis maps those coefficients to, per roller: the force on the inner
# ring G_i + G_f + mu Q_i f_i (Eq. S-13), the roller residual R_w with the regularisation
# -k_reg w and without it (Eq. S-12), and the tangents P = dR_w/du and A = dR_w/dw (S-14).
RING = slice(0, 3)
R_W = slice(3, 6)
R_W_BARE = slice(6, 9)
P = slice(9, 18)
A = slice(18, 27)
N_RESPONSES = 27


class Evaluation:
    """Contact state of a set of rollers: residuals, loads and tangents (S-11..S-14)."""

    __slots__ = ('residuals', 'a', 'p', 'ring', 'q_i', 'q_o', 'q_f', 'slices')

    @property
    def r(self):
        """Roller residual R_w (n, 3), S-12 (``residuals[:, 1]`` is it without k_reg w)."""
        return self.residuals[:, 0]

    def take(self, idx, other: 'Evaluation') -> None:
        """Copy the per-roller arrays of ``other`` into rows ``idx`` of this state."""
        for name in self.__slots__:
            getattr(self, name)[idx] = getattr(other, name)

    def subset(self, mask) -> 'Evaluation':
        """Return the state of the rollers selected by ``mask`` (index or bool array)."""
        out = Evaluation()
        for name in self.__slots__:
            setattr(out, name, getattr(self, name)[mask])
        return out


class RollerSet:
    """
    Per-roller constant matrices of a set of rollers: every evaluation is three small matmuls.

    ``approach_basis`` (n, 6, 2 n_s + 1) maps x = (u - w, w) to the raceway slice approaches
    (inner slices, outer slices) and the rib approach before the gaps (S-11): slice k of
    contact c has b_ck = a_c + l_k e3 with a_c = (n_c,r, n_c,z, 0) and l_k = -s s_k.

    ``response_basis`` (n, N_COEFFICIENTS, N_RESPONSES) maps the coefficients named at the top
    of this module to the responses named there; ``force_basis`` is its RING and R_W columns
    (an evaluation without tangents).
    """

    __slots__ = ('approach_basis', 'response_basis', 'force_basis', 'b_f', 'friction_terms',
                 'per_row', 'rows')

    def __init__(self, geo: Geometry):
        n, n_s = geo.n_total, geo.s_k.size
        a_i, a_o = raceway_normals(geo)
        e = np.zeros((n, 3))
        e[:, 2] = -geo.sign                                   # lever sign folded in
        lever_k = e[:, :, None] * geo.s_k                     # (n, 3, n_s): l_k e3
        basis = np.zeros((n, 6, 2 * n_s + 1))
        basis[:, :3, :n_s] = a_i[:, :, None] + lever_k
        basis[:, 3:, n_s:2 * n_s] = a_o[:, :, None] + lever_k
        basis[:, :3, 2 * n_s] = geo.b_f
        self.approach_basis = basis
        self.response_basis = _response_basis(geo, a_i, a_o, e)
        self.force_basis = np.ascontiguousarray(self.response_basis[:, :, :R_W_BARE.stop])
        self.b_f = geo.b_f
        # a_i, e, a_o, f_i, f_o per roller: what the friction mobilisation adds is built of them.
        self.friction_terms = np.stack([a_i, e, a_o, geo.f_i, geo.f_o], axis=1)   # (n, 5, 3)
        # The bases differ only between the rows (azimuth enters through T, not here): for
        # the whole bearing, one matmul per row instead of one per roller.
        self.rows = geo.n_rows
        self.per_row = tuple(np.ascontiguousarray(b[::geo.n_rollers]) for b in
                             (self.approach_basis, self.response_basis, self.force_basis))

    def subset(self, idx) -> 'RollerSet':
        """Return the matrices of rollers ``idx`` (evaluated one matmul per roller)."""
        new = object.__new__(RollerSet)
        for name in ('approach_basis', 'response_basis', 'force_basis', 'b_f', 'friction_terms'):
            setattr(new, name, getattr(self, name)[idx])
        new.per_row = None
        return new

    def apply(self, which: int, x):
        """Return x (n, k) times basis ``which`` (0 approach, 1 response, 2 force), (n, m)."""
        if self.per_row is not None:
            basis = self.per_row[which]
            out = x.reshape(self.rows, -1, x.shape[1]) @ basis
            return out.reshape(x.shape[0], basis.shape[2])
        basis = (self.approach_basis, self.response_basis, self.force_basis)[which]
        return (x[:, None, :] @ basis)[:, 0, :]


def _response_basis(geo: Geometry, a_i, a_o, e):
    """
    Return the linear map from a roller's contact coefficients to its responses (S-12..S-14).

    A raceway contact c with generalised normal a_c and lever e = (0, 0, -s) carries the
    generalised force Q_c a_c + M_c e; its stiffness is K_c = S0 a a^T + S1 (a e^T + e a^T)
    + S2 e e^T. Friction adds mu Q_c f_c (inner) and -mu Q_o f_o (outer), the rib b_f Q_f and
    k_f b_f b_f^T. P holds what the inner ring's motion u drives (inner contact and rib);
    A = dR_w/dw holds both contacts, the rib and the regularisation -k_reg.
    """
    n = geo.n_total
    mu = geo.mu

    def outer(x, y):
        return (x[:, :, None] * y[:, None, :]).reshape(n, 9)

    resp = np.zeros((n, N_COEFFICIENTS, N_RESPONSES))
    inner_force = a_i + mu * geo.f_i                     # per unit Q_i
    outer_force = -(a_o - mu * geo.f_o)                  # per unit Q_o, on the roller
    for block in (RING, R_W, R_W_BARE):
        resp[:, Q_I, block] = inner_force
        resp[:, M_I, block] = e
        resp[:, Q_F, block] = geo.b_f
    for block in (R_W, R_W_BARE):
        resp[:, Q_O, block] = outer_force
        resp[:, M_O, block] = -e
    resp[:, W, R_W] = -np.diag(geo.k_reg)               # R_w - k_reg w
    inner_stiffness = {S_I[0]: outer(a_i, a_i) + mu * outer(geo.f_i, a_i),
                       S_I[1]: outer(a_i, e) + outer(e, a_i) + mu * outer(geo.f_i, e),
                       S_I[2]: outer(e, e),
                       K_F: outer(geo.b_f, geo.b_f)}
    for coefficient, value in inner_stiffness.items():
        resp[:, coefficient, P] = value
        resp[:, coefficient, A] = -value
    resp[:, S_O[0], A] = -(outer(a_o, a_o) - mu * outer(geo.f_o, a_o))
    resp[:, S_O[1], A] = -(outer(a_o, e) + outer(e, a_o) - mu * outer(geo.f_o, e))
    resp[:, S_O[2], A] = -outer(e, e)
    resp[:, ONE, A] = -np.diag(geo.k_reg).ravel()        # A - k_reg
    return resp


class ContactModel:
    """
    The contact laws of one bearing, precomputed from its geometry (N / mm / rad).

    ``evaluated_rollers`` counts the roller evaluations done so far (a machine-free measure
    of work; :attr:`evaluations` in whole-bearing equivalents).
    """

    def __init__(self, g: Geometry):
        self.geometry = g
        self.rollers = RollerSet(g)
        self.t_flat = g.t_matrix.reshape(-1, 5)           # (3n, 5) for u = T delta, T^T g
        self.t_flat_t = np.ascontiguousarray(self.t_flat.T)
        self.cdl = g.c_slice * g.dl
        self.dcdl = 10.0 / 9.0 * self.cdl                   # slice tangent factor (S-14)
        self.moments = np.column_stack([np.ones_like(g.s_k), g.s_k, g.s_k ** 2])  # (n_s, 3)
        self.gaps = self._gaps(g.clearance)                   # (2 n_s + 1,)
        self.ones = np.ones((g.n_total, 1))                 # the ONE coefficient column
        # Hertz pressure squared per newton of slice load, Pa^2/N (p0 is sqrt(q) times its
        # square root), for the slice loads laid out (row, roller, contact, slice).
        r_eq = np.stack([g.r_eq_i, g.r_eq_o], axis=1)[:, None]       # (rows, 1, 2, n_s)
        self.pressure_factor = (hertz_pressure(1.0 / g.dl, r_eq, g.e_star) * MPA_TO_PA) ** 2
        self.evaluated_rollers = 0
        self.mobilisation = 0.0      # Q_m of the present solve, N (see light_load_mobilisation)

    @property
    def evaluations(self) -> float:
        """Whole-bearing evaluations done so far (a line search on 3 of 80 rollers: 3/80)."""
        return self.evaluated_rollers / self.geometry.n_total

    def _gaps(self, clearance):
        """Return what every approach starts behind: crown drop + clearance, and the rib gap."""
        g = self.geometry
        crown_gap = g.h_k + clearance
        return np.concatenate([crown_gap, crown_gap, [g.flange_gap]])

    def light_load_mobilisation(self, f_ref: float) -> float:
        """
        Return Q_m [N] for a bearing load F_ref: Q_m (1 - F_ref/F_light) below F_light, else 0.

        The paper's friction law leaves a roller whose contact spans less than 2 mu h_D
        without moment equilibrium; under light bearing loads every roller is such a roller.
        There friction is mobilised with the roller load instead (:meth:`_mobilise`), fading
        out linearly so that results stay continuous in the load.
        """
        g = self.geometry
        if g.mu <= 0.0 or g.friction_mobilisation <= 0.0 or f_ref >= g.light_load:
            return 0.0
        return g.friction_mobilisation * (1.0 - f_ref / g.light_load)

    @contextmanager
    def mobilised_friction(self, q_m: float):
        """Evaluate with the light-load friction mobilisation Q_m [N] inside the block."""
        kept = self.mobilisation
        self.mobilisation = q_m
        try:
            yield
        finally:
            self.mobilisation = kept

    @contextmanager
    def clearance(self, clearance_mm: float):
        """Evaluate with another raceway clearance [mm] inside the ``with`` block."""
        kept = self.gaps
        self.gaps = self._gaps(clearance_mm)
        try:
            yield
        finally:
            self.gaps = kept

    def u(self, delta):
        """Inner-ring motion at every roller centre, u = T delta (S-10), (n, 3)."""
        return (self.t_flat @ delta).reshape(-1, 3)

    def ring_force(self, ev: Evaluation):
        """Sum over rollers of T^T g_j with g_j = -(G_i + G_f + mu Q_i f_i)  (S-13), (5,)."""
        return -(self.t_flat_t @ ev.ring.reshape(-1))

    def outer_ring_force(self, ev: Evaluation):
        """
        Sum over rollers of T^T (G_o - mu Q_o f_o) from the outer slice loads, (5,).

        The outer-ring balance check: it uses the outer slice loads themselves, independent of
        the residual the solver drove to zero.
        """
        g = self.geometry
        outer_gen = np.empty((g.n_total, 3))
        outer_gen[:, :2] = g.n_o * ev.q_o[:, None]
        outer_gen[:, 2] = -g.sign * (ev.slices[:, 1] @ g.s_k)
        outer_gen -= (g.mu * self.mobilised(ev.q_o) * ev.q_o)[:, None] * g.f_o
        return self.t_flat_t @ outer_gen.reshape(-1)

    def energy(self, ev: Evaluation, w) -> float:
        """
        Elastic energy of every contact and the regularisation at the state ``ev`` (N mm).

        Without friction the law is conservative: the ring force and R_w are minus its
        gradients in the ring and roller motions (slice q = c dl d^(10/9) stores 9/19 q d,
        the rib Q_f = c_f d^(3/2) stores 2/5 Q_f d, k_reg w stores k_reg w^2 / 2).
        """
        slices = float((ev.slices * np.power(ev.slices / self.cdl, 0.9)).sum())
        rib = 0.0
        if self.geometry.c_f > 0.0:
            rib = float((ev.q_f * np.power(ev.q_f / self.geometry.c_f, 2.0 / 3.0)).sum())
        return 9.0 / 19.0 * slices + 0.4 * rib + 0.5 * float((self.geometry.k_reg * w * w).sum())

    def mobilised(self, q):
        """Share of the friction coefficient a contact carrying ``q`` [N] has (see _mobilise)."""
        q_m = self.mobilisation
        if q_m <= 0.0:
            return np.ones_like(q)
        return 1.0 - (1.0 - np.clip(q / q_m, 0.0, 1.0)) ** 3

    def clearance_rates(self, ev: Evaluation):
        """
        Rates of the ring force and roller residual with the raceway clearance, per mm.

        A larger clearance g lowers every raceway slice approach by as much, so dq/dg = -k for
        every slice: dQ_c/dg = -sum k and dM_c/dg = -sum k s_k. Returns (d ring, d R_w), each
        (n, 3), at the state ``ev`` (the slice tangents follow from its slice loads).
        """
        n = ev.slices.shape[0]
        k = self.dcdl * np.power(ev.slices / self.cdl, 0.1)   # q = c dl d^(10/9) -> k(q)
        coef = np.zeros((n, N_COEFFICIENTS))
        sums = k @ self.moments[:, :2]                        # (n, 2, 2): sum k, sum k s
        coef[:, Q_I], coef[:, M_I] = -sums[:, 0, 0], -sums[:, 0, 1]
        coef[:, Q_O], coef[:, M_O] = -sums[:, 1, 0], -sums[:, 1, 1]
        out = self.rollers.apply(2, coef)
        return out[:, RING], out[:, R_W]

    def approaches(self, rs: RollerSet, d, w):
        """Return the raceway slice and rib approaches, unclipped (S-11): (n, 2, n_s), (n,)."""
        full = rs.apply(0, np.concatenate([d, w], axis=1)) - self.gaps  # (n, 2 n_s + 1)
        n_s = self.gaps.size // 2
        return full[:, :2 * n_s].reshape(-1, 2, n_s), full[:, 2 * n_s]

    def contact_law(self, approach, d_f):
        """Slice loads q and tangents k (S-6, S-14); rib load and tangent (S-8)."""
        pos = np.maximum(approach, 0.0)
        root = np.cbrt(np.cbrt(pos))                 # delta^(1/9), 2x faster than ** (1/9)
        q = self.cdl * pos * root                    # q = c dl <delta>^(10/9)   Eq. (12), S-6
        pos_f = np.maximum(d_f, 0.0)
        sqrt_f = np.sqrt(pos_f)
        c_f = self.geometry.c_f
        return q, self.dcdl * root, c_f * pos_f * sqrt_f, 1.5 * c_f * sqrt_f   # Eq. (15)

    def evaluate(self, rs: RollerSet, d, w, jacobian=True) -> Evaluation:
        """
        Contact state of a set of rollers for relative motion d = u - w and roller motion w.

        Implements the approaches (S-11), the slice law (S-6), the rib law (S-8), the roller
        residual (S-12) and, with ``jacobian``, the tangents P and A (S-14). The slice loads
        are kept in ``ev.slices`` (n, 2, n_s).
        """
        self.evaluated_rollers += w.shape[0]
        approach, d_f = self.approaches(rs, d, w)
        q, k, q_f, k_f = self.contact_law(approach, d_f)
        ev = self.assemble(rs, w, q, k, q_f, k_f, jacobian)
        ev.slices = q
        return ev

    def assemble(self, rs: RollerSet, w, q, k, q_f, k_f, jacobian=True) -> Evaluation:
        """Roller residual (S-12) and tangents (S-14) from slice and rib loads/tangents."""
        n = w.shape[0]
        n_s = q.shape[2]
        moments = (np.concatenate([q, k], axis=1).reshape(-1, n_s) @ self.moments) \
            .reshape(n, 12)          # Q, M, sum q s^2 per contact, then S per contact
        coef = np.concatenate([moments, q_f[:, None], k_f[:, None], w, self.ones[:n]], axis=1)
        out = rs.apply(1 if jacobian else 2, coef)
        ev = Evaluation()
        ev.ring = out[:, RING]
        ev.residuals = out[:, R_W.start:R_W_BARE.stop].reshape(n, 2, 3)   # with, without k_reg
        ev.q_i, ev.q_o, ev.q_f = moments[:, Q_I], moments[:, Q_O], q_f
        if not jacobian:
            ev.a = ev.p = None
        else:
            ev.p = out[:, P].reshape(n, 3, 3)
            ev.a = out[:, A].reshape(n, 3, 3)
        if self.mobilisation > 0.0:
            self._mobilise(rs, ev, moments)
        return ev

    def _mobilise(self, rs: RollerSet, ev: Evaluation, moments) -> None:
        """
        Replace the bases' full friction mu Q f by mu phi(Q) Q f, in place.

        phi(Q) = 1 - (1 - Q/Q_m)^3 below Q_m and 1 above (smooth to the first derivative):
        a contact carrying Q_m or more has the paper's full friction exactly. The difference
        c(Q) = -mu Q (1 - x)^3, x = Q/Q_m, has the rate c'(Q) = -mu (1 - x)^2 (1 - 4 x), which
        enters the tangents along grad Q_i = S0_i a_i + S1_i e and grad Q_o = S0_o a_o + S1_o e.
        """
        q_m, mu = self.mobilisation, self.geometry.mu
        x = moments[:, (Q_I, Q_O)] / q_m                                # (n, 2)
        light = (x > 0.0) & (x < 1.0)
        if not light.any():
            return
        rest = np.where(light, 1.0 - x, 0.0)
        c = -mu * moments[:, (Q_I, Q_O)] * rest ** 3                    # (n, 2)
        terms = rs.friction_terms
        a_i, e, a_o, f_i, f_o = (terms[:, k] for k in range(5))
        ev.ring += c[:, :1] * f_i
        ev.residuals += (c[:, :1] * f_i + c[:, 1:] * f_o)[:, None, :]
        if ev.p is None:
            return
        rate = -mu * rest ** 2 * (1.0 - 4.0 * x)                        # (n, 2)
        grad_i = moments[:, S_I[0], None] * a_i + moments[:, S_I[1], None] * e
        grad_o = moments[:, S_O[0], None] * a_o + moments[:, S_O[1], None] * e
        inner = (rate[:, 0, None] * f_i)[:, :, None] * grad_i[:, None, :]
        ev.p += inner
        ev.a += (rate[:, 1, None] * f_o)[:, :, None] * grad_o[:, None, :] - inner


def hertz_pressure(line_load, r_eq, e_star):
    """
    Hertz maximum line-contact pressure p0 = sqrt(q' E* / (pi R_eq)).

    Parameters
    ----------
    line_load : array
        Line load q' = q / dl [N/mm].
    r_eq : array
        Equivalent radius [mm].
    e_star : float
        E / (2 (1 - nu^2)) [MPa].

    Returns
    -------
    array
        Pressure [MPa].

    """
    return np.sqrt(np.maximum(line_load, 0.0) * e_star / (math.pi * r_eq))
