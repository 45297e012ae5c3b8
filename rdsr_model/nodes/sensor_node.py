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

from ..cores.messages import MessageFactory
from ..cores.parameters import SENSOR_PARAMETERS
from ..cores.sensor_core import SensorCore
from .ros_glue import (attach_core, create_publishers, declare_parameters,
                       DeclaredParametersNode, guarded, spin, subscribe)


class SensorNode(DeclaredParametersNode):
    """Thin wiring of topics and parameters to a SensorCore."""

    NAME = 'sensor_node'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        params = declare_parameters(self, SENSOR_PARAMETERS)
        factory = MessageFactory.for_rclpy()
        self._outputs = create_publishers(self, factory, 'sensor_node')
        self.core = SensorCore(factory, self._publish, params)
        attach_core(self, self.core, SENSOR_PARAMETERS)
        depth = params['queue_depth']
        # The DAQ's samples come best effort (sensor data), which a reliable reader would miss.
        subscribe(self, factory, 'daq/voltages', params['voltages_topic'],
                  guarded(self, self._on_voltages, self.core.report), depth)
        subscribe(self, factory, 'pss_lengths/predicted', 'pss_lengths/predicted',
                  guarded(self, self.core.on_predicted, self.core.report), depth)

    def _on_voltages(self, msg) -> None:
        # Float64MultiArray carries no stamp: the receive time on the node's clock stands in.
        self.core.on_voltages(msg, self.get_clock().now().nanoseconds)

    def _publish(self, topic: str, msg) -> None:
        self._outputs[topic].publish(msg)


def main(args=None) -> None:
    """Run the sensor node (``ros2 run rdsr_model sensor_node``)."""
    spin(SensorNode, args)


if __name__ == '__main__':
    main()
