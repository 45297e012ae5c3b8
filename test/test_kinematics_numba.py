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

"""The compiled load kernel agrees with the vectorised numpy reference."""

import numpy as np
import pytest

from support import CONFIG
from rdsr_model.gvs import kinematics
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.scene import PointWrench, Scene
from rdsr_model.gvs.statics import StaticsProblem

numba = pytest.importorskip('numba', reason='numba not installed: only the numpy path runs')

SCENE = Scene(
    gravity=[1.0, 2.0, -9.81],
    tip_wrench=[1, 2, 3, 0.1, -0.2, 0.05],
    tip_frame='tip',
    point_wrenches=(
        PointWrench('module_1', 0.07, [0.3, 0.1, -0.2, 0.01, 0.02, 0.0]),
        PointWrench('connector', 0.004, [0.3, 0.1, -0.2, 0.01, 0.02, 0.0]),
    ),
)


@pytest.mark.parametrize(
    'strains, order',
    [
        ('{stretch: 0, bend_y: 3, bend_z: 3}', 4),
        ('{torsion: 2, bend_y: 3, bend_z: 3, stretch: 1, shear_y: 1, shear_z: 1}', 4),
        ('{stretch: 0, bend_y: 3, bend_z: 3}', 2),
    ],
)
@pytest.mark.parametrize(
    'scale', [1e-9, 0.3, 3.0]
)  # small angles, moderate, past the series switch
def test_kernel_matches_numpy(strains, order, scale):
    overrides = [
        f'robot.links.{m}.{k}'
        for m in ('module_1', 'module_2')
        for k in (f'strains={strains}', f'discretization.zanna_order={order}')
    ]
    model = RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml', overrides))
    problem = StaticsProblem(model, SCENE)
    tree = problem.tree
    rng = np.random.default_rng(11)
    for _ in range(3):
        q = rng.normal(size=model.dof) * scale
        for jacobian in (True, False):
            ref = kinematics.generalized_load_numpy(
                tree, q, model.base, problem.dead, problem.follower, jacobian
            )
            got = kinematics.generalized_load(
                tree, q, model.base, problem.dead, problem.follower, jacobian
            )
            assert np.allclose(got[0], ref[0], rtol=1e-12, atol=1e-14)
            if jacobian:
                assert np.allclose(got[1], ref[1], rtol=1e-12, atol=1e-14 * np.abs(ref[1]).max())
            else:
                assert got[1] is None


def test_kernel_is_the_default_when_numba_is_present():
    assert kinematics.compiled_available() and kinematics.using_compiled()


def test_the_switch_turns_the_kernels_off_and_restores_them():
    with kinematics.compiled_kernels(False):
        assert not kinematics.using_compiled()
    assert kinematics.using_compiled()


def test_pose_kernel_matches_numpy(two_module):
    tree, _, _ = two_module.build_tree([(0, 0.013), (1, 0.004), (2, 0.1)])
    q = np.random.default_rng(3).normal(size=two_module.dof) * 0.5
    compiled = kinematics.station_poses(tree, q, two_module.base)
    with kinematics.compiled_kernels(False):
        reference = kinematics.station_poses(tree, q, two_module.base)
    assert np.allclose(compiled, reference, atol=1e-14)
