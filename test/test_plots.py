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

"""``tdirb plot``: valid PNGs of the stated size, from a load case and from a replayed bag."""

import struct

import numpy as np

from tdirb_ros.bag_replay import replay
from tdirb_ros.cli import main
from tools.bagtools import Sample, START_NS, write_bag

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, path
    assert data[12:16] == b'IHDR'
    return struct.unpack('>II', data[16:24])


def test_plots_of_a_load_case(tmp_path):
    assert main(['plot', '--fx', '1090e3', '--fz', '550e3', '--tilt-x', '0', '--tilt-y',
                 '4e-3', '-o', str(tmp_path)]) == 0
    for name in ('load_vs_azimuth.png', 'load_zone_polar.png', 'roller_load_profile.png'):
        assert _png_size(tmp_path / name) == (1000, 600), name
    assert not list(tmp_path.glob('.*'))          # no temporary files left


def test_time_series_of_a_replayed_bag(tmp_path, paper_model):
    samples = [Sample(START_NS + k * 50_000_000, (1090e3, 0, 350e3 + 20e3 * k, 0, 0, 0),
                      (0.0, 0.0)) for k in range(8)]
    write_bag(tmp_path / 'in', samples)
    replay(tmp_path / 'in', tmp_path / 'out', paper_model)
    assert main(['plot', '--bag', str(tmp_path / 'out'), '-o', str(tmp_path / 'png')]) == 0
    assert _png_size(tmp_path / 'png' / 'out_time_series.png') == (1000, 600)
    # A bag that was not replayed has no outputs to plot: exit 2, one line.
    assert main(['plot', '--bag', str(tmp_path / 'in'), '-o', str(tmp_path / 'png')]) == 2


def test_the_plots_name_their_case_and_mark_what_did_not_converge(tmp_path):
    from tdirb_ros.core import BearingModel, LoadCase, SolverOptions
    from tdirb_ros.plots import case_caption
    model = BearingModel()
    r = model.solve(LoadCase.from_components(fx=1090e3, fz=550e3, tilt_x=0.0, tilt_y=4e-3),
                    options=SolverOptions(max_iterations=1))
    caption = case_caption(r, model.config.name)
    assert caption.startswith('NOT CONVERGED') and 'Fx 1090 kN' in caption
    assert 'Timken' in caption and '4.00 mrad (prescribed)' in caption


def test_the_time_series_counts_failed_wrenches_and_leaves_gaps(tmp_path):
    from tdirb_ros.plots import bag_series
    samples = [Sample(START_NS + k * 50_000_000, (1090e3, 0, 350e3 + 20e3 * k, 0, 0, 0),
                      (0.0, 0.0)) for k in range(4)]
    bad = Sample(samples[2].stamp_ns, (float('nan'),) + samples[2].wrench[1:], samples[2].tilt)
    bag = tmp_path / 'in'
    write_bag(bag, samples[:2] + [bad] + samples[3:])
    out = tmp_path / 'out'
    assert main(['replay', str(bag), '-o', str(out)]) == 1
    series = bag_series(out)
    assert series['failed'] == 1 and series['t'].size == 4
    assert np.isnan(series['max_load'][2]).all() and not np.isnan(series['max_load'][3]).any()
    assert series['fz'][0] == samples[0].wrench[2]
