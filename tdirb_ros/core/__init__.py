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
Numerical core of tdirb_ros: the sliced quasi-static TDI bearing model (numpy only).

No ROS, no rosbags, no messages here: this package imports nothing but numpy, PyYAML and the
standard library, so it runs on any Python.
"""

from .config import BearingConfig, ConfigError, load_config, parse_overrides
from .loadcase import DOF_NAMES, InputError, LoadCase, SolverOptions
from .results import RowSummary, SolveResult, SolveState, SolveStatus
from .solver import BearingModel

__all__ = [
    'BearingConfig', 'BearingModel', 'ConfigError', 'DOF_NAMES', 'InputError', 'LoadCase',
    'RowSummary', 'SolveResult', 'SolveState', 'SolveStatus', 'SolverOptions', 'load_config',
    'parse_overrides',
]
