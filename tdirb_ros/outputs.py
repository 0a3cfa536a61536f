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
What the monitor publishes, laid out once for the node and the replay.

Topic names, array layouts and the two message builders (Float64MultiArray and
DiagnosticArray). The builders take a :class:`MessageTypes` (the node passes the rclpy message
classes); the replay encodes the same layouts and statuses straight to CDR (:mod:`.cdr`, tested
byte for byte against these builders with the rosbags classes).
"""

from __future__ import annotations

from typing import Any, Callable, Dict, List, NamedTuple, Sequence, Tuple

import numpy as np

from .core import SolveResult
from .core.bearing_types import MOST_ROWS
from .health import Status

# Output topics (relative names; the node and the replay put them under a namespace).
ARRAY_TOPICS = ('roller_loads/inner', 'roller_loads/outer', 'roller_loads/flange',
                'contact_pressure')
SLICE_TOPICS = ('slice_loads/inner', 'slice_loads/outer')
# Per-wrench scalars for plotting tools (Foxglove, PlotJuggler): one Float64MultiArray, dim
# 'quantity', in this order. SI; angles in rad as in the JSON and the batch CSV.
SCALARS_TOPIC = 'bearing_monitor/scalars'
ROW_SCALARS = ('max_load_n', 'max_load_azimuth_rad', 'max_pressure_pa', 'non_contact_arc_rad',
               'max_flange_load_n')
SCALARS = tuple(f'row{k}_{name}' for k in range(1, MOST_ROWS + 1) for name in ROW_SCALARS) + (
    'converged', 'iterations', 'evaluations', 'residual', 'solve_time_s',
    'L10r_Mrev', 'S0', 'damage_rate_per_h', 'damage')
DIAGNOSTICS_TOPIC = '/diagnostics'

Layout = List[Tuple[str, int, int]]           # (label, size, stride) per dimension


class MessageTypes(NamedTuple):
    """The message classes of one ROS Python binding, and how it takes two field kinds."""

    float64_multi_array: Any
    multi_array_layout: Any
    multi_array_dimension: Any
    diagnostic_array: Any
    diagnostic_status: Any
    key_value: Any
    header: Any
    time: Any
    level: Callable[[int], Any]               # DiagnosticStatus.level (bytes in rclpy)
    data: Callable[[np.ndarray], Any]         # Float64MultiArray.data from a flat array


def row_major_layout(labels: Sequence[str], shape: Sequence[int]) -> Layout:
    """Layout of a C-ordered array: element [i, j, ...] at index i * stride_1 + j * ..."""
    strides = [int(np.prod(shape[k:])) for k in range(len(shape))]
    return [(label, int(size), stride) for label, size, stride in zip(labels, shape, strides)]


def roller_arrays(result: SolveResult) -> Tuple[Dict[str, np.ndarray], Layout]:
    """
    Return the row x roller arrays of the outputs, each (2, Z) float64, in SI, and their layout.

    ``roller_loads/inner``, ``/outer``, ``/flange`` [N] and ``contact_pressure`` [Pa];
    row-major: element [row, j] is at index row * Z + j.
    """
    arrays = dict(zip(ARRAY_TOPICS, (result.inner, result.outer, result.flange,
                                     result.max_pressure)))
    return arrays, row_major_layout(('row', 'roller'), result.inner.shape)


def slice_arrays(result: SolveResult) -> Tuple[Dict[str, np.ndarray], Layout]:
    """Return the row x roller x slice loads [N] of both raceways and their layout."""
    arrays = dict(zip(SLICE_TOPICS, (result.slice_inner, result.slice_outer)))
    return arrays, row_major_layout(('row', 'roller', 'slice'), result.slice_inner.shape)


def scalars(result: SolveResult, life=None, damage: float = 0.0) -> Tuple[np.ndarray, Layout]:
    """
    Return the per-wrench scalars of :data:`SCALARS` (in that order) and their layout.

    ``life`` is the state's LifeResult (None: NaN for its fields), ``damage`` the cumulative
    damage of the stream so far.
    """
    values = []
    for row in result.rows:
        values += [row.max_load, row.max_load_azimuth, row.max_pressure, row.non_contact_arc,
                   row.max_flange_load]
    # A one-row bearing keeps the layout: its row 2 is NaN (as its table columns are empty).
    values += [np.nan] * (MOST_ROWS - len(result.rows)) * len(ROW_SCALARS)
    values += [float(result.converged), result.iterations, result.evaluations,
               result.residual, result.solve_time]
    values += [life.L10r_Mrev, life.S0, life.damage_rate_per_h] if life is not None \
        else [np.nan] * 3
    values.append(damage)
    return np.array(values, dtype=np.float64), [('quantity', len(SCALARS), len(SCALARS))]


# life/summary: the life status's numbers for plotting tools, dim 'quantity', in this order.
LIFE_TOPIC = 'life/summary'
LIFE_SUMMARY = ('damage', 'revolutions', 'damage_rate_per_h', 'L10r_Mrev', 'L10r_no_edge_Mrev',
                'L10rh_h', 'S0', 'p_max_pa', 'equivalent_L10r_Mrev', 'remaining_at_current_h',
                'remaining_at_history_h', 'monitored_s', 'unmonitored_s', 'held_s',
                'time_above_fatigue_s', 'speed_rpm')


def life_summary(values: Dict[str, float]) -> Tuple[np.ndarray, Layout]:
    """Return :data:`LIFE_SUMMARY` from a dict of those keys (inf for no load) and its layout."""
    data = np.array([values[name] for name in LIFE_SUMMARY], dtype=np.float64)
    return data, [('quantity', len(LIFE_SUMMARY), len(LIFE_SUMMARY))]


def array_message(types: MessageTypes, values: np.ndarray, layout: Layout):
    """Return a std_msgs/Float64MultiArray of ``values`` (flattened row-major) and layout."""
    dims = [types.multi_array_dimension(label=label, size=size, stride=stride)
            for label, size, stride in layout]
    flat = np.ascontiguousarray(values, dtype=np.float64).ravel()
    return types.float64_multi_array(
        layout=types.multi_array_layout(dim=dims, data_offset=0), data=types.data(flat))


def diagnostics_message(types: MessageTypes, statuses: Sequence[Status], stamp_ns: int,
                        frame_id: str):
    """Return a diagnostic_msgs/DiagnosticArray of ``statuses`` stamped ``stamp_ns``."""
    header = types.header(stamp=types.time(sec=stamp_ns // 1_000_000_000,
                                           nanosec=stamp_ns % 1_000_000_000),
                          frame_id=frame_id)
    return types.diagnostic_array(header=header, status=[types.diagnostic_status(
        level=types.level(s.level), name=s.name, message=s.message, hardware_id=s.hardware_id,
        values=[types.key_value(key=k, value=v) for k, v in s.values]) for s in statuses])
