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

"""Linters: ament_flake8, ament_pep257 and the licence header on every Python file."""

from pathlib import Path

from ament_flake8.main import main_with_errors
from ament_pep257.main import main as pep257_main
import pytest

ROOT = Path(__file__).resolve().parents[1]
DIRECTORIES = ('tdirb_ros', 'test', 'tools')
SOURCES = [str(ROOT / name) for name in DIRECTORIES]


@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=SOURCES)
    assert rc == 0, f'{len(errors)} flake8 errors:\n' + '\n'.join(errors)


@pytest.mark.linter
def test_pep257():
    rc = pep257_main(argv=SOURCES)
    assert rc == 0, 'pep257 errors (see output above)'


@pytest.mark.linter
def test_licence_headers():
    missing = []
    for path in sorted(p for name in DIRECTORIES for p in (ROOT / name).rglob('*.py')):
        text = path.read_text()
        if text.strip() and 'Licensed under the Apache License, Version 2.0' not in text[:800]:
            missing.append(str(path.relative_to(ROOT)))
    assert not missing, f'no Apache-2.0 header: {missing}'
