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
A node that answers each rod-length command with the model node's last output, no work.

The latency benchmark's baseline: what rclpy and DDS cost on this machine alone. It spins as
the nodes do, on the executor its ``--executor`` names.
"""

from rclpy.node import Node
from sensor_msgs.msg import JointState

from rdsr_model.nodes.ros_glue import spin


class EchoNode(Node):
    """Publishes sensor lengths stamped like each command: the model node's last output."""

    NAME = 'model_node'         # it stands in for the model node, under its name

    def __init__(self):
        super().__init__('model_node')
        self.publisher = self.create_publisher(JointState, 'pss_lengths/predicted', 10)
        self.create_subscription(JointState, 'rod_lengths', self.on_command, 100)

    def on_command(self, msg):
        names = [f'S{i}' for i in range(1, 19)]
        self.publisher.publish(JointState(header=msg.header, name=names, position=[0.05] * 18))


def main():
    spin(EchoNode)


if __name__ == '__main__':
    main()
