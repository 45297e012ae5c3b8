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

"""
Start the whole system with no hardware: the simulated robot, the nodes, the controller.

The simulated robot (sim_node) stands in for the rig: it follows rod_lengths and publishes
daq/voltages, tip/ground_truth and, when set, rod_forces/measured; the controller closes the
loop on the estimator's sensed tip and load. Send a tip_pose/target (or a tip_pose/trajectory)
and watch it in rviz (``rviz2 -d share/rdsr_model/rviz/rdsr_model.rviz``).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch_ros.actions import Node
from rdsr_model.cores.topics import CONTROL_NODES

SENSING = ('model_node', 'sensor_node', 'estimator_node')
# A warm estimate takes a few ms: a DAQ faster than the estimator keeps up with would queue
# samples behind it, and the controller would see its sensed tip late (feedback_timeout).
OVERRIDES = {'sim_node': {'daq_rate': 100.0}}


def generate_launch_description():
    params = os.path.join(get_package_share_directory('rdsr_model'), 'config', 'params.yaml')
    return LaunchDescription([
        Node(package='rdsr_model', executable=node, name=node,
             parameters=[params] + ([OVERRIDES[node]] if node in OVERRIDES else []))
        for node in SENSING + CONTROL_NODES
    ])
