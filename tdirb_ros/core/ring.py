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
The ring problem every strategy shares (docs/solver.md).

* :func:`scales` - how a load case is measured: F_ref, the ring scale, roller tolerances;
* :func:`cold_start` - where a solve without a warm start begins (with play: in contact);
* :func:`condense` and :func:`joint_step` - the rollers eliminated from the joint tangent,
  and the Newton step of ring and rollers together;
* :class:`Attempt` - where a strategy ended.

Units: N / mm / rad.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Optional

import numpy as np

from .contact import Evaluation
from .linalg import inverse_batched, most_along
from .results import SolveStatus
from .rollers import RollerSolver

# Cold start: free translations this far [mm] along the applied force, rollers at w = 0.
COLD_START_MM = 0.03
# Secant steps of the search for the ring motion that takes up a clearance (a few suffice: the
# deepest approach is piecewise linear in the motion).
PLAY_SECANT_STEPS = 6
# A free DOF whose condensed stiffness is below this share of the stiffest has none (the
# contact tangents of the rollers that hold it are zero, not merely small).
NO_STIFFNESS_RATIO = 1e-9


class Attempt(NamedTuple):
    """Where one strategy ended: the state, why it stopped, the work it did (core units)."""

    delta: np.ndarray           # ring displacement (5,)
    w: np.ndarray               # roller motions (n, 3)
    status: SolveStatus
    iterations: int             # outer (ring) iterations
    roller_iterations: int
    residual: float             # max scaled ring residual at (delta, w)
    evaluation: Evaluation      # the contact state at (delta, w), with tangents
    lowest: float = math.inf    # the lowest ring residual on the way (nested Newton)


class Scales(NamedTuple):
    """Scaling of one load case: F_ref, ring scale and its inverse, roller tolerance, floor."""

    f_ref: float
    ring: np.ndarray            # (5,) N, N, N, N mm, N mm
    inverse: np.ndarray         # 1 / ring on the free DOFs, 0 on the prescribed ones
    roller_tolerance: float
    load_floor: float


def scales(rollers: RollerSolver, loads, free) -> Scales:
    """
    Return the scales of a load case: the scaled ring error is max |R_g * inverse|.

    F_ref is the largest of the force, the moment over r_C and 1 kN. Rollers are solved to
    1e-8 F_ref (at least 1e-5 N) and those below 10 times that are accepted as they are.
    """
    g = rollers.geometry
    f_ref = max(load_measure(loads, g.r_c), 1000.0)
    scale = np.array([f_ref] * 3 + [f_ref * g.r_c] * 2)
    tol_r = max(1e-8 * f_ref, 1e-5)
    return Scales(f_ref, scale, np.where(free, 1.0 / scale, 0.0), tol_r, 10.0 * tol_r)


def load_measure(loads, r_c: float) -> float:
    """Return how heavily ``loads`` (core units) load a bearing: the larger of |F|, |M| / r_C."""
    fx, fy, fz, mx, my = loads.tolist()
    return max(math.sqrt(fx * fx + fy * fy + fz * fz), math.hypot(mx, my) / r_c)


def cold_start(rollers: RollerSolver, loads, free, prescribed, take_up_play=True):
    """
    Return the cold start (delta, w): COLD_START_MM along the applied force, w = 0.

    A bearing with play (raceway clearance > 0) would have no roller in contact there and so
    no stiffness to step with: its ring moves further along the force until the rollers, in
    their rest pose, touch as deeply as they would without the play (:func:`close_play`).
    A ring tilted at the start (prescribed tilts) would dig one end of every roller at w = 0
    into its raceway: the rollers start in their rest pose, tilted with the ring, and the
    loaded ones seated on their rib with the rib load of a balanced roller (in the rest pose
    the rib only touches).
    """
    delta = np.zeros(5)
    w = np.zeros((rollers.geometry.n_total, 3))
    force = np.where(free[:3], loads[:3], 0.0)
    norm = np.linalg.norm(force)
    if norm > 0.0:
        delta[:3] = COLD_START_MM * force / norm
    delta[~free] = prescribed[~free]
    if take_up_play and rollers.geometry.clearance > 0.0 and norm > 0.0:
        delta, w = close_play(rollers, delta, force / norm)
    if delta[3:].any():
        cm = rollers.contact
        u = cm.u(delta)
        w = rollers.rest_pose(u)
        ev = cm.evaluate(cm.rollers, u - w, w)
        loaded = np.flatnonzero((ev.q_i > 0.0) & (ev.q_o > 0.0) & (rollers.geometry.c_f > 0.0))
        w[loaded] = rollers.rib_seat(loaded, u[loaded], w[loaded], ev.q_o[loaded])
    return delta, w


