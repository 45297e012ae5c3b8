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

"""Inverse statics: round trips through independent forward solves, limits, optimality."""

import dataclasses
import functools

import numpy as np
import pytest

from rdsr_model.gvs.checks import rod_buckling_loads, stability
from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs
from rdsr_model.gvs.description import load_description
from rdsr_model.inverse import statics
from rdsr_model.inverse.statics import InverseOptions, TipKinematics, rotation_vector
from rdsr_model.gvs.kinematics import compiled_kernels
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.sampling import ShapeSampler
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.gvs.strain_presets import FULL, PAPER
from rdsr_model.maths.rotations import matrix_to_quaternion
from support import CONFIG, central_difference

# The rods inextensible, as the truths here are (their springs have tests of their own).
InverseStatics = functools.partial(statics.InverseStatics, rod_compliance=False)

GRAVITIES = ([0.0, 0.0, -9.81], [9.81, 0.0, 0.0])     # lateral, hanging
MAX_TIP_FORCE = 0.3 * 9.81                             # 300 gf
ROUND_TRIP = 1e-5                                      # m: the 0.01 mm


@pytest.fixture(scope='module')
def paper():
    return RobotModel(PAPER.apply(load_description(CONFIG / 'rdsr_two_module.yaml')))


def forward_tip(model, gravity, wrench, lengths):
    """Solve the statics cold on a problem of its own; return the tip pose and the result."""
    scene = Scene(gravity=gravity, tip_wrench=wrench)
    result = StaticsSolver(StaticsProblem(model, scene)).solve(lengths)
    assert result.converged, result.reason
    return ShapeSampler(model, 2).poses(result.q)[1], result


def random_wrench(rng):
    force = rng.normal(size=3)
    force *= rng.uniform(0.0, MAX_TIP_FORCE) / np.linalg.norm(force)
    return np.concatenate([force, np.zeros(3)])


def witness(model, rng, gravity, wrench, inverse):
    """Return a command within the inverse's limits, its tip pose: the target is reachable."""
    while True:
        lengths = arc_rod_lengths(model, random_arcs(model, rng))
        if np.any(lengths < inverse.low) or np.any(lengths > inverse.high):
            continue
        pose, result = forward_tip(model, gravity, wrench, lengths)
        forces = result.rod_forces[inverse.problem.active_index]
        if (np.all(forces <= inverse.pull) and np.all(-forces <= inverse.push)
                and stability(result.problem, result.x, lengths).stable):   # the robot holds it
            return lengths, pose


def assert_within_limits(inverse, lengths, forces):
    assert np.all(lengths >= inverse.low) and np.all(lengths <= inverse.high)
    assert np.all(forces <= inverse.pull + 1e-5) and np.all(-forces <= inverse.push + 1e-5)


def test_tip_jacobian_matches_finite_differences(paper):
    rng = np.random.default_rng(11)
    tip = TipKinematics(paper)
    q = 0.3 * rng.normal(size=paper.dof)
    pose, jacobian = tip.pose_and_jacobian(q)
    position = central_difference(lambda v: tip.pose_and_jacobian(v)[0][:3, 3], q, 1e-6)

    def turn(v):        # rotation from the pose at q, in base axes
        return rotation_vector(tip.pose_and_jacobian(v)[0][:3, :3] @ pose[:3, :3].T)

    rotation = central_difference(turn, q, 1e-6)
    assert np.max(np.abs(jacobian[3:] - position)) < 1e-7
    assert np.max(np.abs(jacobian[:3] - rotation)) < 1e-6
    assert np.max(np.abs(jacobian)) > 0.1       # not vacuous
    with compiled_kernels(False):               # the numpy recursion gives the same
        plain = tip.pose_and_jacobian(q)
    np.testing.assert_allclose(plain[0], pose, atol=1e-12)
    np.testing.assert_allclose(plain[1], jacobian, atol=1e-10)


