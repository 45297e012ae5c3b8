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

"""Residual and Jacobian of the statics: finite differences, effects, sanity figures."""

import zlib

import numpy as np
import pytest

from support import CONFIG, central_difference
from rdsr_model.gvs import kinematics
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.scene import PointWrench, Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem

SCENES = {
    'unloaded': Scene(),
    'gravity': Scene(gravity=[0.3, 2.0, -9.81]),
    'tip_dead': Scene(tip_wrench=[0.5, -1.0, 2.0, 0.05, 0.02, -0.03]),
    'tip_follower': Scene(tip_wrench=[0.5, -1.0, 2.0, 0.05, 0.02, -0.03], tip_frame='tip'),
    'all': Scene(
        gravity=[1.0, 2.0, -9.81],
        tip_wrench=[1, 2, 3, 0.1, 0, 0],
        point_wrenches=(
            PointWrench('module_1', 0.07, [0.3, 0.1, -0.2, 0.01, 0.02, 0.0]),
            PointWrench('connector', 0.004, [0.3, 0.1, -0.2, 0.01, 0.02, 0.0], 'tip'),
        ),
    ),
    'free_rods': Scene(gravity=[0.0, 0.0, -9.81], rod_actuation=False),
    'no_rod_stiffness': Scene(tip_wrench=[0, 0, -1.0, 0, 0, 0], rod_stiffness=False),
}


def random_state(problem, rng, scale=0.3):
    x = rng.normal(size=problem.size) * scale
    x[problem.dof:] = rng.normal(size=problem.size - problem.dof)
    return x


@pytest.fixture(params=['default', 'numpy'])
def load_kernel(request):
    """Run with the default load kernel (compiled if numba is present) and the numpy one."""
    with kinematics.compiled_kernels(kinematics.using_compiled() and request.param == 'default'):
        yield request.param


@pytest.mark.parametrize('name', sorted(SCENES))
def test_jacobian_matches_central_differences(two_module, name, load_kernel):
    problem = StaticsProblem(two_module, SCENES[name])
    rng = np.random.default_rng(zlib.crc32(name.encode()))     # the same states every run
    lengths = problem.rest_lengths
    for _ in range(3):
        x = random_state(problem, rng)
        _, jac = problem.evaluate(x, lengths)
        fd = central_difference(lambda y: problem.residual(y, lengths), x)
        assert np.allclose(jac, fd, atol=1e-7 * max(1.0, np.abs(jac).max()), rtol=0)


@pytest.mark.parametrize('zanna_order', [2, 4])
def test_jacobian_with_all_six_strains(zanna_order):
    strains = '{torsion: 2, bend_y: 3, bend_z: 3, stretch: 1, shear_y: 1, shear_z: 1}'
    overrides = [f'robot.links.{m}.strains={strains}' for m in ('module_1', 'module_2')]
    overrides += [
        f'robot.links.{m}.discretization.zanna_order={zanna_order}'
        for m in ('module_1', 'module_2')
    ]
    model = RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml', overrides))
    problem = StaticsProblem(model, SCENES['all'])
    x = random_state(problem, np.random.default_rng(7), 0.2)
    lengths = problem.rest_lengths
    _, jac = problem.evaluate(x, lengths)
    fd = central_difference(lambda y: problem.residual(y, lengths), x)
    assert np.allclose(jac, fd, atol=1e-7 * np.abs(jac).max(), rtol=0)


def test_conservative_loads_give_a_symmetric_jacobian(two_module):
    problem = StaticsProblem(
        two_module, Scene(gravity=[0, 1.0, -9.81], tip_wrench=[0.2, 0.3, -1.0, 0, 0, 0])
    )
    _, jac = problem.evaluate(
        random_state(problem, np.random.default_rng(3)), problem.rest_lengths
    )
    assert np.allclose(jac, jac.T, atol=1e-12 * np.abs(jac).max())


