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

"""The core must not pull in ROS, rosbags or message packages (it runs anywhere)."""

import subprocess
import sys


def test_core_imports_no_ros():
    code = ('import sys, tdirb_ros.core; '
            'bad = [m for m in sys.modules if m.startswith(("rclpy", "rosbags")) '
            'or m.endswith("_msgs") or "_msgs." in m]; '
            'print(",".join(bad)); sys.exit(1 if bad else 0)')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
