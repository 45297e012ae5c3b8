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

"""Rods as axial springs: l(q) = l_cmd (1 + u / EA), where the rod set needs it."""

import numpy as np
import pytest

from support import CONFIG, central_difference
from rdsr_model.gvs import kinematics
from rdsr_model.gvs.checks import (DETERMINED_CONDITION, ValidityCheck, reduced_tangent,
                                   smallest_eigenvalue, stability, compliant_tangent)
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.sampling import sensor_lengths
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.gvs.strain_presets import LADDER
from rdsr_model.inverse.statics import InverseStatics, TipKinematics
from rdsr_model.inverse.tip_load import EstimatorOptions, TipLoadEstimator
from rdsr_model.resources import config_path

FOUR_RODS = CONFIG.parent / 'examples' / 'four_rod_module.yaml'
S = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])


@pytest.fixture(scope='module')
def four_rods():
    return RobotModel(load_description(FOUR_RODS))


@pytest.fixture(params=['compiled', 'numpy'])
def kernels(request):
    """Each test twice: on the compiled kernels where numba is present, and on numpy."""
    with kinematics.compiled_kernels(kinematics.using_compiled()
                                     and request.param == 'compiled'):
        yield request.param


def closed_form(model, commands):
    """
    Return the rod forces of a straight module pulled along its axis (no bending, by symmetry).

    Every path is L (1 + e) (e the constant stretch), so each rod's force is
    u_i = EA (L (1 + e) / l_i - 1), and the stretch's equilibrium EA_b e + sum u_i = 0
    (K = EA_b L, dl_i/de = L) is linear in e.
    """
    link = model.links[0]
    length, body, ea = link.length, link.body, model.rod_axial_stiffness
    ea_body = body.youngs_modulus * np.pi * (body.outer_radius**2 - body.inner_radius**2)
    stretch = np.sum(ea * (1 - length / commands)) / (ea_body + np.sum(ea * length / commands))
    return ea * (length * (1 + stretch) / commands - 1)


@pytest.mark.parametrize('commands', [[0.199] * 4, [0.199, 0.198, 0.199, 0.198]])
def test_four_rods_at_90_degrees_share_their_force_as_springs(four_rods, kernels, commands):
    """Equal commands: equal forces; opposite pairs unequal: the springs' split, by hand."""
    problem = StaticsProblem(four_rods, Scene())
    assert problem.rod_compliance               # dependent rods: springs by default
    commands = np.array(commands)
    result = StaticsSolver(problem).solve(commands).require()
    assert np.allclose(result.rod_forces, closed_form(four_rods, commands), rtol=1e-8, atol=0)
    assert result.condition < 1e4 and stability(problem, result.x, commands).stable


def test_four_inextensible_rods_leave_their_forces_undetermined_and_say_so(four_rods):
    problem = StaticsProblem(four_rods, Scene(rod_compliance=False))
    assert not problem.rod_compliance
    result = StaticsSolver(problem).solve(np.full(4, 0.199)).require()
    assert result.condition > DETERMINED_CONDITION
    warnings = ValidityCheck(four_rods).warnings(result.q, result.rod_forces, result.condition)
    assert any('not determined by the command' in w for w in warnings)
    springs = StaticsSolver(StaticsProblem(four_rods, Scene())).solve(np.full(4, 0.199)).require()
    assert not any('not determined' in w for w in ValidityCheck(four_rods).warnings(
        springs.q, springs.rod_forces, springs.condition))


def test_under_load_four_rods_have_determined_forces(four_rods):
    """Gravity and 1 N down: finite forces, the same warm or cold, the rods stretched."""
    scene = Scene(gravity=[0, 0, -9.81], tip_wrench=[0, 0, -1.0, 0, 0, 0])
    problem = StaticsProblem(four_rods, scene)
    solver = StaticsSolver(problem)
    first = solver.solve(np.full(4, 0.199)).require()
    command = np.array([0.198, 0.199, 0.200, 0.199])
    warm, cold = solver.solve(command, first).require(), solver.solve(command).require()
    assert np.allclose(warm.x, cold.x, atol=1e-9)
    assert np.max(np.abs(cold.rod_forces)) < 10.0
    paths = four_rods.rod_paths.lengths(cold.q)
    stretched = command * (1 + cold.rod_forces / four_rods.rod_axial_stiffness)
    assert np.allclose(paths, stretched, rtol=0, atol=1e-12)


def test_the_jacobian_with_compliant_rods_is_the_residual_derivative(kernels):
    """dr/dx against central differences, rods as springs on the bundled robot, loaded."""
    model = RobotModel(load_description(config_path('rdsr_two_module.yaml')))
    scene = Scene(gravity=[9.81, 0, 0], tip_wrench=[0.3, -0.5, 0.6, 0, 0, 0.01],
                  rod_compliance=True)
    problem = StaticsProblem(model, scene)
    assert problem.rod_compliance and np.all(problem.compliance > 0)
    x = StaticsSolver(problem).solve(S).require().x
    r, jac = problem.evaluate(x, S)
    assert np.allclose(r, problem.residual(x, S), rtol=0, atol=1e-14)
    numeric = central_difference(lambda y: problem.residual(y, S), x, 1e-7)
    assert np.allclose(jac, numeric, rtol=1e-6, atol=1e-6 * np.max(np.abs(numeric)))
    stretch = problem.command_stretch(x)
    command = central_difference(lambda lengths: problem.residual(x, lengths), S, 1e-7)
    assert np.allclose(command[problem.dof:], -np.diag(stretch), rtol=0, atol=1e-8)


