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

"""The robot model: coordinates, rods, sensors and the base pose, from the description."""

import numpy as np
import pytest

from support import CONFIG
from rdsr_model.gvs import kinematics
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.maths.rotations import matrix_to_quaternion, quaternion_to_matrix


def test_coordinates_partition_q_by_link(two_module):
    names = two_module.coordinate_names()
    assert len(names) == two_module.dof == 18
    assert names[0] == 'module_1.bend_y_0' and names[-1] == 'module_2.stretch_0'
    covered = np.concatenate([np.arange(two_module.dof)[c] for c in two_module.columns.values()])
    assert sorted(covered) == list(range(two_module.dof))


def test_rods_sit_on_their_circle_and_sensors_along_them(two_module):
    for rod in two_module.rods:
        assert np.linalg.norm(rod.offset) == pytest.approx(0.016)
        assert rod.offset[0] == 0.0
    for sensor in two_module.sensors:
        rod = two_module.rods[sensor.rod]
        assert sensor.link == rod.link
        assert np.allclose(sensor.offset / 0.021, rod.offset / 0.016)
    assert [sum(s.rod == k for s in two_module.sensors) for k in range(6)] == [3] * 6
    assert np.allclose(two_module.sensor_rest_lengths, 0.050)
    assert two_module.total_length == pytest.approx(0.330)


@pytest.mark.parametrize('angle', [0.3, np.pi / 2, 2.5])
def test_the_base_pose_moves_the_whole_robot(angle):
    turn = [0.0, 0.0, float(np.sin(angle / 2)), float(np.cos(angle / 2))]    # about +z
    moved = RobotModel(load_description(
        CONFIG / 'rdsr_two_module.yaml',
        [f'robot.base.orientation={turn}', 'robot.base.position=[0.1, -0.2, 0.3]']))
    tree, _, ends = moved.build_tree([])
    tip = kinematics.station_poses(tree, np.zeros(moved.dof), moved.base)[ends[-1]][:3, 3]
    expected = np.array([0.1, -0.2, 0.3]) + 0.330 * np.array([np.cos(angle), np.sin(angle), 0])
    assert np.allclose(tip, expected, atol=1e-15)


def test_quaternions_round_trip():
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        back = matrix_to_quaternion(quaternion_to_matrix(q))
        assert np.allclose(back, q) or np.allclose(back, -q)
