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

"""ROS 2 sensor node: DAQ voltages in, measured PSS lengths and their errors out."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..cores.messages import MessageFactory
from ..cores.parameters import SENSOR_PARAMETERS
from ..cores.sensor_core import SensorCore
from .ros_glue import (create_publishers, declare_parameters, DeclaredParametersNode, guarded,
                       parameter_callback, spin)

OUTPUTS = {
    'pss_lengths/measured': JointState,
    'pss_lengths/error': JointState,
    'diagnostics': DiagnosticArray,
}


class SensorNode(DeclaredParametersNode):
    """Thin wiring of topics and parameters to a SensorCore."""

    def __init__(self, **kwargs):
        super().__init__('sensor_node', **kwargs)
        params = declare_parameters(self, SENSOR_PARAMETERS)
        self._outputs = create_publishers(self, OUTPUTS)
        self.core = SensorCore(MessageFactory.for_rclpy(), self._publish, params)
        self.add_on_set_parameters_callback(parameter_callback(self.core.set_parameters))
        self.create_subscription(
            Float64MultiArray,
            params['voltages_topic'],
            guarded(self, self._on_voltages, self.core.report), params['queue_depth'])
        self.create_subscription(
            JointState,
            'pss_lengths/predicted',
            guarded(self, self.core.on_predicted, self.core.report), params['queue_depth'])

    def _on_voltages(self, msg) -> None:
        # Float64MultiArray carries no stamp: the receive time on the node's clock stands in.
        self.core.on_voltages(msg, self.get_clock().now().nanoseconds)

    def _publish(self, topic: str, msg) -> None:
        self._outputs[topic].publish(msg)


def main(args=None) -> None:
    spin(SensorNode, args)


if __name__ == '__main__':
    main()