def like_units(geometry) -> np.ndarray:
    """Return the ring DOFs' like units (5,): 1 for the translations, 1 / r_C for the tilts."""
    return np.array([1.0, 1.0, 1.0, 1.0 / geometry.r_c, 1.0 / geometry.r_c])


def rest_approaches(rollers: RollerSolver, delta):
    """Return (the raceway slice approaches (n, 2, n_s), w) at ``delta``, rollers in rest pose."""
    cm = rollers.contact
    u = cm.u(delta)
    w = rollers.rest_pose(u)
    return cm.approaches(cm.rollers, u - w, w)[0], w


def close_play(rollers: RollerSolver, delta, direction):
    """
    Move the ring from ``delta`` along ``direction`` (3,) until the play is taken up.

    With every roller in its rest pose both raceway approaches of a roller are reduced by the
    clearance g exactly, so the deepest approach m(t) at a ring motion t along the direction is
    that of the bearing without play minus g. The ring goes to where m(t) = m(0) + g, found by
    secant steps (m is piecewise linear). Returns (delta, w) with the rollers in rest pose.
    """
    g = rollers.geometry.clearance

    def deepest(t):
        trial = delta.copy()
        trial[:3] += t * direction
        approach, w = rest_approaches(rollers, trial)
        return float(approach.max()), trial, w

    target = deepest(0.0)[0] + g
    t_a, m_a = 0.0, target - g
    t_b = g
    m_b, trial, w = deepest(t_b)
    for _ in range(PLAY_SECANT_STEPS):
        if m_b == m_a or abs(m_b - target) <= 1e-3 * g:
            break
        t_a, m_a, t_b = t_b, m_b, t_b + (target - m_b) * (t_b - t_a) / (m_b - m_a)
        m_b, trial, w = deepest(t_b)
    return trial, w


def rigid_stop(rollers: RollerSolver, loads, free, prescribed):
    """
    Return where a rigid bearing under ``loads`` comes to rest in its play, pushed elastic.

    With every roller in its rest pose (midway between its raceways, both approaches of a
    slice equal) the slice approaches are affine in the ring motion, so the motions that keep
    every slice clear form a polytope and a rigid ring goes to its vertex of the most work
    F.delta: a linear program (:func:`.linalg.most_along`; None where it has no optimum, e.g.
    a free DOF that nothing holds). Its multipliers give the rigid roller loads; the ring is
    then pushed into the touching slices by the elastic approach each roller needs (Eq. (12)
    inverted; least squares). Returns (delta, w): the prescribed DOFs at ``prescribed``, the
    rollers in rest pose.
    """
    cm, g = rollers.contact, rollers.geometry
    idx = np.flatnonzero(free)
    unit = like_units(g)[idx]                   # 1 mm at the contact radius

    def approaches(delta):              # the inner (= outer) approach of every slice
        return rest_approaches(rollers, delta)[0][:, 0, :].reshape(-1)

    base = np.where(free, 0.0, prescribed)
    b = approaches(base)
    a = np.stack([approaches(base + unit[k] * np.eye(5)[i]) - b for k, i in enumerate(idx)],
                 axis=1)
    found = most_along(a, -b, loads[idx] * unit)
    if found is None:
        return None
    x, lam = found
    # Each row is half a slice's closure n.delta (the roller midway), so F = sum lambda n / 2:
    # a roller's load is half its rows' multipliers. Each raceway needs about the approach of
    # that load spread over the whole length (the crown only makes it deeper: the push falls
    # short, not past).
    lam = lam.reshape(g.n_total, -1)
    need = np.repeat((0.5 * lam.sum(axis=1) / (g.n_slices * cm.cdl)) ** 0.9, lam.shape[1])
    touching = lam.reshape(-1) > 0.0
    delta = base.copy()
    delta[idx] += x * unit
    if touching.any():
        delta[idx] += np.linalg.lstsq(a[touching], need[touching], rcond=None)[0] * unit
    return delta, rollers.rest_pose(cm.u(delta))


