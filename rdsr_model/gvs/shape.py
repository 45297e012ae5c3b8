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

"""Backbone poses at chosen arc-length samples, for output."""

from __future__ import annotations

import numpy as np

from .kinematics import station_poses
from .model import RobotModel, matrix_to_quaternion


class ShapeSampler:
    """Poses at fixed arc-length samples (m from the base) of the backbone, and the tip."""

    def __init__(self, model: RobotModel, samples: int | np.ndarray = 34):
        if np.ndim(samples) == 0:
            if int(samples) < 2:
                raise ValueError(f'samples: {samples}; accepted range [2, ...)')
            samples = np.linspace(0.0, model.total_length, int(samples))
        self.model = model
        self.arc_length = np.asarray(samples, dtype=float)
        points = [model.locate(s) for s in self.arc_length]
        last = len(model.links) - 1
        points.append((last, model.links[last].length))
        self.tree, stations, _ = model.build_tree(points)
        self.stations, self.tip_station = stations[:-1], stations[-1]

    def poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """SE(3) matrices (N, 4, 4) at the samples, and the tip pose (4, 4)."""
        poses = station_poses(self.tree, q, self.model.base)
        return poses[self.stations], poses[self.tip_station]


def pose_rows(poses: np.ndarray) -> np.ndarray:
    """(N, 4, 4) -> (N, 7) rows x, y, z, qx, qy, qz, qw."""
    return np.hstack([poses[:, :3, 3], matrix_to_quaternion(poses[:, :3, :3])])
