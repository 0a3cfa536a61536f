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
The paper's published figures (its section 3) and the reference values of docs/testing.md.

Tolerances are the acceptance limits of docs/testing.md; each is restated next
to its assertion.
"""

import numpy as np
import pytest

# Case (a) reference: Q_o row 1 psi=0, Q_o row 2 psi=0, Q_f row 1, Q_f row 2 [kN], My [kN m]
REFERENCE_A = {350e3: (89.87, 34.83, 2.770, 1.074, -81.6),
               650e3: (108.29, 9.172, 3.338, 0.2827, -141.9)}
PAPER_A = {350e3: (89.98, 34.84, 2.769, 1.072), 650e3: (108.2, 9.148, 3.331, 0.2816)}
# Case (b) reference: Q row1 psi0, Q row2 psi0, Q row1 psi180, Q row2 psi180, Qf max row1,
# row2 [kN], My [kN m]
REFERENCE_B = {1: (94.7, 55.7, 18.9, 0.0, 2.92, 1.72, -9),
               2: (98.4, 136.1, 93.5, 0.0, 3.03, 4.20, 246),
               3: (105.7, 230.0, 190.4, 0.0, 5.87, 7.09, 564),
               4: (121.4, 331.1, 296.0, 16.0, 9.12, 10.21, 900)}
PAPER_B4 = (140.0, 281.6, 249.8)   # paper at 4 mrad: row1 psi0, row2 psi0, row1 psi180 [kN]


def _case_a_values(result):
    return (result.outer[0, 0] / 1e3, result.outer[1, 0] / 1e3,
            result.flange[0, 0] / 1e3, result.flange[1, 0] / 1e3)


@pytest.mark.parametrize('fz', [350e3, 650e3])
def test_case_a_against_reference(case_a_results, fz):
    result = case_a_results[fz]
    assert result.converged
    ours = _case_a_values(result)
    for value, ref in zip(ours, REFERENCE_A[fz][:4]):
        # docs/testing.md: +-0.5 % for loads >= 1 kN, +-0.01 kN below.
        tol = 0.005 * ref if ref >= 1.0 else 0.01
        assert abs(value - ref) <= tol, (value, ref)
    # The reference prints My to 0.1 kN m: allow 0.5 % plus that rounding.
    my = result.load[4] / 1e3
    assert abs(my - REFERENCE_A[fz][4]) <= 0.005 * abs(REFERENCE_A[fz][4]) + 0.05


@pytest.mark.parametrize('fz', [350e3, 650e3])
def test_case_a_against_paper(case_a_results, fz):
    ours = _case_a_values(case_a_results[fz])
    paper = PAPER_A[fz]
    for k, (value, ref) in enumerate(zip(ours, paper)):
        # docs/testing.md: +-3 %, except row 2 raceway at 650 kN (9.15 kN moves 16 % per 0.01
        # of mu): +-10 %.
        tol = 0.10 if (fz == 650e3 and k == 1) else 0.03
        assert abs(value / ref - 1.0) <= tol, (k, value, ref)


def test_case_a_flange_ratio_on_the_sweep(paper_model):
    from conftest import case_a
    state = None
    for fz in np.linspace(350e3, 650e3, 7):
        result = paper_model.solve(case_a(fz), start=state)
        state = result.state
        assert result.converged
        loaded = result.outer > 1e3
        ratio = result.flange[loaded] / result.outer[loaded]
        # docs/testing.md: Q_f/Q_o = 0.0308 +- 0.0003 at every load.
        assert np.all(np.abs(ratio - 0.0308) <= 0.0003), ratio.min()


def test_case_a_peaks_at_bottom_and_row1_carries_more(case_a_results):
    for result in case_a_results.values():
        assert result.rows[0].max_load_azimuth == 0.0
        assert result.rows[1].max_load_azimuth == 0.0
        assert result.outer[0].sum() > result.outer[1].sum()
    # Paper: the row-1 load zone grows and the row-2 one shrinks with Fz.
    lo, hi = case_a_results[350e3], case_a_results[650e3]
    assert hi.rows[0].loaded_rollers > lo.rows[0].loaded_rollers
    assert hi.rows[1].loaded_rollers < lo.rows[1].loaded_rollers


@pytest.mark.parametrize('mrad', [1, 2, 3, 4])
def test_case_b_against_reference(case_b_results, mrad):
    result = case_b_results[mrad]
    assert result.converged
    z = result.outer.shape[1]
    top = z // 2                                   # psi = 180 deg
    ours = (result.outer[0, 0], result.outer[1, 0], result.outer[0, top], result.outer[1, top],
            result.flange[0].max(), result.flange[1].max())
    for value, ref in zip(np.array(ours) / 1e3, REFERENCE_B[mrad][:6]):
        # docs/testing.md: +-2 % on loads >= 50 kN, +-2.5 kN below.
        tol = 0.02 * ref if ref >= 50.0 else 2.5
        assert abs(value - ref) <= tol, (value, ref)
    # docs/testing.md: +-3 % on My; the table gives My to 1 kN m, so 0.5 kN m of rounding on top.
    my = result.load[4] / 1e3
    assert abs(my - REFERENCE_B[mrad][6]) <= 0.03 * abs(REFERENCE_B[mrad][6]) + 0.5


def test_case_b_pattern(case_b_results):
    r4 = case_b_results[4]
    z = r4.outer.shape[1]
    top = z // 2
    # The two largest loads: psi = 0 of row 2 and psi = 180 deg of row 1 (docs/testing.md).
    assert r4.outer[1, 0] == r4.outer[1].max()
    assert r4.outer[0, top] > 0.8 * r4.outer[0].max()
    # Row 2 loses contact on both flanks (psi = 90..117 deg and 243..270 deg, rollers 10-13 and
    # 27-30) while psi = 180 deg is loaded again (16 kN in the reference, 40.5 kN in the paper).
    flanks = set(range(10, 14)) | set(range(27, 31))
    assert flanks <= set(r4.rows[1].non_contact_rollers)
    assert r4.outer[1, top] > 10e3
    assert r4.rows[0].non_contact_rollers == []
    # Monotonic growth with misalignment of the bottom row-2 and top row-1 loads and of My.
    for a, b in zip((1, 2, 3), (2, 3, 4)):
        ra, rb = case_b_results[a], case_b_results[b]
        assert rb.outer[1, 0] > ra.outer[1, 0]
        assert rb.outer[0, top] > ra.outer[0, top]
        assert rb.load[4] > ra.load[4]
    # Against the paper at 4 mrad: qualitative only, +-30 % on the large loads (docs/testing.md).
    ours = (r4.outer[0, 0], r4.outer[1, 0], r4.outer[0, top])
    for value, ref in zip(np.array(ours) / 1e3, PAPER_B4):
        assert abs(value / ref - 1.0) <= 0.30, (value, ref)
    # The flange ratio is independent of the load level (docs/model.md, Equilibrium).
    loaded = r4.outer > 1e3
    assert np.all(np.abs(r4.flange[loaded] / r4.outer[loaded] - 0.0308) <= 0.0003)
