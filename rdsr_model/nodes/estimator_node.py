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

"""ROS 2 estimator node: measured sensor lengths in, the estimated tip load out."""

from __future__ import annotations

from ..cores.estimator_core import EstimatorCore
from ..cores.messages import MessageFactory
from ..cores.parameters import ESTIMATOR_PARAMETERS
from .ros_glue import (attach_core, create_publishers, declare_parameters,
                       DeclaredParametersNode, guarded, spin, subscribe)


class EstimatorNode(DeclaredParametersNode):
    """Thin wiring of topics and parameters to an EstimatorCore."""

    NAME = 'estimator_node'

    def __init__(self, **kwargs):
        super().__init__(self.NAME, **kwargs)
        params = declare_parameters(self, ESTIMATOR_PARAMETERS)
        factory = MessageFactory.for_rclpy()
        # The core first: it refuses bad parameters before any topic is set up.
        self.core = EstimatorCore(factory, self._publish, params)
        self._outputs = create_publishers(self, factory, 'estimator_node')
        attach_core(self, self.core, ESTIMATOR_PARAMETERS)
        depth, core = params['queue_depth'], self.core
        for key, name, handler in (
                ('rod_lengths', params['rod_lengths_topic'], core.on_rod_lengths),
                ('rod_forces/measured', params['rod_forces_topic'], core.on_rod_forces),
                ('tip_wrench/tare', params['tare_topic'], core.on_tare),
                ('pss_lengths/measured', params['measured_topic'], core.on_measured)):
            subscribe(self, factory, key, name, guarded(self, handler, core.report), depth)

    def _publish(self, topic: str, msg) -> None:
        self._outputs[topic].publish(msg)


def main(args=None) -> None:
    """Run the estimator node (``ros2 run rdsr_model estimator_node``)."""
    spin(EstimatorNode, args)


if __name__ == '__main__':
    main()