@pytest.mark.parametrize('gravity', GRAVITIES)
def test_forward_of_inverse_reaches_random_targets(paper, gravity):
    """100 reachable targets per gravity under 0-300 gf: cold and warm starts alternate."""
    rng = np.random.default_rng(7 if gravity[0] else 8)
    inverse = InverseStatics(paper, gravity)
    rest = inverse.problem.rest_lengths
    errors, iterations = [], []
    for k in range(100):
        wrench = random_wrench(rng)
        inverse.set_tip_wrench(wrench)
        made, pose = witness(paper, rng, gravity, wrench, inverse)
        answer = inverse.solve(pose[:3, 3], start=rest if k % 2 == 0 else None)
        assert answer.converged and answer.reachable, answer.reason
        assert answer.position_error <= inverse.options.tip_tolerance
        assert_within_limits(inverse, answer.lengths, answer.rod_forces)
        reached, result = forward_tip(paper, gravity, wrench, answer.lengths)
        errors.append(np.linalg.norm(reached[:3, 3] - pose[:3, 3]))
        np.testing.assert_allclose(result.rod_forces[inverse.problem.active_index],
                                   answer.rod_forces, atol=1e-6)
        iterations.append(answer.iterations)
    assert max(errors) <= ROUND_TRIP
    assert np.median(iterations) < 40


def test_orientation_targets(paper):
    """
    Full orientation (six constraints, six rods) and the tip direction alone.

    Optimality to the tip tolerance: solved to a step tolerance of 1e-6 m, whose stationary
    objective is the least to 1e-9 of itself (the default, 1e-5 m, to about 1e-7).
    """
    rng = np.random.default_rng(5)
    gravity = GRAVITIES[0]
    for mode in ('full', 'direction'):
        inverse = InverseStatics(paper, gravity, options=InverseOptions(orientation=mode,
                                                                        step_tolerance=1e-6))
        for _ in range(3):
            wrench = random_wrench(rng)
            inverse.set_tip_wrench(wrench)
            made, pose = witness(paper, rng, gravity, wrench, inverse)
            quaternion = matrix_to_quaternion(pose[:3, :3])
            answer = inverse.solve(pose[:3, 3], quaternion, reference=inverse.problem.rest_lengths,
                                   start=inverse.problem.rest_lengths)
            assert answer.reachable, answer.reason
            reached, _ = forward_tip(paper, gravity, wrench, answer.lengths)
            assert np.linalg.norm(reached[:3, 3] - pose[:3, 3]) <= ROUND_TRIP
            if mode == 'full':
                turn = np.linalg.norm(rotation_vector(reached[:3, :3] @ pose[:3, :3].T))
                assert turn <= 1e-5
            else:
                assert reached[:3, 0] @ pose[:3, 0] >= np.cos(1e-5)
            # The command that made the pose reaches it too: it costs no less.
            _, result = forward_tip(paper, gravity, wrench, made)
            forces = result.rod_forces[inverse.problem.active_index]
            opts, reference = inverse.options, inverse.problem.rest_lengths
            cost = (np.sum(((made - reference) / opts.length_scale) ** 2)
                    + opts.force_weight * np.sum((forces / opts.force_scale) ** 2))
            assert answer.objective <= cost * (1.0 + 1e-9)     # equal, to the tip tolerance


def test_full_strain_preset_round_trip():
    full = RobotModel(FULL.apply(load_description(CONFIG / 'rdsr_two_module.yaml')))
    rng = np.random.default_rng(3)
    gravity = GRAVITIES[1]
    inverse = InverseStatics(full, gravity)
    for _ in range(2):
        wrench = random_wrench(rng)
        inverse.set_tip_wrench(wrench)
        _, pose = witness(full, rng, gravity, wrench, inverse)
        answer = inverse.solve(pose[:3, 3])
        assert answer.reachable, answer.reason
        reached, _ = forward_tip(full, gravity, wrench, answer.lengths)
        assert np.linalg.norm(reached[:3, 3] - pose[:3, 3]) <= ROUND_TRIP


