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

"""Paths of solves: a snap-through on the load path, the hard case, a command step over a fold."""

import functools

import numpy as np
import pytest

from rdsr_model.gvs.checks import stability
from rdsr_model.gvs.configurations import arc_rod_lengths
from rdsr_model.gvs.description import load_description, with_discretization
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.sampling import ShapeSampler
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import _Path, LIMIT_POINT, Newton, SolverOptions, StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.gvs.strain_presets import FULL, LADDER
from rdsr_model.gvs.strain_selection import StrainSelector
from rdsr_model.maths.units import GRAM_FORCE
from support import bending_walk, CONFIG

EVERY_STRAIN = {'torsion': 3, 'bend_y': 5, 'bend_z': 5, 'stretch': 3, 'shear_y': 3, 'shear_z': 3}
C_COMMAND = np.array([160, 145, 160, 290, 290, 320]) / 1000
JUMP = 2e-3  # m: a tip move this large in one small load step is a jump to another branch
FINEST = 1e-4  # the sweeps' smallest load step: the folds are bracketed to it
FOLD_ERROR = 5e-4  # the solver's fold estimate (interpolated between arc steps)


@pytest.fixture(scope='module')
def every_strain():
    """Make the two-module robot with every strain, connector mass 0 (56 DOF)."""
    description = load_description(CONFIG / 'rdsr_two_module.yaml',
                                   ['robot.links.connector.mass=0'])
    return RobotModel(with_discretization(description, EVERY_STRAIN, 8, 4))


@pytest.fixture(scope='module')
def snap(every_strain):
    """
    Make a snap-through: module 1 bent 180 deg toward -45 deg, module 2 135 deg toward +45 deg.

    Gravity and a 1500 gf dead tip force, both along -y. The load path folds at about 0.306
    of the load (there the robot snaps) and back at about 0.288.
    """
    lengths = arc_rod_lengths(every_strain, [(0.160, np.pi, -np.pi / 4),
                                             (0.160, 0.75 * np.pi, np.pi / 4)])
    scene = Scene(gravity=[0, -9.80665, 0], tip_wrench=[0, -1500 * GRAM_FORCE, 0, 0, 0, 0])
    return StaticsProblem(every_strain, scene), lengths


@functools.lru_cache
def sampler(model):
    return ShapeSampler(model, 2)


def tip(problem, x):
    return sampler(problem.model).poses(x[:problem.dof])[1][:3, 3]


def trace(problem, x, at, rate, t, end, dt=0.01):
    """
    Follow a branch from x, solved at t, toward ``end``: a natural-parameter trace.

    ``at(t)`` is the command and the load scale at t, ``rate(x)`` dr/dt. Each step predicts
    along dx/dt = -J^-1 dr/dt and corrects by Newton; it is quartered where Newton fails or the
    tip lands over ``JUMP`` from the predicted one, and grows back to ``dt`` after a success.
    Return the last state (x, t): at ``end``, or within ``FINEST`` of the fold where the branch
    ends.
    """
    newton = Newton(problem, SolverOptions(max_iterations=12))
    direction, step = np.sign(end - t), dt
    while t != end:
        target = t + direction * min(step, abs(end - t))
        predicted = x + (target - t) * np.linalg.solve(problem.evaluate(x, *at(t))[1], -rate(x))
        run = newton.run(predicted, *at(target))
        if run.converged and np.linalg.norm(tip(problem, run.x) - tip(problem, predicted)) < JUMP:
            x, t, step = run.x, target, min(dt, 2 * step)
        elif step > FINEST:
            step /= 4
        else:
            break
    return x, t


def sweep(problem, lengths, x, s, end):
    """Trace the load scale from x, solved at s, toward ``end`` (``trace``)."""
    return trace(problem, x, lambda s: (lengths, s), problem.load_rate, s, end)


def trace_command(problem, x, start, end):
    """Trace the command from ``start`` (x solved there) toward ``end``, the loads held."""
    rate = np.zeros(problem.size)
    rate[problem.dof:] = start - end
    return trace(problem, x, lambda t: (start + t * (end - start), 1.0), lambda x: rate, 0.0,
                 1.0)


