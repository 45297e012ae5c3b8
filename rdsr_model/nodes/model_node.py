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

"""ROS 2 model node: rod-length commands and tip loads in, shape, forces and sensors out."""

from __future__ import annotations

from ..cores.messages import MessageFactory
from ..cores.model_core import ModelCore
from ..cores.parameters import MODEL_PARAMETERS
from .ros_glue import (attach_core, create_publishers, declare_parameters,
                       DeclaredParametersNode, guarded, spin, subscribe)


class ModelNode(DeclaredParametersNode):
    """Thin wiring of topics and parameters to a ModelCore."""

    NAME = 'model_node'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        params = declare_parameters(self, MODEL_PARAMETERS)
        factory = MessageFactory.for_rclpy()
        # The core first: it refuses bad parameters before any topic is set up.
        self.core = ModelCore(factory, self._publish, params)
        self._outputs = create_publishers(self, factory, 'model_node')
        attach_core(self, self.core, MODEL_PARAMETERS)
        depth = params['queue_depth']
        subscribe(self, factory, 'rod_lengths', params['rod_lengths_topic'],
                  guarded(self, self.core.on_rod_lengths, self.core.report), depth)
        subscribe(self, factory, 'tip_wrench', params['tip_wrench_topic'],
                  guarded(self, self.core.on_tip_wrench, self.core.report), depth)

    def _publish(self, topic: str, msg) -> None:
        self._outputs[topic].publish(msg)


def main(args=None) -> None:
    """Run the model node (``ros2 run rdsr_model model_node``)."""
    spin(ModelNode, args)


if __name__ == '__main__':
    main()
