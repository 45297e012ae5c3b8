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
What is sampled from a solution for output.

Backbone poses, the tip, and the sensors' lengths, strains (eq. 17 over each span) and span
points.
"""

from __future__ import annotations

import weakref

import numpy as np

from ..maths.rotations import matrix_to_quaternion
from .kinematics import station_pose_jacobians, station_poses
from .model import RobotModel


class ShapeSampler:
    """
    Poses at arc-length samples (m from the base) of the backbone, the tip and the module ends.

    The module ends are the soft links' distal ends, in the order of ``model.bases``.

    With ``span_points`` > 0, also that many evenly spaced points along each sensor's span, on
    the sensor's own line (offset from the backbone), from the same pose recursion: on a tree
    of their own (the chain through the interval ends, as the samples'), so that the poses
    alone cost none of their stations.
    """

    def __init__(self, model: RobotModel, samples: int | np.ndarray = 34, span_points: int = 0):
        if np.ndim(samples) == 0:
            if int(samples) < 2:
                raise ValueError(f'samples: {samples}; accepted range [2, ...)')
            samples = np.linspace(0.0, model.total_length, int(samples))
        self.model = model
        self.arc_length = np.asarray(samples, dtype=float)
        self.span_points = span_points
        last = len(model.links) - 1
        ends = [(i, model.links[i].length) for i in model.bases]
        points = ([model.locate(s) for s in self.arc_length] + ends
                  + [(last, model.links[last].length)])
        self.tree, stations, _ = model.build_tree(points)
        samples = len(self.arc_length)
        self.stations = np.array(stations[:samples])
        self.end_stations = np.array(stations[samples:-1])
        self.tip_station = stations[-1]
        arcs = []
        for sensor in model.sensors if span_points else ():
            start = model.link_start[sensor.link]
            arcs += list(np.linspace(start + sensor.span[0], start + sensor.span[1], span_points))
        self.span_tree, span_stations, _ = model.build_tree([model.locate(s) for s in arcs])
        self.span_stations = np.array(span_stations, dtype=int)
        self.offsets = np.repeat(np.array([s.offset for s in model.sensors]).reshape(-1, 3),
                                 span_points, axis=0)

    def poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return SE(3) matrices (N, 4, 4) at the samples, and the tip pose (4, 4)."""
        poses = station_poses(self.tree, q, self.model.base)
        return poses[self.stations], poses[self.tip_station]

    def frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the sample poses, the tip pose and the soft links' end poses (M, 4, 4)."""
        poses = station_poses(self.tree, q, self.model.base)
        return poses[self.stations], poses[self.tip_station], poses[self.end_stations]

    def spans(self, q: np.ndarray) -> np.ndarray:
        """Return the span points (sensors x points, 3)."""
        if not self.span_stations.size:
            return np.zeros((len(self.model.sensors), self.span_points, 3))
        ends = station_poses(self.span_tree, q, self.model.base)[self.span_stations]
        points = ends[:, :3, 3] + np.einsum('nij,nj->ni', ends[:, :3, :3], self.offsets)
        return points.reshape(len(self.model.sensors), self.span_points, 3)

    def shape(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the sample poses, the tip pose, and the span points (sensors x points, 3)."""
        return (*self.poses(q), self.spans(q))


def pose_rows(poses: np.ndarray) -> np.ndarray:
    """Return (N, 4, 4) poses as (N, 7) rows x, y, z, qx, qy, qz, qw."""
    return np.hstack([poses[:, :3, 3], matrix_to_quaternion(poses[:, :3, :3])])


def sensor_lengths(model: RobotModel, q: np.ndarray) -> np.ndarray:
    """Return the lengths (m) of the sensors S1..Sn, each span with its own Gauss points."""
    if model.sensor_paths is None:
        return np.zeros(0)
    return model.sensor_paths.lengths(q)


def strains_of(model: RobotModel, lengths: np.ndarray) -> np.ndarray:
    """Return the engineering strains (l - l0) / l0 of sensor lengths, l0 the span length."""
    rest = model.sensor_rest_lengths
    return (lengths - rest) / rest


def sensor_strains(model: RobotModel, q: np.ndarray) -> np.ndarray:
    """Return the sensors' engineering strains at q."""
    return strains_of(model, sensor_lengths(model, q))


class TipKinematics:
    """Tip pose and its geometric Jacobian in base-frame axes (rows: rotation, then position)."""

    def __init__(self, model: RobotModel):
        last = len(model.links) - 1
        self.model = model
        self.tree, stations, _ = model.build_tree([(last, model.links[last].length)])
        self.station = stations[0]

    @classmethod
    def of(cls, model: RobotModel) -> TipKinematics:
        """Return the model's tip kinematics, built once (a tree costs up to ms to build)."""
        if model not in _TIP_KINEMATICS:
            _TIP_KINEMATICS[model] = cls(model)
        return _TIP_KINEMATICS[model]

    def pose_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the tip pose g (4, 4) and dC/dq (6, n): [R J_w; R J_v], J the body Jacobian (9).

        A change dq turns the tip by R J_w dq (rad, base axes) and moves it by R J_v dq (m).
        """
        poses, jacobians = station_pose_jacobians(self.tree, q, self.model.base)
        pose, body = poses[self.station], jacobians[self.station]
        rotation = pose[:3, :3]
        return pose, np.vstack([rotation @ body[:3], rotation @ body[3:]])


_TIP_KINEMATICS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
