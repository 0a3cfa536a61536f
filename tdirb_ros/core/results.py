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
Solve results in SI: per-roller loads and pressures, per-row summaries, the ring state.

Array axes: ``(row, roller)`` = ``(2, Z)`` and ``(row, roller, slice)`` = ``(2, Z, n_s)``;
row 0 is the paper's row M = 1; roller j sits at azimuth psi_0 + 2 pi j / Z from +x towards +y.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import enum
import math
from typing import Any, Dict, List, NamedTuple, Optional, Protocol, TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .units import DISPLACEMENT_TO_SI, LOAD_TO_SI, MM_TO_M

if TYPE_CHECKING:  # pragma: no cover
    from .contact import ContactModel
    from .loadcase import LoadCase

# A roller is "not in contact" when its inner raceway load is below this fraction of the
# bearing's largest inner raceway load (docs/model.md, "Outputs").
NON_CONTACT_FRACTION = 1e-3


def non_contact(inner: NDArray[np.float64]) -> NDArray[np.bool_]:
    """
    Mask of the rollers not in contact, for inner raceway loads Q_i of any shape.

    Q_i below NON_CONTACT_FRACTION of the largest Q_i of the array; every roller when none
    is loaded.
    """
    peak = inner.max()
    if peak > 0.0:
        return inner < NON_CONTACT_FRACTION * peak
    return np.ones(inner.shape, dtype=bool)


class SolveStatus(enum.StrEnum):
    """
    How a solve ended; the value is the status word of the JSON and the diagnostics.

    ``converged`` tells whether the state is an equilibrium; ``message`` says it in words.
    """

    CONVERGED = 'converged'
    CONVERGED_STALLED = 'converged_stalled'
    MAX_ITERATIONS = 'max_iterations'
    ROLLERS_NOT_CONVERGED = 'rollers_not_converged'
    TIME_LIMIT = 'time_limit'
    EVALUATION_LIMIT = 'evaluation_limit'
    FAST_FAILED = 'fast_failed'
    UNRESOLVED_ROLLERS = 'unresolved_rollers'
    NO_STIFFNESS = 'no_stiffness'
    FRICTIONLESS = 'frictionless'

    @property
    def converged(self) -> bool:
        """Whether a state with this status is an equilibrium."""
        return self in (SolveStatus.CONVERGED, SolveStatus.CONVERGED_STALLED)

    @property
    def out_of_bounds(self) -> bool:
        """Whether the solve's time or work bound ended it (nothing more is tried)."""
        return self in (SolveStatus.TIME_LIMIT, SolveStatus.EVALUATION_LIMIT)

    @property
    def message(self) -> str:
        """One line for a person."""
        return _STATUS_MESSAGES[self]


_STATUS_MESSAGES = {
    SolveStatus.CONVERGED: 'converged: ring residual below the tolerance, every roller '
                           'balanced',
    SolveStatus.CONVERGED_STALLED: 'converged: the ring residual stalled below the stall '
                                   'tolerance',
    SolveStatus.MAX_ITERATIONS: 'not converged: the iteration limit was reached',
    SolveStatus.ROLLERS_NOT_CONVERGED: 'not converged: the ring balanced, but some rollers '
                                       'did not within the iteration limit',
    SolveStatus.TIME_LIMIT: 'not converged: the time limit was reached',
    SolveStatus.EVALUATION_LIMIT: 'not converged: the evaluation limit (max_evaluations) was '
                                  'reached',
    SolveStatus.FAST_FAILED: 'not converged: the fast path gave up and nothing ran after it',
    SolveStatus.UNRESOLVED_ROLLERS: 'not converged: the ring is balanced, but some rollers have '
                                    'no moment equilibrium under the friction law at this '
                                    'slicing (their tilts are held; more slices resolve them)',
    SolveStatus.NO_STIFFNESS: 'not converged: a free DOF has no stiffness at this load (too '
                              'few rollers loaded to hold it): prescribe it, e.g. y and tilt_x '
                              'of a single row loaded along x',
    SolveStatus.FRICTIONLESS: 'not converged with friction: the state is the equilibrium of '
                              'this light load without raceway friction (with play, the '
                              'friction-held equilibria were out of its reach)',
}


class WarmCache(NamedTuple):
    """What the solver knew at a solution (core units), kept for the next warm start."""

    geometry: Any          # the model's Geometry: the cache is only valid for that model
    evaluation: Any        # the solver's contact evaluation at (delta, w), with tangents
    loads: NDArray[np.float64]    # the case's loads (N, N mm)
    free: NDArray[np.bool_]       # its load-controlled DOFs
    delta: NDArray[np.float64]    # the solution's ring displacement (prescriptions included)
    mobilisation: float = 0.0     # the light-load friction mobilisation Q_m it was solved with


