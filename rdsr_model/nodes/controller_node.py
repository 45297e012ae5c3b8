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

"""ROS 2 controller node: tip targets and trajectories in, closed-loop rod_lengths out."""

from __future__ import annotations

from ..cores.controller_core import ControllerCore
from ..cores.messages import MessageFactory
from ..cores.parameters import CONTROLLER_PARAMETERS
from .ros_glue import (attach_core, create_publishers, declare_parameters,
                       DeclaredParametersNode, guarded, spin, subscribe)


class ControllerNode(DeclaredParametersNode):
    """Thin wiring of topics, parameters and a control-rate timer to a ControllerCore."""

    NAME = 'controller_node'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        params = declare_parameters(self, CONTROLLER_PARAMETERS)
        factory = MessageFactory.for_rclpy()
        self.core = core = ControllerCore(factory, self._publish, params)
        self._outputs = create_publishers(self, factory, 'controller_node')
        attach_core(self, core, CONTROLLER_PARAMETERS)
        depth = params['queue_depth']
        for key, name, handler in (
                ('tip_pose/target', params['target_topic'], core.on_target),
                ('tip_pose/trajectory', params['trajectory_topic'], core.on_trajectory),
                ('tip_pose/estimated', params['feedback_topic'], core.on_feedback),
                ('tip_wrench/estimated', params['load_topic'], core.on_tip_wrench),
                ('body_modulus/estimated', params['modulus_topic'], core.on_modulus),
                ('rod_lengths/measured', params['measured_lengths_topic'],
                 core.on_measured_lengths)):
            subscribe(self, factory, key, name, guarded(self, handler, core.report), depth)
        self.timer = self.create_timer(1.0 / params['rate'],
                                       guarded(self, self._tick, core.report))

    def _tick(self) -> None:
        self.core.tick(self.get_clock().now().nanoseconds)

    def _publish(self, topic: str, msg) -> None:
        self._outputs[topic].publish(msg)


def main(args=None) -> None:
    """Run the controller node (``ros2 run rdsr_model controller_node``)."""
    spin(ControllerNode, args)


if __name__ == '__main__':
    main()
