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

"""Start the model, sensor, tip-load estimator and inverse nodes with config/params.yaml."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch_ros.actions import Node
from rdsr_model.cores.topics import NODES


def generate_launch_description():
    params = os.path.join(get_package_share_directory('rdsr_model'), 'config', 'params.yaml')
    # The inverse node publishes rod_lengths/target; the actuation stack decides, by a remap,
    # whether the robot follows it.
    return LaunchDescription([
        Node(package='rdsr_model', executable=node, name=node, parameters=[params])
        for node in NODES
    ])
