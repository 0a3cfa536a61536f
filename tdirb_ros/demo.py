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
``make demo``: the paper's case (a) sweep solved warm-started, printed beside the paper.

Fx = 1090 kN, wind 4 -> 25 m/s in 1 m/s steps, Fz 350 -> 650 kN linearly, tilts prescribed
to 0 (spec 10.1). The paper's Fig. 4 values at 350 and 650 kN are printed for comparison.
"""

import sys

import numpy as np

from .core import BearingModel, LoadCase

# Paper (seed-paper.md, section 3.1 text): row-1 / row-2 raceway load and flange load at psi = 0.
PAPER = {350e3: (89.98, 34.84, 2.769, 1.072), 650e3: (108.2, 9.148, 3.331, 0.2816)}


def main() -> int:
    """Print the case (a) sweep table; exit 1 if any case fails to converge."""
    model = BearingModel()
    winds = np.arange(4, 26)
    forces = np.linspace(350e3, 650e3, winds.size)
    print('tdirb demo: paper case (a), Fx = 1090 kN, tilts prescribed 0, warm-started sweep')
    print(' wind  Fz      Q_o row1  Q_o row2  Q_f row1  Q_f row2  My (reaction)  iter   time')
    print(' m/s   kN      kN        kN        kN        kN        kN m                  ms')
    state, failures, rows = None, 0, {}
    for wind, fz in zip(winds, forces):
        result = model.solve(LoadCase.from_components(fx=1090e3, fz=fz, tilt_x=0.0, tilt_y=0.0),
                             start=state)
        state = result.state if result.converged else None
        failures += not result.converged
        values = (result.outer[0, 0] / 1e3, result.outer[1, 0] / 1e3,
                  result.flange[0, 0] / 1e3, result.flange[1, 0] / 1e3)
        rows[fz] = values
        print(f' {wind:4d}  {fz / 1e3:6.1f}  {values[0]:8.2f}  {values[1]:8.3f}  {values[2]:8.3f}'
              f'  {values[3]:8.4f}  {result.load[4] / 1e3:13.1f}  {result.iterations:4d} '
              f'{result.solve_time * 1e3:6.1f}' + ('' if result.converged else '  NOT CONVERGED'))
    print()
    print('against the paper (Fig. 4 / section 3.1):')
    for fz, paper in PAPER.items():
        ours = rows[fz]
        cells = '  '.join(f'{o:.4g} vs {p:.4g} ({100 * (o / p - 1):+.1f} %)'
                          for o, p in zip(ours, paper))
        print(f'  Fz {fz / 1e3:.0f} kN: {cells}')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