def test_an_unstable_answer_is_none(paper, monkeypatch):
    """The robot rests only where the equilibrium is stable: otherwise no command, said so."""
    from rdsr_model.inverse import statics as inverse_statics
    from rdsr_model.gvs.checks import Stability

    rng = np.random.default_rng(8)
    gravity, wrench = GRAVITIES[1], random_wrench(rng)
    inverse = InverseStatics(paper, gravity)
    inverse.set_tip_wrench(wrench)
    _, pose = witness(paper, rng, gravity, wrench, inverse)
    answer = inverse.solve(pose[:3, 3])
    assert answer.reachable and answer.stable and answer.min_stiffness_eigenvalue > 0.0
    monkeypatch.setattr(inverse_statics, 'stability', lambda *args: Stability(False, -0.25))
    inverse = InverseStatics(paper, gravity)
    inverse.set_tip_wrench(wrench)
    unstable = inverse.solve(pose[:3, 3])
    assert not unstable.reachable and not unstable.converged and unstable.lengths is None
    assert unstable.reason.startswith('the equilibrium that reaches the target is unstable '
                                      '(smallest scaled stiffness eigenvalue -0.25)')


def random_feasible_distances(model, inverse, gravity, target, rng, count):
    """Return the tip distances to ``target`` of random commands within the limits."""
    out = []
    while len(out) < count:
        lengths = rng.uniform(inverse.low, inverse.high)
        pose, result = forward_tip(model, gravity, None, lengths)
        forces = result.rod_forces[inverse.problem.active_index]
        if np.all(forces <= inverse.pull) and np.all(-forces <= inverse.push):
            out.append(np.linalg.norm(pose[:3, 3] - target))
    return np.array(out)


def check_nearest(model, inverse, gravity, target, answer):
    """Check the nearest point: its own command reaches it within the limits; none beats it."""
    assert answer.converged and not answer.reachable and answer.lengths is None
    assert 'nearest reachable tip' in answer.reason
    assert answer.distance > 1e-3
    assert_within_limits(inverse, answer.nearest_lengths, answer.rod_forces)
    pose, _ = forward_tip(model, gravity, None, answer.nearest_lengths)
    assert np.linalg.norm(pose[:3, 3] - answer.nearest) <= ROUND_TRIP
    assert abs(np.linalg.norm(answer.nearest - target) - answer.distance) < 1e-12
    # A stationary point of the distance: the reached tip, asked for, is reachable.
    again = inverse.solve(answer.nearest)
    assert again.reachable, again.reason
    rng = np.random.default_rng(2)
    others = random_feasible_distances(model, inverse, gravity, target, rng, 30)
    assert others.min() >= answer.distance - 1e-9


def test_far_target_is_unreachable_with_the_nearest_point(paper):
    gravity = GRAVITIES[0]
    inverse = InverseStatics(paper, gravity)
    target = np.array([1.0, 0.0, 0.0])
    answer = inverse.solve(target)
    check_nearest(paper, inverse, gravity, target, answer)
    assert any('max length' in limit for limit in answer.active_limits)


def test_target_outside_tight_limits_is_unreachable(paper):
    """Reachable with the default limits, not within 2 mm of the rest lengths."""
    gravity = GRAVITIES[0]
    rng = np.random.default_rng(4)
    wide = InverseStatics(paper, gravity)
    rest = wide.problem.rest_lengths
    made, pose = witness(paper, rng, gravity, None, wide)
    assert np.max(np.abs(made - rest)) > 0.004
    assert wide.solve(pose[:3, 3]).reachable
    tight = InverseStatics(paper, gravity, options=InverseOptions(
        length_bounds=(tuple(rest - 0.002), tuple(rest + 0.002))))
    answer = tight.solve(pose[:3, 3])
    check_nearest(paper, tight, gravity, pose[:3, 3], answer)
    assert answer.active_limits


def test_force_limit_holds(paper):
    """With 1 N per rod the robot cannot hold a bend against gravity: it sags, within 1 N."""
    gravity = GRAVITIES[0]
    rng = np.random.default_rng(4)
    weak = InverseStatics(paper, gravity, options=InverseOptions(max_rod_force=1.0))
    _, pose = witness(paper, rng, gravity, None, InverseStatics(paper, gravity))
    answer = weak.solve(pose[:3, 3])
    assert answer.converged and not answer.reachable, answer.reason
    assert_within_limits(weak, answer.nearest_lengths, answer.rod_forces)
    assert any('max force' in limit for limit in answer.active_limits)
    _, result = forward_tip(paper, gravity, None, answer.nearest_lengths)
    assert np.max(np.abs(result.rod_forces)) <= 1.0 + 1e-5


