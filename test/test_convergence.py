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

"""Convergence of the loaded two-module robot as the bending order and the intervals grow."""

import numpy as np

from support import CONFIG
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.sampling import ShapeSampler, sensor_lengths
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.maths.units import GRAM_FORCE

S_COMMAND = np.array([150, 160, 180, 310, 310, 340]) / 1000
SCENE = Scene(gravity=[9.81, 0, 0], tip_wrench=[300 * GRAM_FORCE, 0.5, -0.5, 0, 0, 0])


def solve(order, intervals):
    overrides = [
        f'robot.links.{m}.{k}'
        for m in ('module_1', 'module_2')
        for k in (
            f'strains={{stretch: 0, bend_y: {order}, bend_z: {order}}}',
            f'discretization.intervals={intervals}',
        )
    ]
    model = RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml', overrides))
    result = StaticsSolver(StaticsProblem(model, SCENE)).solve(S_COMMAND).require()
    return ShapeSampler(model, 2).poses(result.q)[1][:3, 3], sensor_lengths(model, result.q)


def test_tip_and_sensors_converge_with_the_bending_order():
    tip_ref, sensors_ref = solve(7, 16)
    tip_err, sensor_err = [], []
    for order in range(1, 6):
        tip, sensors = solve(order, 16)
        tip_err.append(np.linalg.norm(tip - tip_ref))
        sensor_err.append(np.max(np.abs(sensors - sensors_ref)))
    assert all(b < a for a, b in zip(tip_err, tip_err[1:])), tip_err
    assert all(b < a for a, b in zip(sensor_err, sensor_err[1:])), sensor_err
    assert tip_err[2] < 1e-4  # default order 3: below 0.1 mm


def test_tip_converges_with_the_intervals():
    fine, _ = solve(3, 32)
    errors = [np.linalg.norm(solve(3, intervals)[0] - fine) for intervals in (2, 4, 8, 16)]
    assert all(b < a / 8 for a, b in zip(errors, errors[1:])), errors  # Zanna: 4th order
    assert errors[1] < 5e-5  # the default 4 intervals: below 0.05 mm
