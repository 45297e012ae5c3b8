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

"""Closed forms: circular arc under a tip moment, planar elastica under a tip force."""

import numpy as np
import pytest

from support import CONFIG
from rdsr_model.gvs.description import load_description
from rdsr_model.maths.closed_forms import circular_arc_tip, elastica_tip
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.sampling import ShapeSampler
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.maths.units import GRAM_FORCE


def one_module(strains='{stretch: 0, bend_y: 3, bend_z: 3}', intervals=4):
    return RobotModel(
        load_description(
            CONFIG / 'rdsr_one_module.yaml',
            [
                f'robot.links.module_1.strains={strains}',
                f'robot.links.module_1.discretization.intervals={intervals}',
            ],
        )
    )


def solve_tip(model, scene):
    result = StaticsSolver(StaticsProblem(model, scene)).solve([]).require()
    return ShapeSampler(model, 2).poses(result.q)[1], result


@pytest.mark.parametrize('frame', ['base', 'tip'])
@pytest.mark.parametrize('angle', [0.5, 2.0, 3.6])  # rad of total bending; 3.6 is past 180 deg
def test_tip_moment_gives_a_circular_arc(frame, angle):
    model = one_module()
    ei = model.screw_stiffness(0)[1, 1]
    length = 0.160
    moment = angle * ei / length
    tip, result = solve_tip(model, Scene(tip_wrench=[0, 0, 0, 0, moment, 0], tip_frame=frame))
    kappa = moment / ei
    # Positive moment about +y turns +x toward -z.
    expected = circular_arc_tip(kappa, length)
    assert np.linalg.norm(tip[:3, 3] - expected) < 1e-9
    names = model.coordinate_names()
    assert result.q[names.index('module_1.bend_y_0')] == pytest.approx(angle, abs=1e-9)
    assert abs(result.q[names.index('module_1.stretch_0')]) < 1e-12


@pytest.fixture(scope='module')
def elastica_reference():
    model = one_module('{bend_y: 3, bend_z: 3}')
    sigma = model.screw_stiffness(0)
    force = np.array([0.0, 0.0, -200 * GRAM_FORCE])  # 200 gf transverse
    return force, elastica_tip(sigma[1, 1], sigma[0, 0], 0.160, force)


def test_tip_force_matches_the_elastica(elastica_reference):
    force, reference = elastica_reference
    model = one_module('{bend_y: 3, bend_z: 3}')
    tip, _ = solve_tip(model, Scene(tip_wrench=np.r_[force, 0, 0, 0]))
    assert reference[2] < -0.05  # a large deflection, not a linear case
    assert np.linalg.norm(tip[:3, 3] - reference) <= 1e-4


def test_elastica_error_falls_as_the_bending_order_rises(elastica_reference):
    force, reference = elastica_reference
    errors = []
    for order in range(0, 6):
        model = one_module(f'{{bend_y: {order}, bend_z: {order}}}', intervals=32)
        tip, _ = solve_tip(model, Scene(tip_wrench=np.r_[force, 0, 0, 0]))
        errors.append(np.linalg.norm(tip[:3, 3] - reference))
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-6 * errors[0]
