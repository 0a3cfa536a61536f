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

"""The package builds and tests with colcon (the apt-Jazzy route) against this Python."""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
COLCON = Path(sys.executable).with_name('colcon')


@pytest.mark.slow
def test_colcon_build_and_test(tmp_path):
    assert COLCON.exists(), 'colcon is installed by requirements-dev.txt (make venv)'
    src = tmp_path / 'ws' / 'src' / 'tdirb_ros'
    src.mkdir(parents=True)
    for name in ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'tdirb_ros', 'test',
                 'tools', 'pytest.ini'):
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, src / name, ignore=shutil.ignore_patterns('__pycache__'))
        else:
            shutil.copy2(source, src / name)
    ws = tmp_path / 'ws'
    env = dict(os.environ)
    build = subprocess.run([str(COLCON), 'build'], cwd=ws, env=env, capture_output=True,
                           text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    exe = ws / 'install' / 'tdirb_ros' / 'lib' / 'tdirb_ros' / 'tdirb'   # what `ros2 run` finds
    assert exe.exists()
    assert (ws / 'install' / 'tdirb_ros' / 'share' / 'tdirb_ros' / 'package.xml').exists()
    assert (ws / 'install' / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'tdirb_ros').exists() or any(
        (ws / 'install' / 'tdirb_ros').rglob('resource_index/packages/tdirb_ros'))
    run = subprocess.run(['bash', '-c', f'source {ws}/install/setup.bash && {exe} solve '
                          '--fx 1090e3 --fz 350e3 --tilt-x 0 --tilt-y 0 --json'],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert '"converged": true' in run.stdout
    tested = subprocess.run([str(COLCON), 'test', '--packages-select', 'tdirb_ros',
                             '--pytest-args', 'test/test_config.py'], cwd=ws, env=env,
                            capture_output=True, text=True, timeout=300)
    assert tested.returncode == 0, tested.stdout + tested.stderr
    result = subprocess.run([str(COLCON), 'test-result', '--all'], cwd=ws, env=env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and '0 errors, 0 failures' in result.stdout, result.stdout
