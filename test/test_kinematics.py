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

"""Poses and Jacobians on the station tree (eqs. 1-9), against closed forms and differences."""

import numpy as np
import pytest

from support import central_difference
from rdsr_model.gvs import kinematics
from rdsr_model.gvs.configurations import arc_strain


@pytest.mark.parametrize('kernel', [True, False], ids=['compiled', 'numpy'])
@pytest.mark.parametrize('arc, angle, plane', [(0.160, 0.7, 0.3), (0.168, 2.9, -2.0),
                                               (0.150, 1e-7, 1.0)])
def test_constant_strain_gives_the_arc_exactly(two_module, kernel, arc, angle, plane):
    """A constant strain integrates exactly: module 1's end lies on the circular arc."""
    q = arc_strain(two_module, 0, arc, angle, plane)
    tree, _, ends = two_module.build_tree([])
    with kinematics.compiled_kernels(kernel and kinematics.compiled_available()):
        poses = kinematics.station_poses(tree, q, two_module.base)
    toward = np.array([0.0, np.cos(plane), np.sin(plane)])
    expected = arc * (np.sin(angle) / angle * np.array([1.0, 0, 0])
                      + 2 * np.sin(angle / 2) ** 2 / angle * toward)    # 1 - cos, exactly
    assert np.allclose(poses[ends[0]][:3, 3], expected, atol=1e-15)
    heading = poses[ends[0]][:3, 0]
    assert np.allclose(heading, np.cos(angle) * np.array([1.0, 0, 0]) + np.sin(angle) * toward,
                       atol=1e-15)


def test_geometric_jacobian_matches_pose_differences(two_module):
    tree, stations, _ = two_module.build_tree([(0, 0.05), (1, 0.004), (2, 0.16)])
    q = np.random.default_rng(4).normal(size=two_module.dof) * 0.3
    poses, jac = kinematics.station_jacobians(tree, q, two_module.base)
    for s in stations:
        g_inv = np.linalg.inv(poses[s])
        dg = central_difference(lambda y: kinematics.station_poses(tree, y, two_module.base)[s], q)
        for k in range(q.size):
            twist = g_inv @ dg[..., k]
            body = np.concatenate([[twist[2, 1], twist[0, 2], twist[1, 0]], twist[:3, 3]])
            assert np.allclose(body, jac[s][:, k], atol=1e-8)


def test_branches_do_not_change_the_chain(two_module):
    q = np.random.default_rng(5).normal(size=two_module.dof) * 0.3
    plain, _, ends = two_module.build_tree([])
    branched, _, ends_b = two_module.build_tree([(0, 0.013), (2, 0.1)])
    tip = kinematics.station_poses(plain, q, two_module.base)[ends[-1]]
    tip_b = kinematics.station_poses(branched, q, two_module.base)[ends_b[-1]]
    assert np.allclose(tip, tip_b, atol=1e-15)