def test_no_loads_means_no_kinematics(two_module, monkeypatch):
    problem = StaticsProblem(two_module, Scene(tip_wrench=[0, 0, 0, 0, 0, 0]))
    assert problem.tree is None

    def forbidden(*args, **kwargs):
        raise AssertionError('kinematics evaluated in a scene without loads')

    monkeypatch.setattr('rdsr_model.gvs.statics.generalized_load', forbidden)
    result = StaticsSolver(problem).solve([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
    assert result.converged


def test_gravity_only_where_the_scene_has_it(two_module):
    tip = StaticsProblem(two_module, Scene(tip_wrench=[0, 0, -1.0, 0, 0, 0]))
    both = StaticsProblem(
        two_module, Scene(gravity=[0, 0, -9.81], tip_wrench=[0, 0, -1.0, 0, 0, 0])
    )
    assert tip.tree.size < both.tree.size
    assert np.count_nonzero(np.abs(tip.dead).sum(1)) == 1


def test_screw_stiffness_sanity_figures(one_module):
    sigma = one_module.screw_stiffness(0)
    assert sigma[1, 1] == pytest.approx(1.8899e-2, rel=1e-4)
    assert sigma[3, 3] == pytest.approx(98.4, rel=1e-3)


def test_equal_shortening_of_one_module_gives_pure_shortening():
    model = RobotModel(
        load_description(
            CONFIG / 'rdsr_one_module.yaml', ['robot.links.module_1.rods.actuated=true']
        )
    )
    problem = StaticsProblem(model, Scene())
    result = StaticsSolver(problem).solve(problem.rest_lengths - 0.005)
    q = result.require().q
    names = model.coordinate_names()
    assert 0.160 * (1 + q[names.index('module_1.stretch_0')]) == pytest.approx(0.155, abs=1e-12)
    assert np.max(np.abs([v for n, v in zip(names, q) if 'bend' in n])) < 1e-12
    ea = model.screw_stiffness(0)[3, 3]
    assert np.allclose(result.rod_forces, ea * 0.005 / (3 * 0.160), rtol=1e-9)
    assert result.rod_forces == pytest.approx([1.025] * 3, abs=1e-3)


def test_shortening_module_1_rods_stretches_module_2(two_module):
    """
    Check the forces when only module 1's rods shorten.

    Rods 4-6 keep 0.330 m, so module 2 lengthens as much as module 1 shortens;
    axial balance of each cross-section then fixes every force.
    """
    problem = StaticsProblem(two_module, Scene())
    result = StaticsSolver(problem).solve(problem.rest_lengths - 0.005 * np.r_[1, 1, 1, 0, 0, 0])
    q = result.require().q
    names = two_module.coordinate_names()
    assert q[names.index('module_1.stretch_0')] == pytest.approx(-0.005 / 0.160, abs=1e-12)
    assert q[names.index('module_2.stretch_0')] == pytest.approx(0.005 / 0.160, abs=1e-12)
    assert np.max(np.abs([v for n, v in zip(names, q) if 'bend' in n])) < 1e-12
    ea = two_module.screw_stiffness(0)[3, 3]
    per_rod = ea * 0.005 / (3 * 0.160)
    assert np.allclose(result.rod_forces, [2 * per_rod] * 3 + [-per_rod] * 3, rtol=1e-9)


def test_rest_lengths_without_load_are_straight_with_zero_forces(two_module):
    problem = StaticsProblem(two_module, Scene())
    result = StaticsSolver(problem).solve(problem.rest_lengths)
    assert result.iterations == 0
    assert np.array_equal(result.q, np.zeros(two_module.dof))
    assert np.array_equal(result.rod_forces, np.zeros(6))


def test_unloaded_strain_is_constant_per_module(two_module):
    """
    Check that the unloaded strain is constant per module.

    Order 0 must reproduce the full basis, and the length equations are then solved
    algebraically.
    """
    overrides = [
        f'robot.links.{m}.strains={{stretch: 0, bend_y: 0, bend_z: 0}}'
        for m in ('module_1', 'module_2')
    ]
    low = RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml', overrides))
    command = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
    full = StaticsSolver(StaticsProblem(two_module, Scene())).solve(command).require()
    order0 = StaticsSolver(StaticsProblem(low, Scene())).solve(command).require()
    names = two_module.coordinate_names()
    higher = [v for n, v in zip(names, full.q) if not n.endswith('_0')]
    assert np.max(np.abs(higher)) < 1e-12
    low_names = low.coordinate_names()
    for name, value in zip(low_names, order0.q):
        assert full.q[names.index(name)] == pytest.approx(value, abs=1e-12)
    # Algebraic check: with this strain set, l(q) is affine in q, so l = l0 + A q.
    a = low.rod_paths.lengths_and_jacobian(np.zeros(low.dof))[1]
    q_alg = np.linalg.solve(a, command - low.rod_paths.rest)
    assert np.allclose(order0.q, q_alg, atol=1e-12)


def test_set_tip_wrench_matches_a_new_problem(two_module):
    scene = Scene(gravity=[9.81, 0, 0], tip_wrench=[1.0, 0, 0, 0, 0, 0])
    problem = StaticsProblem(two_module, scene)
    solver = StaticsSolver(problem)
    first = solver.solve([0.150, 0.160, 0.180, 0.310, 0.310, 0.340]).require()
    problem.set_tip_wrench([0.5, 0.3, -1.0, 0.0, 0.02, 0.0])
    changed = solver.solve(first.lengths, first).require()
    fresh = StaticsProblem(
        two_module, scene.with_changes(tip_wrench=[0.5, 0.3, -1.0, 0.0, 0.02, 0.0])
    )
    assert np.array_equal(fresh.dead, problem.dead)
    assert np.array_equal(fresh.follower, problem.follower)
    assert np.allclose(StaticsSolver(fresh).solve(first.lengths).require().x, changed.x, atol=1e-9)
    with pytest.raises(ValueError, match='without a tip load'):
        StaticsProblem(two_module, Scene()).set_tip_wrench(np.zeros(6))


@pytest.mark.parametrize('frame', ['base', 'tip'])
def test_set_tip_wrench_sets_rather_than_accumulates(two_module, frame):
    """Huge, opposite and rejected wrenches leave no trace in the load rows."""
    sane = [1.96, 0.0, 0.0, 0.0, 0.0, 0.0]
    scene = Scene(gravity=[9.81, 0, 0], tip_wrench=sane, tip_frame=frame)
    problem = StaticsProblem(two_module, scene)
    huge = [[1e20, 0, 0, 0, 0, 0], [1e308, 0, 0, 0, 0, 1e308], [-1e308, 0, 0, 0, 0, -1e308]]
    for wrench in huge:
        problem.set_tip_wrench(wrench)
    with pytest.raises(ValueError, match='tip_wrench: expected 6 finite numbers'):
        problem.set_tip_wrench([np.nan, 0, 0, 0, 0, 0])
    assert np.array_equal(problem.scene.tip_wrench, [-1e308, 0, 0, 0, 0, -1e308])
    problem.set_tip_wrench(sane)
    fresh = StaticsProblem(two_module, scene)
    assert np.array_equal(problem.dead, fresh.dead)
    assert np.array_equal(problem.follower, fresh.follower)


@pytest.mark.parametrize('rung', [0, 3])
@pytest.mark.parametrize('rod_stiffness', [True, False])
def test_a_modulus_scale_is_a_model_built_with_that_modulus(rung, rod_stiffness):
    """K scaled in place: the compiled kernels' K too, the answer that of the scaled model."""
    from rdsr_model.gvs.strain_presets import LADDER
    nominal = load_description(CONFIG / 'rdsr_two_module.yaml')
    scale = np.array([0.85, 1.2])
    scaled = load_description(CONFIG / 'rdsr_two_module.yaml', [
        f'robot.links.{link.name}.body.youngs_modulus={float(link.body.youngs_modulus * s)!r}'
        for link, s in zip(nominal.soft_links, scale)])
    scene = Scene(gravity=[9.81, 0, 0], tip_wrench=[0.3, 0.5, -0.4, 0, 0, 0],
                  rod_stiffness=rod_stiffness)
    problem = StaticsProblem(RobotModel(LADDER[rung].apply(nominal)), scene)
    reference = StaticsProblem(RobotModel(LADDER[rung].apply(scaled)), scene)
    problem.set_modulus_scale(scale)
    assert np.allclose(problem.stiffness, reference.stiffness, rtol=1e-13,
                       atol=1e-13 * np.max(np.abs(reference.stiffness)))
    rods = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
    ours, theirs = (StaticsSolver(p).solve(rods).require() for p in (problem, reference))
    assert np.allclose(ours.x, theirs.x, rtol=0, atol=1e-10 * np.max(np.abs(theirs.x)))
    assert not np.allclose(ours.x, StaticsSolver(StaticsProblem(
        RobotModel(LADDER[rung].apply(nominal)), scene)).solve(rods).require().x, atol=1e-4)


def test_the_modulus_rate_is_the_derivative_of_the_residual(two_module):
    problem = StaticsProblem(two_module, Scene(gravity=[9.81, 0, 0]))
    rods = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
    x = StaticsSolver(problem).solve(rods).require().x
    scale = np.array([0.9, 1.1])

    def residual(s):
        problem.set_modulus_scale(s)
        return problem.residual(x, rods)

    numeric = central_difference(residual, scale, 1e-6)
    problem.set_modulus_scale(scale)
    assert np.allclose(problem.modulus_rate(x), numeric, rtol=1e-7, atol=1e-9)
    assert not problem.modulus_rate(x)[problem.dof:].any()


def test_the_stiffness_change_is_that_of_k_between_two_modulus_scales(two_module):
    problem = StaticsProblem(two_module, Scene(gravity=[9.81, 0, 0]))
    before, after = np.array([0.9, 1.05]), np.array([1.2, 0.8])
    problem.set_modulus_scale(before)
    stiffness = problem.stiffness.copy()
    problem.set_modulus_scale(after)
    change = problem.stiffness_change(before)
    assert np.allclose(change, problem.stiffness - stiffness, rtol=0,
                       atol=1e-13 * np.max(np.abs(stiffness)))
    assert not np.any(problem.stiffness_change(after))


@pytest.mark.parametrize('scale', [[1.0], [1.0, 0.0], [1.0, np.inf], [np.nan, 1.0]])
def test_a_bad_modulus_scale_names_the_field(two_module, scale):
    problem = StaticsProblem(two_module, Scene())
    with pytest.raises(ValueError, match=r'modulus_scale: expected 2 values in \(0, inf\)'):
        problem.set_modulus_scale(scale)
    assert np.array_equal(problem.modulus_scale, [1.0, 1.0])


def test_a_contact_force_is_a_point_wrench_and_its_rate_the_derivative(two_module):
    """set_contact_force solves as the scene's point force would; its rate by differences."""
    rods = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
    force = np.array([0.2, -0.4, 0.3])
    scene = Scene(gravity=[9.81, 0, 0])
    problem = StaticsProblem(two_module, scene, contact=('module_2', 0.07))
    assert not problem.contact_force.any()
    problem.set_contact_force(force)
    assert np.array_equal(problem.contact_force, force)
    reference = StaticsProblem(two_module, scene.with_changes(
        point_wrenches=(PointWrench('module_2', 0.07, np.r_[force, 0, 0, 0]),)))
    ours, theirs = (StaticsSolver(p).solve(rods).require() for p in (problem, reference))
    assert np.allclose(ours.x, theirs.x, rtol=0, atol=1e-12)

    def residual(f):
        problem.set_contact_force(f)
        return problem.residual(ours.x, rods)

    numeric = central_difference(residual, force, 1e-4)
    assert np.allclose(problem.contact_force_rate(ours.x), numeric, rtol=1e-7, atol=1e-9)
    with pytest.raises(ValueError, match='without a contact'):
        StaticsProblem(two_module, scene).set_contact_force(force)
    with pytest.raises(ValueError, match=r'contact.position: 0.2 outside \[0, 0.16\] m'):
        StaticsProblem(two_module, scene, contact=('module_2', 0.2))
