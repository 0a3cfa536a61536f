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

"""Bearing description: YAML preset, validation messages, impossible geometry."""

from pathlib import Path

import pytest

from tdirb_ros.core import BearingConfig, ConfigError, load_config, parse_overrides
from tdirb_ros.core.config import PRESET_PATH


def test_shipped_preset_is_the_default():
    assert PRESET_PATH.is_file()
    assert load_config(PRESET_PATH) == BearingConfig()


def test_every_field_documents_unit_range_or_choices_and_source():
    for key, entry in BearingConfig().describe().items():
        assert entry['source'], key
        if key != 'name':
            assert 'unit' in entry or 'choices' in entry, key


@pytest.mark.parametrize('key,value,words', [
    ('friction_coefficient', 1.5, ['friction_coefficient', '1.5', 'range']),
    ('rollers_per_row', 2, ['rollers_per_row', '2']),
    ('rollers_per_row', 40.5, ['integer']),
    ('effective_roller_length_m', -0.1, ['effective_roller_length_m', '-0.1']),
    ('crown_profile', 'parabolic', ['crown_profile', 'iso_log']),
    ('youngs_modulus_pa', float('nan'), ['youngs_modulus_pa']),
    ('poisson_ratio', 'soft', ['poisson_ratio', 'number']),
    ('roller_half_angle_deg', 1.5, ['roller_half_angle_deg', '0.85']),
    ('rollers_per_row', 60, ['do not fit']),
    ('effective_roller_length_m', 0.2, ['exceeds the roller length']),
    ('inner_raceway_angle_deg', 12.8, ['roller_half_angle_deg']),
])
def test_bad_values_name_key_and_value(key, value, words):
    with pytest.raises(ConfigError) as info:
        BearingConfig().with_overrides({key: value})
    for word in words:
        assert word in str(info.value)


def test_inconsistent_cone_apexes_are_refused():
    # Angles consistent with each other but not with the diameters: apexes do not meet.
    with pytest.raises(ConfigError, match='apexes'):
        BearingConfig().with_overrides({'inner_raceway_angle_deg': 20.8,
                                        'outer_raceway_angle_deg': 22.5})


def test_unknown_key_is_refused():
    with pytest.raises(ConfigError, match='unknown bearing key .frictoin'):
        BearingConfig().with_overrides({'frictoin': 0.1})


def test_overrides_are_parsed_as_yaml_scalars():
    cfg = load_config(None, parse_overrides(['friction_coefficient=0.1', 'slices=40',
                                             'crown_profile=flat']))
    assert cfg.friction_coefficient == 0.1 and cfg.slices == 40 and cfg.crown_profile == 'flat'
    with pytest.raises(ConfigError, match='KEY=VALUE'):
        parse_overrides(['slices'])


def test_file_errors_name_the_file(tmp_path: Path):
    missing = tmp_path / 'nope.yaml'
    with pytest.raises(ConfigError, match='nope.yaml'):
        load_config(missing)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('slices: [1, 2\n')
    with pytest.raises(ConfigError, match='bad.yaml: not valid YAML'):
        load_config(bad)
    wrong = tmp_path / 'wrong.yaml'
    wrong.write_text('slices: 1\n')
    with pytest.raises(ConfigError, match='wrong.yaml: slices'):
        load_config(wrong)


def test_the_shipped_preset_is_written_from_the_declarations():
    # One source for each default, unit, range and source note: the dataclass fields. Rewrite
    # the file with render_preset() after changing one.
    from tdirb_ros.core.config import render_preset
    assert PRESET_PATH.read_text() == render_preset()