def test_answer_minimises_the_objective_along_the_tip_constraint(paper):
    """
    First-order optimality by finite differences of forward solves, and perturbations.

    The objective's gradient is orthogonal to the constraint's null space (dp/dl N = 0),
    and commands moved along it and pulled back onto the target cost more.
    """
    gravity = GRAVITIES[0]
    rng = np.random.default_rng(9)
    inverse = InverseStatics(paper, gravity)
    wrench = random_wrench(rng)
    inverse.set_tip_wrench(wrench)
    _, pose = witness(paper, rng, gravity, wrench, inverse)
    target = pose[:3, 3]
    reference = inverse.problem.rest_lengths + 0.001
    answer = inverse.solve(target, reference=reference)
    assert answer.reachable and not answer.active_limits
    opts, index = inverse.options, inverse.problem.active_index

    def tip_and_forces(lengths):
        reached, result = forward_tip(paper, gravity, wrench, lengths)
        return reached[:3, 3], result.rod_forces[index]

    def objective(lengths):
        forces = tip_and_forces(lengths)[1]
        return (np.sum(((lengths - reference) / opts.length_scale) ** 2)
                + opts.force_weight * np.sum((forces / opts.force_scale) ** 2))

    lengths = answer.lengths
    assert objective(lengths) == pytest.approx(answer.objective, rel=1e-9)
    a = central_difference(lambda v: tip_and_forces(v)[0], lengths, 1e-6)
    grad = central_difference(lambda v: np.array([objective(v)]), lengths, 1e-6)[0]
    null = np.linalg.svd(a)[2][3:].T
    assert np.linalg.norm(null.T @ grad) < 1e-4 * np.linalg.norm(grad)
    for direction in null.T:
        for h in (-2e-4, 2e-4):
            moved = lengths + h * direction
            for _ in range(3):      # back onto the target by Gauss-Newton, minimum norm
                moved = moved + np.linalg.lstsq(a, target - tip_and_forces(moved)[0],
                                                rcond=None)[0]
            assert np.linalg.norm(tip_and_forces(moved)[0] - target) < 1e-9
            assert objective(moved) > objective(lengths)


def test_warm_start_follows_a_moving_target(paper):
    gravity = GRAVITIES[1]
    inverse = InverseStatics(paper, gravity)
    rng = np.random.default_rng(6)
    _, pose = witness(paper, rng, gravity, None, inverse)
    first = inverse.solve(pose[:3, 3])
    assert first.reachable
    lengths = first.lengths
    for step in range(1, 11):
        answer = inverse.solve(pose[:3, 3] + [0.0, 1e-3 * step, 0.0], reference=lengths)
        assert answer.reachable, answer.reason
        assert answer.iterations <= 5
        lengths = answer.lengths


def test_a_kept_factorisation_is_of_a_jacobian_near_its_state(paper):
    """
    Short steps keep their factorisation (``SHORT_STEP``): its J stays near the state's own.

    Along a warm walk, at every answer, J^-1 J' (J the kept one, J' evaluated at the answer)
    is within 10 % of the identity, and J is of rods within ``SHORT_STEP`` (and the last,
    stationary step) of the answer's; some answers keep a J from a step before.
    """
    gravity = GRAVITIES[1]
    inverse = InverseStatics(paper, gravity)
    rng = np.random.default_rng(6)
    _, pose = witness(paper, rng, gravity, None, inverse)
    lengths = inverse.solve(pose[:3, 3]).lengths
    kept = 0
    for step in range(1, 21):
        answer = inverse.solve(pose[:3, 3] + [0.0, 1e-3 * step, 0.0], reference=lengths)
        assert answer.reachable, answer.reason
        state = inverse._answer[1]
        apart = np.max(np.abs(state.factored_at - answer.lengths))
        assert apart <= statics.SHORT_STEP + inverse.options.step_tolerance
        kept += apart > 0.0
        fresh = inverse.problem.evaluate(answer.result.x, answer.lengths)[1]
        change = np.linalg.solve(state.factor.jacobian, fresh) - np.eye(fresh.shape[0])
        assert np.linalg.norm(change, 2) <= 0.1
        lengths = answer.lengths
    assert kept > 0


