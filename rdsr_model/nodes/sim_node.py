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

"""ROS 2 simulated robot: rod-length commands in; DAQ voltages, ground truth, rod forces out."""

from __future__ import annotations

from ..cores.messages import MessageFactory
from ..cores.parameters import SIM_PARAMETERS
from ..cores.sim_core import SimCore
from .ros_glue import (attach_core, create_publishers, declare_parameters,
                       DeclaredParametersNode, guarded, spin, subscribe)


class SimNode(DeclaredParametersNode):
    """Thin wiring of topics, parameters and a DAQ-rate timer to a SimCore."""

    NAME = 'sim_node'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        params = declare_parameters(self, SIM_PARAMETERS)
        factory = MessageFactory.for_rclpy()
        clock = self.get_clock()
        self.core = SimCore(factory, self._publish, params,
                            start_ns=clock.now().nanoseconds)
        self._outputs = create_publishers(self, factory, 'sim_node')
        attach_core(self, self.core, SIM_PARAMETERS)
        depth = params['queue_depth']
        subscribe(self, factory, 'rod_lengths', params['rod_lengths_topic'],
                  guarded(self, self._on_rod_lengths, self.core.report), depth)
        subscribe(self, factory, 'sim/tip_wrench', params['load_topic'],
                  guarded(self, self.core.on_tip_wrench, self.core.report), depth)
        self.timer = self.create_timer(1.0 / params['daq_rate'],
                                       guarded(self, self._tick, self.core.report))

    def _on_rod_lengths(self, msg) -> None:
        # The actuators take a command from when it arrives, on the node's clock.
        self.core.on_rod_lengths(msg, self.get_clock().now().nanoseconds)

    def _tick(self) -> None:
        self.core.tick(self.get_clock().now().nanoseconds)

    def _publish(self, topic: str, msg) -> None:
        self._outputs[topic].publish(msg)


def main(args=None) -> None:
    """Run the simulated robot (``ros2 run rdsr_model sim_node``)."""
    spin(SimNode, args)


if __name__ == '__main__':
    main()
