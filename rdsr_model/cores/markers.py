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

"""RViz markers of an estimate: the backbone line and the sensor spans coloured by strain."""

from __future__ import annotations

import numpy as np

from . import messages as msgs

BACKBONE_WIDTH = 0.004   # m
SPAN_WIDTH = 0.003       # m
STRAIN_SCALE = 0.05      # the strain shown fully red or blue, unless a larger one is present


def backbone_markers(factory: msgs.MessageFactory, stamp: int, frame: str, line_points: list,
                     span_ends: np.ndarray, strains: np.ndarray):
    """
    Return the MarkerArray of an estimate: the backbone line and the sensor spans.

    A LINE_STRIP through ``line_points`` (geometry_msgs/Point) and a LINE_LIST of the sensor
    spans (``span_ends``: two points per sensor), blue when shortened and red when stretched.
    """
    f = factory
    head = msgs.header(f, stamp, frame)
    identity = msgs.pose(f, np.eye(4), np.array([0.0, 0.0, 0.0, 1.0]))
    vec = 'geometry_msgs/msg/Vector3'
    marker = 'visualization_msgs/msg/Marker'
    line = f.new(marker, header=head, ns='backbone', id=0, type=4, action=0, pose=identity,
                 scale=f.new(vec, x=BACKBONE_WIDTH, y=0.0, z=0.0),
                 color=msgs.color(f, (0.2, 0.2, 0.2, 1.0)), points=line_points)
    limit = max(STRAIN_SCALE, float(np.max(np.abs(strains)))) if strains.size else STRAIN_SCALE
    colors = []
    for t in 0.5 + 0.5 * np.clip(strains / limit, -1.0, 1.0):
        colors += [msgs.color(f, (t, 0.2, 1.0 - t, 1.0))] * 2
    spans = f.new(marker, header=head, ns='pss', id=1, type=5, action=0, pose=identity,
                  scale=f.new(vec, x=SPAN_WIDTH, y=0.0, z=0.0),
                  color=msgs.color(f, (1.0, 1.0, 1.0, 1.0)),
                  points=f.points(span_ends), colors=colors)
    return f.new('visualization_msgs/msg/MarkerArray', markers=[line, spans])