def test_a_paused_solve_resumes_to_the_answer_it_would_have_given(paper):
    """Past its deadline a solve pauses after each step; resumed, it ends where one solve does."""
    gravity = GRAVITIES[1]
    rng = np.random.default_rng(8)
    whole, paused = InverseStatics(paper, gravity), InverseStatics(paper, gravity)
    _, pose = witness(paper, rng, gravity, None, whole)
    answer = whole.solve(pose[:3, 3])
    assert answer.reachable and answer.iterations >= 3
    for call in range(1, answer.iterations + 2):
        step = paused.solve(pose[:3, 3], deadline=0.0)      # one step a call
        if not step.paused:
            break
        assert not step.converged and 'paused' in step.reason and step.iterations == call
        assert np.isfinite(step.tip_position).all()
    assert step.reachable and step.iterations == answer.iterations
    assert np.array_equal(step.lengths, answer.lengths)


def test_a_paused_solve_resumes_under_a_new_load_and_for_a_moved_target(paper):
    gravity = GRAVITIES[1]
    rng = np.random.default_rng(9)
    inverse = InverseStatics(paper, gravity)
    _, pose = witness(paper, rng, gravity, None, inverse)
    first = inverse.solve(pose[:3, 3], deadline=0.0)
    assert first.paused and first.iterations == 1
    inverse.set_tip_wrench([0.0, 0.2, 0.1, 0.0, 0.0, 0.0])    # the load moved meanwhile
    moved = pose[:3, 3] + [0.0, 2e-3, 0.0]                     # and the target, 2 mm
    second = inverse.solve(moved, deadline=0.0)
    assert second.paused and second.iterations == 1            # counted from the move
    answer = inverse.solve(moved)
    assert answer.reachable, answer.reason
    tip, _ = forward_tip(paper, gravity, [0.0, 0.2, 0.1, 0.0, 0.0, 0.0], answer.lengths)
    assert np.linalg.norm(tip[:3, 3] - moved) < ROUND_TRIP
    # a start given drops a paused solve
    inverse.solve(pose[:3, 3], deadline=0.0)
    fresh = inverse.solve(pose[:3, 3], start=answer.lengths, deadline=0.0)
    assert fresh.iterations == 1


def test_bad_options_and_targets_name_the_field(paper):
    with pytest.raises(ValueError, match='max_rod_force'):
        InverseOptions(max_rod_force=0.0)
    with pytest.raises(ValueError, match='min_length_ratio'):
        InverseOptions(min_length_ratio=1.5)
    with pytest.raises(ValueError, match='orientation'):
        InverseOptions(orientation='roll')
    with pytest.raises(ValueError, match='length_bounds'):
        InverseOptions(length_bounds=((0.2,), (0.1,)))
    inverse = InverseStatics(paper)
    with pytest.raises(ValueError, match='tip'):
        inverse.solve([0.3, np.nan, 0.0])
    with pytest.raises(ValueError, match='orientation'):
        inverse.solve([0.3, 0.0, 0.0], [0.0, 0.0, 0.0, 2.0])
    with pytest.raises(ValueError, match='rod_lengths'):
        inverse.solve([0.3, 0.0, 0.0], reference=[0.16] * 5)


