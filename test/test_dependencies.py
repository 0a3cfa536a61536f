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

"""The declared dependencies are the imported ones (package.xml for colcon, setup.py for pip)."""

import ast
from pathlib import Path
import re
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]
# Import name -> (package.xml key, setup.py requirement or None for a ROS package).
KNOWN = {
    'numpy': ('python3-numpy', 'numpy'), 'yaml': ('python3-yaml', 'PyYAML'),
    'matplotlib': ('python3-matplotlib', 'matplotlib'), 'rosbags': (None, 'rosbags'),
    'rclpy': ('rclpy', None), 'builtin_interfaces': ('builtin_interfaces', None),
    'rcl_interfaces': ('rcl_interfaces', None), 'geometry_msgs': ('geometry_msgs', None),
    'std_msgs': ('std_msgs', None), 'diagnostic_msgs': ('diagnostic_msgs', None),
    'visualization_msgs': ('visualization_msgs', None),
}
# Optional extras: import name -> setup.py extras_require key (never in install_requires).
OPTIONAL = {'pyarrow': 'parquet', 'distributed': 'fleet'}


def _imported():
    names = set()
    for path in (ROOT / 'tdirb_ros').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names.add(node.module.split('.')[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != 'tdirb_ros'}


def test_every_import_is_declared_and_every_declaration_imported():
    imported = _imported()
    optional = imported & set(OPTIONAL)
    assert optional == set(OPTIONAL)
    imported -= optional
    assert imported <= set(KNOWN), f'imported but not in this test: {imported - set(KNOWN)}'
    xml = set(re.findall(r'<exec_depend>([^<]+)</exec_depend>', (ROOT / 'package.xml')
                         .read_text()))
    setup = (ROOT / 'setup.py').read_text()
    requires = set(re.findall(r"'([A-Za-z][A-Za-z0-9_]*)[<>=]", setup.split('install_requires')[1]
                              .split(']')[0]))
    assert xml == {KNOWN[n][0] for n in imported if KNOWN[n][0]}
    assert requires == {KNOWN[n][1] for n in imported if KNOWN[n][1]}


def test_optional_extras_are_declared_and_imported_only_when_used():
    setup = (ROOT / 'setup.py').read_text()
    for name, extra in OPTIONAL.items():
        assert re.search(rf"'{extra}': \['{name}[<>=]", setup), (name, extra)
    # Importing every module of the package does not import an optional dependency.
    code = ('import sys, importlib, pkgutil, tdirb_ros\n'
            'for m in pkgutil.walk_packages(tdirb_ros.__path__, "tdirb_ros."):\n'
            '    if m.name not in ("tdirb_ros.node", "tdirb_ros.play"):\n'
            '        importlib.import_module(m.name)\n'
            f'print(sorted(set({sorted(OPTIONAL)!r}) & set(sys.modules)))')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.strip() == '[]'