@dataclass(frozen=True)
class SolveState:
    """
    Opaque warm-start state: ring displacement and roller motions (core units).

    ``cache`` holds what the solver knew at this point (its geometry, the evaluation there, the
    loads and control of the case), so that a warm start from it by the same model skips
    re-evaluating this very point and can step from this case to the next.
    """

    delta: NDArray[np.float64]
    w: NDArray[np.float64]
    cache: Optional[WarmCache] = field(default=None, repr=False, compare=False)


@dataclass(frozen=True)
class RowSummary:
    """
    Per-row figures an operator reads first.

    ``max_load`` is the largest raceway contact load, max(Q_i, Q_o) over the row's rollers [N],
    at ``max_load_azimuth`` [rad]. ``non_contact_rollers`` are the indices j with Q_i below
    1e-3 of the bearing's largest Q_i; ``non_contact_arc`` is their count times 2 pi / Z [rad].
    """

    row: int
    max_load: float
    max_load_azimuth: float
    max_load_roller: int
    max_flange_load: float
    max_pressure: float
    loaded_rollers: int
    non_contact_rollers: List[int]
    non_contact_arc: float


@dataclass(frozen=True)
class SolveResult:
    """
    Outcome of one solve, in SI.

    Attributes
    ----------
    converged, status, iterations, roller_iterations, residual, solve_time :
        Convergence flag, :class:`SolveStatus`, outer (ring) iterations, total roller Newton
        iterations, final max scaled ring residual (dimensionless) and wall time [s].
    evaluations : contact evaluations of all rollers this solve cost (a line search on 3 of
        80 rollers counts 3/80): the machine-free measure of its work.
    displacement : (5,) ring displacement (x, y, z [m], tilt_x, tilt_y [rad]).
    load : (5,) load vector (Fx, Fy, Fz [N], Mx, My [N m]): applied for load-controlled DOFs,
        the reaction needed to hold a displacement-controlled DOF.
    controlled : (5,) bool, True where the DOF was displacement-controlled (prescribed).
    applied : (5,) the case's loads as given (for prescribed DOFs: what the input said).
    outer_ring_reaction : (5,) sum of the roller forces on the outer ring (model.md Equilibrium).
    azimuth : (Z,) roller azimuth [rad].
    inner, outer, flange : (rows, Z) contact loads Q_i, Q_o, Q_f [N] (rows = 1 or 2).
    roller_radial, roller_axial, roller_tilt : (rows, Z) roller displacement [m] and tilt [rad].
    slice_inner, slice_outer : (rows, Z, n_s) slice loads [N].
    slice_width : width of a slice along the contact [m] (slice load / width = line load).
    pressure_inner, pressure_outer : (rows, Z, n_s) Hertz maximum pressure per slice [Pa].
    max_pressure : (rows, Z) largest slice pressure of each roller (either raceway) [Pa].
    rows : one :class:`RowSummary` per row.
    state : :class:`SolveState` for a warm start.

    """

    converged: bool
    status: SolveStatus
    iterations: int
    roller_iterations: int
    residual: float
    solve_time: float
    evaluations: float
    displacement: NDArray[np.float64]
    load: NDArray[np.float64]
    controlled: NDArray[np.bool_]
    applied: NDArray[np.float64]
    outer_ring_reaction: NDArray[np.float64]
    azimuth: NDArray[np.float64]
    inner: NDArray[np.float64]
    outer: NDArray[np.float64]
    flange: NDArray[np.float64]
    roller_radial: NDArray[np.float64]
    roller_axial: NDArray[np.float64]
    roller_tilt: NDArray[np.float64]
    slice_inner: NDArray[np.float64]
    slice_outer: NDArray[np.float64]
    slice_width: float
    pressure_inner: NDArray[np.float64]
    pressure_outer: NDArray[np.float64]
    max_pressure: NDArray[np.float64]
    rows: List[RowSummary]
    state: SolveState

    def to_dict(self, slices: bool = False) -> Dict[str, Any]:
        """
        Return the JSON object of ``tdirb solve --json`` (SI; see the README for the keys).

        Parameters
        ----------
        slices : bool
            Also include slice loads and pressures (row x roller x slice).

        """
        names = ('x', 'y', 'z', 'tilt_x', 'tilt_y')
        loads = ('fx', 'fy', 'fz', 'mx', 'my')
        out = {
            'converged': bool(self.converged),
            'status': str(self.status),
            'iterations': int(self.iterations),
            'evaluations': float(self.evaluations),
            'roller_iterations': int(self.roller_iterations),
            'residual': float(self.residual),
            'solve_time': float(self.solve_time),
            'displacement': {k: float(v) for k, v in zip(names, self.displacement)},
            'load': {k: float(v) for k, v in zip(loads, self.load)},
            'prescribed': {k: bool(v) for k, v in zip(names, self.controlled)},
            'outer_ring_reaction': {k: float(v) for k, v in zip(loads, self.outer_ring_reaction)},
            'azimuth': self.azimuth.tolist(),
            'rows': [],
        }
        for r in self.rows:
            i = r.row - 1
            row = {
                'row': r.row,
                'inner': self.inner[i].tolist(),
                'outer': self.outer[i].tolist(),
                'flange': self.flange[i].tolist(),
                'max_pressure': self.max_pressure[i].tolist(),
                'max_load': r.max_load,
                'max_load_azimuth': r.max_load_azimuth,
                'max_flange_load': r.max_flange_load,
                'loaded_rollers': r.loaded_rollers,
                'non_contact_rollers': list(r.non_contact_rollers),
                'non_contact_arc': r.non_contact_arc,
                'roller_radial': self.roller_radial[i].tolist(),
                'roller_axial': self.roller_axial[i].tolist(),
                'roller_tilt': self.roller_tilt[i].tolist(),
            }
            if slices:
                row['slice_inner'] = self.slice_inner[i].tolist()
                row['slice_outer'] = self.slice_outer[i].tolist()
                row['pressure_inner'] = self.pressure_inner[i].tolist()
                row['pressure_outer'] = self.pressure_outer[i].tolist()
            out['rows'].append(row)
        return out


