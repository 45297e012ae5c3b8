# Copyright 2026 rdsr_model developers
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

"""The numeric core and the offline tools import without ROS (no rclpy, no message packages)."""

import subprocess
import sys

CORE = ['lie', 'strain_basis', 'description', 'model', 'kinematics', 'statics', 'solver',
        'sensors', 'shape', 'messages', 'model_core', 'sensor_core', 'replay', 'session',
        'calibrate', 'report', 'cli']
BLOCKED = ['rclpy', 'sensor_msgs', 'geometry_msgs', 'std_msgs', 'diagnostic_msgs',
           'visualization_msgs', 'rcl_interfaces', 'builtin_interfaces']


def test_core_imports_without_ros():
    code = '; '.join(
        ['import sys'] + [f'sys.modules[{name!r}] = None' for name in BLOCKED]
        + [f'import rdsr_model.{module}' for module in CORE] + ['print("ok")'])
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == 'ok', out.stderr
