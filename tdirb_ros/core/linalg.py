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

"""Small dense linear algebra: stacks of 3x3 systems, short max-norms, a small linear program."""

from __future__ import annotations

import math

import numpy as np

# The linear program's pivots (a few per variable are usual).
LP_PIVOTS = 200
# Degenerate pivots in a row after which the pricing turns to Bland's rule (no cycles).
LP_STALL = 10
# Relative zero of the linear program (pivots, reduced costs, ties).
LP_ZERO = 1e-12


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


def inverse_batched(a, locked=None):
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
        inv = inverse_batched(a)
        inv[locked, 2, 2] = 0.0
        return inv
    f = a.reshape(-1, 9)
    g = f[:, _ADJ].reshape(-1, 4, 9)
    adj = g[:, 0] * g[:, 1] - g[:, 2] * g[:, 3]
    terms = f[:, :3] * adj[:, ::3]
    det = terms[:, 0] + terms[:, 1] + terms[:, 2]            # (as a reduction over 3, cheaper)
    if np.minimum.reduce(np.abs(det)) > 0.0 and math.isfinite(np.add.reduce(det)):
        return (adj / det[:, None]).reshape(-1, 3, 3)
    with np.errstate(divide='ignore', invalid='ignore'):
        inv = adj / det[:, None]
    bad = ~np.isfinite(inv).all(axis=1)
    inv[bad] = np.linalg.pinv(a[bad]).reshape(-1, 9)
    return inv.reshape(-1, 3, 3)


def solve_batched(a, b):
    """
    Solve A x = b for a stack of 3x3 A; b is (n, 3) or (n, 3, k) (LU, backward stable).

    Rollers whose matrix is numerically singular fall back to the least-squares solution.
    The roller line searches use this one; the joint step uses the cheaper adjugate
    (:func:`inverse_batched`), whose rounding moved a seeded case over a stall boundary when
    the line searches used it too.
    """
    vector = b.ndim == 2
    rhs = b[:, :, None] if vector else b
    try:
        x = np.linalg.solve(a, rhs)
    except np.linalg.LinAlgError:
        x = np.stack([np.linalg.lstsq(a_j, b_j, rcond=None)[0] for a_j, b_j in zip(a, rhs)])
    return x[:, :, 0] if vector else x


def max_abs(v) -> float:
    """Largest |v_i| of a short vector (the 5 ring DOFs), NaN if any is; no numpy overhead."""
    values = [abs(x) for x in v.tolist()]
    return max(values) if sum(values) == sum(values) else math.nan     # NaN != NaN


def most_along(a, h, c, max_pivots: int = LP_PIVOTS):
    """
    Maximise c.x subject to a x <= h, for few variables x and many rows: (x, multipliers).

    Solved as its dual, min h.lam subject to a^T lam = c, lam >= 0, by the revised simplex
    method: its basis is as small as x (Dantzig's pricing; Bland's after LP_STALL degenerate
    pivots in a row, which cannot cycle). The optimum's multipliers lam (one per row, >= 0)
    satisfy c = a^T lam, and x is the dual of that basis. Returns None where the objective has
    no finite maximum (an x direction no row holds) or the pivots run out.
    """
    m, n = a.shape
    sign = np.where(c < 0.0, -1.0, 1.0)
    columns = np.concatenate([(a * sign).T, np.eye(n)], axis=1)     # rows flipped to c >= 0
    rhs = np.abs(c)
    basis = list(range(m, m + n))                                   # the artificial columns
    zero = LP_ZERO * max(float(np.abs(h).max()), 1.0)
    phases = ((True, np.concatenate([np.zeros(m), np.ones(n)])),    # (first, column costs)
              (False, np.concatenate([h, np.full(n, np.inf)])))      # (artificials barred)
    for first, phase_cost in phases:
        stall = 0
        for _ in range(max_pivots):
            b_inv = np.linalg.inv(columns[:, basis])
            values = b_inv @ rhs
            cost = np.where(np.isinf(phase_cost[basis]), 0.0, phase_cost[basis])
            y = b_inv.T @ cost
            reduced = phase_cost - columns.T @ y
            reduced[basis] = 0.0
            candidates = np.flatnonzero(reduced < -zero)
            if candidates.size == 0:
                break
            enter = int(candidates[0] if stall >= LP_STALL
                        else candidates[np.argmin(reduced[candidates])])
            direction = b_inv @ columns[:, enter]
            rows = np.flatnonzero(direction > LP_ZERO)
            if rows.size == 0:
                return None                 # the dual unbounded: no x satisfies every row
            ratios = values[rows] / direction[rows]
            ties = rows[ratios <= ratios.min() + LP_ZERO]
            leave = int(min(ties, key=lambda i: basis[i]))
            stall = stall + 1 if ratios.min() <= LP_ZERO else 0
            basis[leave] = enter
        else:
            return None
        if first and values @ cost > zero * n:
            return None                     # c is no positive sum of rows: unbounded
    lam = np.zeros(m + n)
    lam[basis] = np.maximum(values, 0.0)
    if max(basis) >= m and lam[m:].max() > LP_ZERO * rhs.max():
        return None
    return sign * y, lam[:m]