def condense(rollers: RollerSolver, ev, accepted=None, locked=None):
    """
    Condensed ring tangent K_c (5, 5) and the rollers' condensed residual (5,) (S-14).

    Block elimination in one pass: x = A^-1 [P T | R] (n, 3, 6) and y = P x give the condensed
    tangent -T^T P (I + A^-1 P) T and T^T P A^-1 R together; x is returned for the roller
    predictor dw = -A^-1 (R + P T d_delta) = -x [d_delta; 1]. Rollers in ``accepted`` keep
    their residual out of it, rollers in ``locked`` their tilt (see :func:`joint_step`).
    """
    p_t = ev.p @ rollers.geometry.t_matrix                       # (n, 3, 5)
    x = inverse_batched(ev.a, locked) @ np.concatenate([p_t, ev.r[:, :, None]], axis=2)
    if accepted is not None:
        x[accepted, :, 5] = 0.0
    y = ev.p @ x
    y[:, :, :5] += p_t
    condensed = rollers.contact.t_flat_t @ y.reshape(-1, 6)      # (5, 6)
    return -condensed[:, :5], condensed[:, 5], x


def stiffless_dof(rollers: RollerSolver, ev, free) -> Optional[int]:
    """
    Return a free DOF that the condensed tangent at ``ev`` leaves without stiffness, or None.

    The tangent is compared in like units (tilts over the pitch radius, N/mm throughout): an
    eigenvalue below NO_STIFFNESS_RATIO of the largest is none; its DOF is the largest
    component of that eigenvector.
    """
    idx = np.flatnonzero(free)
    if idx.size == 0:
        return None
    units = like_units(rollers.geometry)
    k_c = condense(rollers, ev)[0][np.ix_(idx, idx)] * np.outer(units[idx], units[idx])
    values, vectors = np.linalg.eigh(0.5 * (k_c + k_c.T))
    scale = np.abs(values).max()
    weakest = int(np.argmin(np.abs(values)))
    if scale > 0.0 and abs(values[weakest]) > NO_STIFFNESS_RATIO * scale:
        return None
    return int(idx[np.argmax(np.abs(vectors[:, weakest]))])


def joint_step(rollers: RollerSolver, ev, r_g, free, scale, limits, fixed=None, accepted=None,
               locked=None, damping=None):
    """
    Newton step of ring and rollers together by block elimination (S-14).

    ``fixed`` (5,) gives the step of the displacement-controlled DOFs (a changed
    prescription; default 0): the free DOFs and the rollers then follow it consistently (the
    first-order predictor). Returns (d_delta, d_w, d_u, limited) with d_delta limited to
    ``limits`` (whole step scaled), or the unbalanced-load direction when the condensed
    tangent is singular. Rollers in ``accepted`` (n,) bool keep their residual (barely touching
    or frozen at the slicing limit: correcting it would move them far on their nearly singular
    A); they only follow the ring. Rollers in ``locked`` keep their tilt (their tangent is
    condensed over the translations only). ``damping`` (5,): subtracted from the diagonal of
    the condensed tangent (an implicit pseudo-time step, :func:`.newton.pseudo_transient`).
    """
    k_c, condensed_r, x = condense(rollers, ev, accepted, locked)
    if damping is not None:
        k_c = k_c - np.diag(damping)
    rhs = condensed_r - r_g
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
    du = rollers.contact.u(step)
    d_w = -(x @ extended)
    return step, d_w, du, ratio > 1.0
