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
The topics of the robot and the nodes: one table of names, message types, sources, QoS, frames.

The estimator node's outputs beyond the wrench are the sensed state: the shape, tip pose
(with its covariance), sensor lengths and strains of the model at the estimated load.

Names follow the ROS 2 topic-name rules: a name starting with ``/`` is fully qualified, any
other is relative to the node's namespace (``/`` here, as for ``ros2 run`` without
``__ns``). ``ros2 bag record`` stores fully-qualified names; :func:`resolve` gives them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class QosProfile:
    """The QoS policies a publisher offers (those that decide compatibility, and the depth)."""

    reliability: str          # 'reliable' or 'best_effort'
    depth: int
    history: str = 'keep_last'
    durability: str = 'volatile'


RELIABLE = QosProfile('reliable', 10)       # rclpy's create_publisher(type, name, 10)
SENSOR_DATA = QosProfile('best_effort', 5)  # rclpy.qos.qos_profile_sensor_data
TF = QosProfile('reliable', 100)            # tf2_ros.TransformBroadcaster's


@dataclass(frozen=True)
class Topic:
    """
    One topic.

    ``source`` is who publishes it: 'actuation' (the robot's stack), 'daq' (the sensor
    acquisition), 'reference' (ground truth, session bookkeeping, a simulation's load),
    'planner' (whoever asks for tip targets), a node of ours, or several. ``frame`` is the
    frame its stamped messages are in (the parameter that names it); empty: none.
    """

    name: str
    msgtype: str
    source: str | tuple[str, ...]
    qos: QosProfile = RELIABLE
    frame: str = ''

    @property
    def sources(self) -> tuple[str, ...]:
        """Return who publishes it."""
        return (self.source,) if isinstance(self.source, str) else self.source

    @property
    def fully_qualified(self) -> str:
        """Return the name resolved in the root namespace."""
        return resolve(self.name)


BASE_FRAME = 'base_frame'
_TABLE = (
    Topic('rod_lengths', 'sensor_msgs/msg/JointState', ('actuation', 'controller_node')),
    Topic('tip_wrench', 'geometry_msgs/msg/WrenchStamped', 'actuation',
          frame='base_frame (a dead load) or tip_frame (a follower load)'),
    Topic('rod_forces/measured', 'sensor_msgs/msg/JointState', ('actuation', 'sim_node')),
    Topic('rod_lengths/measured', 'sensor_msgs/msg/JointState', ('actuation', 'sim_node')),
    Topic('tip_wrench/tare', 'std_msgs/msg/Empty', 'actuation'),
    Topic('daq/voltages', 'std_msgs/msg/Float64MultiArray', ('daq', 'sim_node'), SENSOR_DATA),
    Topic('tip/ground_truth', 'geometry_msgs/msg/PointStamped', ('reference', 'sim_node'),
          frame=BASE_FRAME),
    Topic('sim/tip_wrench', 'geometry_msgs/msg/WrenchStamped', 'reference', frame=BASE_FRAME),
    Topic('session/phase', 'std_msgs/msg/String', 'reference'),
    Topic('backbone', 'geometry_msgs/msg/PoseArray', 'model_node', frame=BASE_FRAME),
    Topic('tip_pose', 'geometry_msgs/msg/PoseStamped', 'model_node', frame=BASE_FRAME),
    Topic('rod_forces', 'sensor_msgs/msg/JointState', 'model_node'),
    Topic('pss_lengths/predicted', 'sensor_msgs/msg/JointState', 'model_node'),
    Topic('backbone_markers', 'visualization_msgs/msg/MarkerArray', 'model_node',
          frame=BASE_FRAME),
    Topic('pss_lengths/measured', 'sensor_msgs/msg/JointState', 'sensor_node'),
    Topic('pss_lengths/error', 'sensor_msgs/msg/JointState', 'sensor_node'),
    Topic('tip_wrench/estimated', 'geometry_msgs/msg/WrenchStamped', 'estimator_node',
          frame='base_frame, or tip_frame with estimate_frame: tip'),
    Topic('tip_wrench/estimated/covariance', 'std_msgs/msg/Float64MultiArray',
          'estimator_node'),
    Topic('backbone/estimated', 'geometry_msgs/msg/PoseArray', 'estimator_node',
          frame=BASE_FRAME),
    Topic('tip_pose/estimated', 'geometry_msgs/msg/PoseWithCovarianceStamped', 'estimator_node',
          frame=BASE_FRAME),
    Topic('pss_lengths/fitted', 'sensor_msgs/msg/JointState', 'estimator_node'),
    Topic('pss_lengths/residual', 'sensor_msgs/msg/JointState', 'estimator_node'),
    Topic('pss_strains/estimated', 'sensor_msgs/msg/JointState', 'estimator_node'),
    Topic('body_modulus/estimated', 'sensor_msgs/msg/JointState', 'estimator_node'),
    Topic('tip_pose/target', 'geometry_msgs/msg/PoseStamped', 'planner', frame=BASE_FRAME),
    Topic('tip_pose/trajectory', 'nav_msgs/msg/Path', 'planner', frame=BASE_FRAME),
    Topic('rod_lengths/target', 'sensor_msgs/msg/JointState', 'inverse_node'),
    Topic('/tf', 'tf2_msgs/msg/TFMessage', ('model_node', 'estimator_node'), TF,
          frame='base_frame, parent of the module ends and the tip (publish_tf)'),
    Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', 'nodes'),
)
TOPICS = {topic.name: topic for topic in _TABLE}
DIAGNOSTICS = TOPICS['/diagnostics']
TRANSFORMS = TOPICS['/tf']
NODES = ('model_node', 'sensor_node', 'estimator_node', 'inverse_node')   # launched, replayed
CONTROL_NODES = ('sim_node', 'controller_node')     # the simulated robot and its controller


def outputs(node: str) -> dict[str, Topic]:
    """Return the topics ``node`` publishes, by name (``/diagnostics`` included)."""
    return {t.name: t for t in _TABLE if node in t.sources or 'nodes' in t.sources}


def by_name(name: str) -> Topic | None:
    """Return the table's topic with this fully-qualified name, or None."""
    return next((t for t in _TABLE if t.fully_qualified == name), None)


_TOKEN = r'[A-Za-z_][A-Za-z0-9_]*'
_NAME = re.compile(rf'/?{_TOKEN}(/{_TOKEN})*')


def resolve(name: str, namespace: str = '/') -> str:
    """
    Return the fully-qualified form of a topic name, as rcl resolves it.

    ValueError for a name that breaks the rules (empty, ``//``, a trailing ``/``, a token
    starting with a digit, characters other than letters, digits and ``_``) or is private
    (``~``: a replayed bag has no node to be private to).
    """
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(
            f'topic name {name!r}: expected tokens of letters, digits and _ joined by /, '
            'each starting with a letter or _, optionally with a leading /')
    if name.startswith('/'):
        return name
    return namespace.rstrip('/') + '/' + name
