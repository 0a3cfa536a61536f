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

"""The replay's direct CDR encoders give the bytes of the rosbags serializer, byte for byte."""

import numpy as np
import pytest

from tdirb_ros.bag_replay import TYPESTORE
from tdirb_ros.cdr import array_cdr, ArrayEncoder, diagnostics_cdr
from tdirb_ros.core import BearingModel, load_config, LoadCase
from tdirb_ros.health import Status
from tdirb_ros.outputs import (array_message, diagnostics_message, LIFE_SUMMARY, life_summary,
                               MessageTypes, roller_arrays, ROW_SCALARS, SCALARS, scalars,
                               slice_arrays)

ARRAY = 'std_msgs/msg/Float64MultiArray'
DIAGNOSTICS = 'diagnostic_msgs/msg/DiagnosticArray'
_T = TYPESTORE.types
ROSBAGS_TYPES = MessageTypes(
    _T[ARRAY], _T['std_msgs/msg/MultiArrayLayout'], _T['std_msgs/msg/MultiArrayDimension'],
    _T[DIAGNOSTICS], _T['diagnostic_msgs/msg/DiagnosticStatus'],
    _T['diagnostic_msgs/msg/KeyValue'], _T['std_msgs/msg/Header'],
    _T['builtin_interfaces/msg/Time'], level=int, data=lambda flat: flat)


@pytest.fixture(scope='module')
def result():
    return BearingModel().solve(LoadCase((1090e3, 0.0, 500e3, 0.0, 0.0)))


def _rosbags_array(values, layout):
    return bytes(TYPESTORE.serialize_cdr(array_message(ROSBAGS_TYPES, values, layout), ARRAY))


def test_arrays_equal_the_rosbags_bytes(result):
    rng = np.random.default_rng(3)
    arrays, layout = roller_arrays(result)
    slices, slice_layout = slice_arrays(result)
    cases = [(values, layout) for values in arrays.values()]
    cases += [(values, slice_layout) for values in slices.values()]
    cases += [scalars(result), life_summary(dict.fromkeys(LIFE_SUMMARY, 1.5))]
    # Odd label lengths move the data's 8-byte alignment: every padding length occurs.
    for n in range(1, 6):
        label = 'x' * n
        cases.append((rng.normal(size=n), [(label, n, n)]))
    for values, lay in cases:
        assert array_cdr(values, lay) == _rosbags_array(values, lay)


def test_array_of_the_wrong_length_is_refused():
    with pytest.raises(ValueError, match='3 values for a layout of 4'):
        ArrayEncoder([('quantity', 4, 4)]).encode(np.zeros(3))


def test_diagnostics_equal_the_rosbags_bytes():
    statuses = [
        Status(0, 'bearing_monitor: row 1', 'OK', '/wt01', [('Max contact load (N)', '1.2e5'),
                                                            ('Azimuth (rad)', '0')]),
        Status(2, 'bearing_monitor: solver', 'wrench Fx is NaN — refused', '', []),
        Status(1, 'n', '', 'h', [('', ''), ('käy', 'ü' * 3), ('abc', 'de')]),
    ]
    for k in range(len(statuses) + 1):
        for frame in ('', 'shaft', 'bearing_frame'):
            for stamp in (0, 1_700_000_000_123_456_789, 999_999_999):
                expected = bytes(TYPESTORE.serialize_cdr(diagnostics_message(
                    ROSBAGS_TYPES, statuses[:k], stamp, frame), DIAGNOSTICS))
                assert diagnostics_cdr(statuses[:k], stamp, frame) == expected


def test_encoded_diagnostics_read_back():
    status = Status(2, 'bearing_monitor: solver', 'not converged', '/wt', [('Residual', '1')])
    message = TYPESTORE.deserialize_cdr(diagnostics_cdr([status], 12_000_000_001, 'shaft'),
                                        DIAGNOSTICS)
    assert (message.header.stamp.sec, message.header.stamp.nanosec) == (12, 1)
    assert message.status[0].values[0].key == 'Residual'
    assert message.status[0].level == 2


def test_one_row_scalars_keep_the_two_row_layout():
    # The layout says len(SCALARS); a one-row bearing once sent 14 values under it.
    model = BearingModel(load_config('crb_n305_example'))
    values, layout = scalars(model.solve(LoadCase((5e3, 0.0, 0.0, 0.0, 0.0))))
    assert values.size == layout[0][1] == len(SCALARS)
    assert np.isnan(values[len(ROW_SCALARS):2 * len(ROW_SCALARS)]).all()
    assert array_cdr(values, layout) == _rosbags_array(values, layout)
