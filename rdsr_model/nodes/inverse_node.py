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

"""ROS 2 inverse-statics node: tip targets in, rod-length targets (rod_lengths/target) out."""

from __future__ import annotations

from ..cores.inverse_core import InverseCore
from ..cores.messages import MessageFactory
from ..cores.parameters import INVERSE_PARAMETERS
from .ros_glue import (attach_core, create_publishers, declare_parameters,
                       DeclaredParametersNode, guarded, spin, subscribe)


class InverseNode(DeclaredParametersNode):
    """Thin wiring of topics and parameters to an InverseCore."""

    NAME = 'inverse_node'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        params = declare_parameters(self, INVERSE_PARAMETERS)
        factory = MessageFactory.for_rclpy()
        self._outputs = create_publishers(self, factory, 'inverse_node')
        self.core = InverseCore(factory, self._publish, params)
        attach_core(self, self.core, INVERSE_PARAMETERS)
        depth, core = params['queue_depth'], self.core
        for key, name, handler in (
                ('rod_lengths', params['rod_lengths_topic'], core.on_rod_lengths),
                ('tip_wrench', params['tip_wrench_topic'], core.on_tip_wrench),
                ('tip_pose/target', params['target_topic'], core.on_target)):
            subscribe(self, factory, key, name, guarded(self, handler, core.report), depth)

    def _publish(self, topic: str, msg) -> None:
        self._outputs[topic].publish(msg)


def main(args=None) -> None:
    """Run the inverse-statics node (``ros2 run rdsr_model inverse_node``)."""
    spin(InverseNode, args)


if __name__ == '__main__':
    main()