def relax(problem, lengths, x, s):
    """
    Return where x comes to rest at load scale s under overdamped motion, D dq/dt = -r_q.

    The rods hold their lengths; D = diag(K). Linearly implicit Euler steps, (J + D / dt) dx =
    -r, with dt growing by 10 % a step: Newton's method once dt is large.
    """
    damping = np.zeros(problem.size)
    damping[:problem.dof] = problem.row_scale[:problem.dof]
    dt, (r, jac) = 0.01, problem.evaluate(x, lengths, s)
    while problem.scaled_norm(r) > 1e-10:
        x = x + np.linalg.solve(jac + np.diag(damping / dt), -r)
        r, jac = problem.evaluate(x, lengths, s)
        dt *= 1.1
    return x


def test_a_snap_through_is_passed_reported_and_stable(snap):
    """
    The cold solve passes both folds and returns the state a quasi-static loading reaches.

    Reference, without arc length: natural-parameter traces of the load scale up from the
    unloaded state until the branch ends (the upper fold); the snap there, as overdamped motion
    at a load just past it; traces down the far branch until it ends (the lower fold), and up
    it to the full load.
    """
    problem, lengths = snap
    result = StaticsSolver(problem).solve(lengths).require()
    upper, lower = result.limit_points
    newton = Newton(problem, SolverOptions())
    unloaded = newton.run(np.zeros(problem.size), lengths, 0.0).x
    before, s_upper = sweep(problem, lengths, unloaded, 0.0, 1.0)
    assert s_upper == pytest.approx(0.3058, abs=1e-4)
    assert upper == pytest.approx(s_upper, abs=FOLD_ERROR)
    jumped = relax(problem, lengths, before, s_upper + FINEST)  # the snap
    assert np.linalg.norm(tip(problem, jumped) - tip(problem, before)) > 0.01
    _, s_lower = sweep(problem, lengths, jumped, s_upper + FINEST, 0.0)
    assert s_lower == pytest.approx(0.2877, abs=1e-4)
    assert lower == pytest.approx(s_lower, abs=FOLD_ERROR)
    full, s = sweep(problem, lengths, jumped, s_upper + FINEST, 1.0)
    assert s == 1.0
    assert np.linalg.norm(tip(problem, result.x) - tip(problem, full)) < 1e-9
    assert stability(problem, before, lengths, problem.evaluate(before, lengths, s_upper)[1]
                     ).min_eigenvalue < 1e-2, 'at the fold, the state loses its stiffness'
    assert stability(problem, result.x, lengths, result.jacobian).stable
    assert np.allclose(tip(problem, result.x), [0.00913, -0.23436, -0.04047], atol=1e-5)


def test_a_fold_the_steps_cannot_pass_is_reported(snap):
    """Without step halving, neither the load steps nor the arc steps get anywhere."""
    problem, lengths = snap
    result = StaticsSolver(problem, SolverOptions(continuation_depth=0)).solve(lengths)
    assert not result.converged and result.reason.startswith(LIMIT_POINT)
    assert result.x is None and result.limit_points == ()


def test_the_hard_case_keeps_its_answer(every_strain):
    """
    The equilibria issue's case (command C, gravity and 300 gf along -z) has no fold.

    The cold solve's answer is the one of before, and the arc-length path alone, followed
    from the unloaded state, reaches it too.
    """
    gravity = [0.0, 0.0, -9.80665]
    problem = StaticsProblem(every_strain, Scene(gravity=gravity,
                                                 tip_wrench=[0, 0, -300 * GRAM_FORCE, 0, 0, 0]))
    solver = StaticsSolver(problem)
    result = solver.solve(C_COMMAND).require()
    assert result.limit_points == ()
    assert np.allclose(tip(problem, result.x), [0.11996, -0.06584, -0.20921], atol=5e-5)
    assert stability(problem, result.x, C_COMMAND, result.jacobian).stable
    newton = Newton(problem, SolverOptions())
    unloaded = newton.run(np.zeros(problem.size), C_COMMAND, 0.0)
    arc, _ = solver._pass_limit_points(newton, unloaded, _Path(C_COMMAND, C_COMMAND, 0.0, 1.0),
                                       0.0, 0.05)
    assert arc.converged and arc.limit_points == ()
    assert np.linalg.norm(tip(problem, arc.x) - tip(problem, result.x)) < 1e-9


