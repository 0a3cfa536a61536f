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
What a solve is asked: a load case with mixed control per DOF, and the bounds of the work.

Everything here is SI; the solver converts to its internal units in one place (:mod:`.units`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from .checks import number_problem

DOF_NAMES = ('x', 'y', 'z', 'tilt_x', 'tilt_y')
LOAD_NAMES = ('fx', 'fy', 'fz', 'mx', 'my')
DOF_UNITS = ('m', 'm', 'm', 'rad', 'rad')
LOAD_UNITS = ('N', 'N', 'N', 'N m', 'N m')
# Largest load magnitude accepted (N, or N m for moments): 1e9 N is ~100x the static rating
# of the largest bearings built; anything above is a unit mistake, not a load.
MAX_ABS_LOAD = 1e9
# Largest prescribed displacement accepted: 10 mm / 0.1 rad are far beyond the small-
# displacement kinematics of the model (first-order rotations, checked at 4 mrad).
MAX_ABS_DISPLACEMENT = (0.01, 0.01, 0.01, 0.1, 0.1)


class InputError(ValueError):
    """A load case the model cannot take (non-finite, absurd, or malformed)."""


def check_input(name: str, value, limit: float, unit: str) -> None:
    """Raise :class:`InputError` unless ``value`` is a finite number with ``|value| <= limit``."""
    problem = number_problem(name, value, unit, magnitude=limit)
    if problem:
        raise InputError(problem)


@dataclass(frozen=True)
class LoadCase:
    """
    One load case in SI, with mixed control per DOF.

    ``loads`` are (Fx, Fy, Fz [N], Mx, My [N m]) on the inner ring. ``prescribed`` has one
    entry per DOF (x, y, z [m], tilt_x, tilt_y [rad]): ``None`` means the DOF is load-controlled
    (free), a number means it is displacement-controlled and its load is a reaction output.
    """

    loads: tuple = (0.0, 0.0, 0.0, 0.0, 0.0)
    prescribed: tuple = (None, None, None, None, None)

    def __post_init__(self) -> None:
        if len(self.loads) != 5 or len(self.prescribed) != 5:
            raise InputError('loads and prescribed must have 5 entries (x, y, z, tilt_x, tilt_y)')
        for name, value, unit in zip(LOAD_NAMES, self.loads, LOAD_UNITS):
            check_input(name, value, MAX_ABS_LOAD, unit)
        for name, value, limit, unit in zip(DOF_NAMES, self.prescribed, MAX_ABS_DISPLACEMENT,
                                            DOF_UNITS):
            if value is not None:
                check_input(name, value, limit, unit)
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


@dataclass(frozen=True)
class SolverOptions:
    """Bounds and tolerances of a solve (docs/model.md, "Convergence")."""

    max_iterations: int = 60          # outer (ring) iterations of each strategy
    tolerance: float = 1e-7           # max scaled ring residual
    stall_tolerance: float = 1e-5     # accepted when the iteration stalls below this
    max_roller_iterations: int = 40   # per roller solve
    max_time_s: Optional[float] = None  # wall-clock budget; None = unbounded time
    # Work budget in whole-bearing evaluations (SolveResult.evaluations): ends a solve at the
    # same point on every machine, unlike the wall clock. None = unbounded.
    max_evaluations: Optional[float] = None

    @classmethod
    def budgeted(cls, max_iterations: int, max_time_s: float, max_evaluations: float):
        """Return the options of a front end (node parameter, CLI option): 0 evaluations = none."""
        return cls(max_iterations=max_iterations, max_time_s=max_time_s,
                   max_evaluations=max_evaluations or None)