class FinalState(Protocol):
    """The state a solve ended in (``ring.Attempt`` is one), in core units."""

    delta: NDArray[np.float64]
    w: NDArray[np.float64]
    status: SolveStatus
    residual: float
    evaluation: Any


def build_result(contact: 'ContactModel', case: 'LoadCase', attempt: FinalState,
                 iterations: int, roller_iterations: int, solve_time: float,
                 evaluations: float, cache: Optional[WarmCache] = None) -> SolveResult:
    """Assemble a :class:`SolveResult` (SI) from the state a solve ended in (core units)."""
    g = contact.geometry
    delta, w, ev = attempt.delta, attempt.w, attempt.evaluation
    z = g.n_rollers
    shape = (g.n_rows, z)
    slices = ev.slices.reshape(g.n_rows, z, 2, -1)       # row, roller, contact, slice
    slice_i = slices[:, :, 0]
    slice_o = slices[:, :, 1]
    # hertz_pressure(q / dl, R_eq, E*) in Pa, as sqrt(q) times a per-slice factor.
    pressure = np.sqrt(slices * contact.pressure_factor)
    p_i = pressure[:, :, 0]
    p_o = pressure[:, :, 1]
    max_p = pressure.max(axis=(2, 3))
    inner = ev.q_i.reshape(shape)
    outer = ev.q_o.reshape(shape)
    flange = ev.q_f.reshape(shape)
    free = case.free
    ring_load = -contact.ring_force(ev)            # external load the ring is in balance with
    load = np.where(free, np.array(case.loads), ring_load * LOAD_TO_SI)
    outer_reaction = contact.outer_ring_force(ev) * LOAD_TO_SI
    azimuth = g.psi[:z].copy()
    idle = non_contact(inner)
    rows = []
    raceway = np.maximum(inner, outer)
    for i in range(g.n_rows):
        j = int(np.argmax(raceway[i]))
        not_touching = np.nonzero(idle[i])[0]
        rows.append(RowSummary(
            row=i + 1, max_load=float(raceway[i, j]), max_load_azimuth=float(azimuth[j]),
            max_load_roller=j, max_flange_load=float(flange[i].max()),
            max_pressure=float(max_p[i].max()), loaded_rollers=int(z - not_touching.size),
            non_contact_rollers=not_touching.tolist(),
            non_contact_arc=float(not_touching.size * 2.0 * math.pi / z)))
    status = attempt.status
    return SolveResult(
        converged=status.converged, status=status, iterations=iterations,
        roller_iterations=roller_iterations, residual=float(attempt.residual),
        solve_time=solve_time, evaluations=evaluations,
        displacement=delta * DISPLACEMENT_TO_SI, load=load, controlled=~free,
        applied=np.array(case.loads), outer_ring_reaction=outer_reaction, azimuth=azimuth,
        inner=inner, outer=outer, flange=flange,
        roller_radial=w[:, 0].reshape(shape) * MM_TO_M,
        roller_axial=w[:, 1].reshape(shape) * MM_TO_M, roller_tilt=w[:, 2].reshape(shape),
        slice_inner=slice_i, slice_outer=slice_o, slice_width=g.dl * MM_TO_M,
        pressure_inner=p_i, pressure_outer=p_o,
        max_pressure=max_p, rows=rows, state=SolveState(delta.copy(), w.copy(), cache))
