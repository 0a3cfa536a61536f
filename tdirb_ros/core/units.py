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
The one place where the core converts between SI (its interfaces) and N / mm / MPa (inside).

Generalised 5-vectors are ordered (x, y, z, tilt_x, tilt_y): displacements (m, m, m, rad, rad)
and loads (N, N, N, N m, N m) outside; (mm, mm, mm, rad, rad) and (N, N, N, N mm, N mm) inside.
"""

import numpy as np

M_TO_MM = 1e3
MM_TO_M = 1e-3
PA_TO_MPA = 1e-6
MPA_TO_PA = 1e6
# c_f [N/m^1.5] * (1 m / 1000 mm)^1.5 -> N/mm^1.5
N_PER_M15_TO_N_PER_MM15 = 1e-3 ** 1.5

# Elementwise factors SI -> internal for the 5-vectors.
DISPLACEMENT_TO_INTERNAL = np.array([M_TO_MM, M_TO_MM, M_TO_MM, 1.0, 1.0])
LOAD_TO_INTERNAL = np.array([1.0, 1.0, 1.0, M_TO_MM, M_TO_MM])
DISPLACEMENT_TO_SI = 1.0 / DISPLACEMENT_TO_INTERNAL
LOAD_TO_SI = 1.0 / LOAD_TO_INTERNAL