def test_a_hanging_case_keeps_the_branch_of_its_arc_length_path():
    """
    Full strains hanging, 200 gf along -z: the cold solve ends where the arc path does.

    The inverse benchmark's first cold target on ``medium``: load steps doubled after a
    close prediction once took this path to another branch, its tip 111 mm away.
    """
    model = RobotModel(FULL.apply(load_description(CONFIG / 'rdsr_two_module.yaml')))
    lengths = np.array([0.163346, 0.155356, 0.160852, 0.316763, 0.327252, 0.337253])
    problem = StaticsProblem(model, Scene(gravity=[9.81, 0.0, 0.0],
                                          tip_wrench=[0, 0, -0.2 * 9.81, 0, 0, 0],
                                          rod_compliance=True))
    solver = StaticsSolver(problem)
    result = solver.solve(lengths).require()
    newton = Newton(problem, SolverOptions())
    unloaded = newton.run(np.zeros(problem.size), lengths, 0.0)
    arc, _ = solver._pass_limit_points(newton, unloaded, _Path(lengths, lengths, 0.0, 1.0),
                                       0.0, 0.05)
    assert arc.converged
    assert np.linalg.norm(tip(problem, arc.x) - tip(problem, result.x)) < 1e-6


@pytest.fixture(scope='module')
def command_fold():
    """
    Return an answer and the next command, 1 mm on, whose step crosses a fold of its branch.

    The two-module robot without gravity, 200 gf along its base axis, solved with ``auto``
    along a bending walk (the callback benchmark's): after 55 commands it is on medium's strains
    (44 DOF), on a branch that ends within the next step.
    """
    description = load_description(CONFIG / 'rdsr_two_module.yaml')
    model = RobotModel(description)
    start = arc_rod_lengths(model, [(0.160, np.deg2rad(25.0), 0.4),
                                    (0.160, np.deg2rad(15.0), -0.3)])
    commands = bending_walk(start, 56)
    selector = StrainSelector(description, Scene(), SolverOptions(), LADDER)
    wrench = np.array([200 * GRAM_FORCE, 0, 0, 0, 0, 0])
    previous = None
    for lengths in commands[:-1]:
        previous = selector.solve(lengths, 'base', wrench, previous).result.require()
    assert previous.problem.dof == 44
    return previous, commands[-1]


def test_a_command_step_over_a_fold_lands_where_the_robot_comes_to_rest(command_fold):
    """
    The warm solve reports where its branch ends, and answers where the robot snaps to.

    Reference: a natural-parameter trace of the command from the last answer until its branch
    ends (there the stiffness vanishes), then overdamped motion at the command from the last
    state on the branch.
    """
    previous, command = command_fold
    problem = previous.problem
    result = StaticsSolver(problem).solve(command, previous).require()
    before, t_fold = trace_command(problem, previous.x, previous.lengths, command)
    assert 0.5 < t_fold < 1.0
    assert t_fold - 2 * 0.5 ** SolverOptions().continuation_depth < result.branch_end <= t_fold
    at_fold = previous.lengths + t_fold * (command - previous.lengths)
    assert stability(problem, before, at_fold, None).min_eigenvalue < 0.03
    snapped = relax(problem, command, before, 1.0)
    assert np.linalg.norm(tip(problem, snapped) - tip(problem, before)) > 0.01
    assert np.linalg.norm(tip(problem, result.x) - tip(problem, snapped)) < 1e-9
    assert stability(problem, result.x, command, None).stable
    assert result.limit_points == ()


def test_a_command_step_on_its_branch_reports_no_end(command_fold):
    """Half the step stays on the branch: no end, and the answer is the branch's."""
    previous, command = command_fold
    problem = previous.problem
    half = 0.5 * (previous.lengths + command)
    result = StaticsSolver(problem).solve(half, previous).require()
    on_branch, t = trace_command(problem, previous.x, previous.lengths, half)
    assert t == 1.0 and result.branch_end is None
    assert np.linalg.norm(tip(problem, result.x) - tip(problem, on_branch)) < 1e-9