def test_the_warm_up_reaches_a_pose_near_rest_and_leaves_the_inverse_as_it_was(
        paper, monkeypatch):
    """The warm-up reaches its pose near rest on an inverse of its own; without one, None."""
    inverse = InverseStatics(paper, GRAVITIES[1])
    version = inverse.problem.load_version
    warm = inverse.warm_up()
    assert warm.converged and warm.reachable
    assert warm.position_error <= inverse.options.tip_tolerance
    assert inverse.last is None and inverse.problem.load_version == version
    failed = dataclasses.replace(StaticsSolver(inverse.problem).solve(
        inverse.problem.rest_lengths), converged=False, x=None)
    monkeypatch.setattr(StaticsSolver, 'solve', lambda *args, **kwargs: failed)
    assert inverse.warm_up() is None


def test_a_push_is_limited_by_the_rod_buckling_load(paper):
    """
    The default push limit is the buckling load in the channel, below max_rod_force.

    On rods of 0.3 mm radius (buckling at 5.3 N), a target that one command reaches pushing
    a rod beyond that is reached by another within the limits, or reported out of reach or
    beyond a limit; never answered with a buckled rod.
    """
    inverse = InverseStatics(paper, GRAVITIES[0])
    buckling = rod_buckling_loads(paper)[inverse.problem.active]
    assert np.array_equal(inverse.push, np.minimum(buckling, inverse.options.max_rod_force))
    assert np.all(inverse.push < inverse.options.max_rod_force)        # 24.8 N against 30
    thin = RobotModel(PAPER.apply(load_description(CONFIG / 'rdsr_two_module.yaml', [
        f'robot.links.{name}.rods.radius=0.0003' for name in ('module_1', 'module_2')])))
    inverse = InverseStatics(thin, GRAVITIES[0])
    rng, checked = np.random.default_rng(3), 0
    while checked < 3:
        lengths = arc_rod_lengths(thin, random_arcs(thin, rng))
        if np.any(lengths < inverse.low) or np.any(lengths > inverse.high):
            continue
        pose, result = forward_tip(thin, GRAVITIES[0], None, lengths)
        if not np.any(-result.rod_forces[inverse.problem.active_index] > inverse.push):
            continue
        answer = inverse.solve(pose[:3, 3], reference=lengths, start=lengths)
        if answer.reachable:
            assert np.all(-answer.rod_forces <= inverse.push + 1e-5), answer.rod_forces
        else:
            assert 'limit' in answer.reason or 'nearest reachable tip' in answer.reason
        checked += 1


def test_a_step_program_not_positive_definite_to_rounding_takes_no_step():
    """A phase-1 Hessian that rounding leaves indefinite: no step, and no exception."""
    rows = np.array([[1e4, 1e4, 0.0], [0.0, 1e4, 1e4]])
    singular = rows.T @ rows + 1e-20 * np.eye(3)      # rank 2 plus nothing rounding keeps
    singular[2, 2] -= 1e-3
    assert statics._lsi(singular, np.ones(3), np.eye(3), np.ones(3)) is None


def test_the_unconstrained_step_is_the_general_programs():
    """Where no bound binds, the KKT step and its multipliers are the QR/LDP program's."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        n, k = 6, int(rng.integers(1, 7))
        root = rng.normal(size=(n, n))
        hessian = root @ root.T + n * np.eye(n)
        gradient, a, e = rng.normal(size=n), rng.normal(size=(k, n)), rng.normal(size=k)
        inequality, bound = np.vstack([np.eye(n), -np.eye(n)]), np.full(2 * n, 1e3)
        fast = statics._inside_qp(hessian, gradient, a, e, inequality, bound)
        z = statics._equality_qp(hessian, gradient, a, e, inequality, bound)
        assert fast is not None and np.allclose(fast[0], z, atol=1e-10)
        multipliers = np.linalg.lstsq(a.T, -(hessian @ z + gradient), rcond=None)[0]
        assert np.allclose(fast[1], multipliers, atol=1e-8)
    # A bound that binds, an indefinite H or more constraints than unknowns: the general one.
    assert statics._inside_qp(hessian, gradient, a, e, inequality, np.full(2 * n, 1e-6)) is None
    assert statics._inside_qp(-hessian, gradient, a, e, inequality, bound) is None
    assert statics._inside_qp(hessian, gradient, rng.normal(size=(7, n)), np.ones(7),
                              inequality, bound) is None
