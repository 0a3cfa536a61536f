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

"""The layering: the core pulls in no ROS, and no package module imports its own importer."""

import ast
from pathlib import Path
import subprocess
import sys

PACKAGE = Path(__file__).resolve().parents[1] / 'tdirb_ros'


def test_core_imports_no_ros():
    code = ('import sys, tdirb_ros.core; '
            'bad = [m for m in sys.modules if m.startswith(("rclpy", "rosbags")) '
            'or m.endswith("_msgs") or "_msgs." in m]; '
            'print(",".join(bad)); sys.exit(1 if bad else 0)')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr


def _imports():
    """Return module -> the package modules it imports (relative or absolute, typing-only too)."""
    graph = {}
    for path in PACKAGE.rglob('*.py'):
        parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
        name = '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)
        package = name if parts[-1] == '__init__' else name.rpartition('.')[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split('.')[:len(package.split('.')) - node.level + 1]
                    target = '.'.join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ''
                if target.startswith('tdirb_ros'):
                    deps.add(target)
        graph[name] = deps
    return graph


def test_no_import_cycles():
    graph = _imports()
    for start in graph:
        seen, todo = set(), list(graph[start])
        while todo:
            module = todo.pop()
            if module == start:
                raise AssertionError(f'{start} imports itself through {sorted(seen)}')
            if module in graph and module not in seen:
                seen.add(module)
                todo.extend(graph[module])