def test_compiled_and_numpy_residuals_agree_with_compliant_rods():
    model = RobotModel(load_description(config_path('rdsr_two_module.yaml')))
    problem = StaticsProblem(model, Scene(gravity=[9.81, 0, 0], rod_compliance=True))
    x = StaticsSolver(problem).solve(S).require().x
    with kinematics.compiled_kernels(False):
        reference = problem.assemble(x, S)
    compiled = problem.evaluate(x, S)
    assert np.allclose(compiled[0], reference[0], rtol=0, atol=1e-12)
    assert np.allclose(compiled[1], reference[1], rtol=1e-12, atol=1e-12)


def test_stiff_springs_are_the_constraints_in_the_limit():
    """
    The Schur complement's smallest eigenvalue tends to the constrained tangent's, as 1 / EA.

    The rods' own bending stiffness left out: it would grow with their modulus.
    """
    model = RobotModel(load_description(config_path('rdsr_two_module.yaml')))
    inextensible = StaticsProblem(model, Scene(gravity=[9.81, 0, 0], rod_stiffness=False))
    x = StaticsSolver(inextensible).solve(S).require().x
    hard = smallest_eigenvalue(*reduced_tangent(inextensible.evaluate(x, S)[1],
                                                inextensible.stiffness, model.dof))
    gaps = []
    for factor in (10.0, 1000.0):     # EA 10 and 1,000 times the rods'
        stiffer = RobotModel(load_description(config_path('rdsr_two_module.yaml'), [
            f'robot.links.{name}.rods.youngs_modulus={1e10 * factor!r}'
            for name in ('module_1', 'module_2')]))
        springs = StaticsProblem(stiffer, Scene(gravity=[9.81, 0, 0], rod_compliance=True,
                                                rod_stiffness=False))
        y = StaticsSolver(springs).solve(S).require().x
        soft = smallest_eigenvalue(*compliant_tangent(springs.evaluate(y, S)[1],
                                                      springs.stiffness, model.dof))
        gaps.append(abs(soft - hard))
    assert gaps[1] < 0.05 * gaps[0] and gaps[1] < 1e-3 * abs(hard)


def test_the_inverse_reaches_a_target_with_four_rods(four_rods):
    """Inverse statics on dependent rods: the command it returns solves to the target."""
    inverse = InverseStatics(four_rods, gravity=(0, 0, -9.81))
    problem = StaticsProblem(four_rods, Scene(gravity=[0, 0, -9.81]))
    start = StaticsSolver(problem).solve(np.array([0.196, 0.199, 0.200, 0.199])).require()
    tip = TipKinematics(four_rods)
    target = tip.pose_and_jacobian(start.q)[0][:3, 3]
    answer = inverse.solve(target)
    assert answer.converged and answer.reachable, answer.reason
    solved = StaticsSolver(problem).solve(answer.lengths).require()
    assert np.linalg.norm(tip.pose_and_jacobian(solved.q)[0][:3, 3] - target) < 1e-6


def springs_truth(model, rods, force):
    """Return the robot as it is, its rods stretching: its sensor lengths and the solve."""
    problem = StaticsProblem(model, Scene(gravity=[9.81, 0, 0], tip_wrench=np.r_[force, 0, 0, 0],
                                          rod_compliance=True))
    result = StaticsSolver(problem).solve(rods).require()
    return sensor_lengths(model, result.q), result


@pytest.fixture(scope='module')
def medium():
    return RobotModel(LADDER[2].apply(load_description(config_path('rdsr_two_module.yaml'))))


def test_the_estimator_makes_the_rods_springs_where_their_stretch_matters(medium):
    """A 1.2 N load: inextensible rods miss it; auto decides springs and gives it back."""
    force = np.array([0.4, 1.1, -0.2])
    measured, _ = springs_truth(medium, S, force)
    # noise-free data: converged to 0.1 % of a std (~1e-4 N), not the default's 3 %
    options = EstimatorOptions(modulus_std=0.0, relative_tolerance=1e-3)
    kept = TipLoadEstimator(medium, [9.81, 0, 0], options=options, rod_compliance=False)
    biased = kept.estimate(S, measured)
    assert not kept.problem.rod_compliance and kept.rods.effect > 5e-4
    auto = TipLoadEstimator(medium, [9.81, 0, 0], options=options)
    estimate = auto.estimate(S, measured)
    assert auto.rods.springs and estimate.result.problem.rod_compliance
    assert np.allclose(estimate.wrench[:3], force, atol=1e-4)
    assert np.linalg.norm(biased.wrench[:3] - force) > 20 * np.linalg.norm(
        estimate.wrench[:3] - force)
    again = auto.estimate(S, measured, previous=estimate)       # warm, on the springs
    assert np.allclose(again.wrench[:3], force, atol=1e-4)


def test_the_inverse_makes_the_rods_springs_and_reaches_the_target_on_them(medium):
    force = np.array([0.0, 1.0, 0.5])
    _, truth = springs_truth(medium, S, force)
    target = TipKinematics(medium).pose_and_jacobian(truth.q)[0][:3, 3]
    inverse = InverseStatics(medium, [9.81, 0, 0])
    inverse.set_tip_wrench(np.r_[force, 0, 0, 0])
    answer = inverse.solve(target, reference=S)
    assert answer.reachable and inverse.rods.springs and answer.result.problem.rod_compliance
    springs = StaticsProblem(medium, Scene(gravity=[9.81, 0, 0], tip_wrench=np.r_[force, 0, 0, 0],
                                           rod_compliance=True))
    reached = StaticsSolver(springs).solve(answer.lengths).require()
    tip = TipKinematics(medium).pose_and_jacobian(reached.q)[0][:3, 3]
    assert np.linalg.norm(tip - target) < 1e-6
    later = inverse.solve(target + [0.0, 0.002, 0.0], reference=answer.lengths)
    assert later.reachable and later.result.problem.rod_compliance      # for good
