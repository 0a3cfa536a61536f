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

"""Shared fixtures; DDS is confined to loopback before anything can import rclpy."""

import os
from pathlib import Path
import sys

# The developer tools (tools/: bag generator, bench, demo) are not installed: import them from
# the checkout.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

# Guard rails: set before any rclpy import, so no test can multicast.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', '42')
# The CPU dispatch the tests' cases were found with (tools/machine.py); before numpy loads.
from tools.machine import hold_cpu_dispatch  # noqa: E402

hold_cpu_dispatch()

import pytest  # noqa: E402, I100  (after the dispatch is held)

from tdirb_ros.core import BearingConfig, BearingModel, LoadCase  # noqa: E402

FX = 1090e3          # paper's radial load, N
FZ_B = 550e3         # paper case (b) axial load, N
# The wall-clock bound of a solve a test expects to converge: a runaway guard only, the tests'
# bounds on work are the machine-free evaluation counts (this VM has run 5x slower on one day
# than on another; a solve's path does not depend on its bound until the bound is reached).
RUNAWAY_S = 60.0     # (the node's own upper limit of max_solve_time)


@pytest.fixture(scope='session')
def paper_model():
    """Return the paper's bearing with the defaults of docs/model.md."""
    return BearingModel(BearingConfig())


def case_a(fz):
    """Paper case (a): Fx = 1090 kN, axial fz [N], tilts prescribed to 0."""
    return LoadCase.from_components(fx=FX, fz=fz, tilt_x=0.0, tilt_y=0.0)


def case_b(gamma_y):
    """Paper case (b): Fx = 1090 kN, Fz = 550 kN, tilt_y prescribed [rad]."""
    return LoadCase.from_components(fx=FX, fz=FZ_B, tilt_x=0.0, tilt_y=gamma_y)


@pytest.fixture(scope='session')
def case_a_results(paper_model):
    """Case (a) at 350 and 650 kN (cold solves)."""
    return {fz: paper_model.solve(case_a(fz)) for fz in (350e3, 650e3)}


@pytest.fixture(scope='session')
def case_b_results(paper_model):
    """Case (b) at 1..4 mrad, warm-started in order."""
    out, state = {}, None
    for mrad in (1, 2, 3, 4):
        result = paper_model.solve(case_b(mrad * 1e-3), start=state)
        state = result.state
        out[mrad] = result
    return out
