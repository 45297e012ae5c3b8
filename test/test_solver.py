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

"""Solver: the paper's commands, hard cases, and the paper's random configurations."""

import numpy as np
import pytest

from support import CONFIG
from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs import solver as solver_module
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import (
    CONVERGED,
    LINE_SEARCH_TRIALS,
    NOT_FINITE,
    SINGULAR,
    STALLED,
    Newton,
    SolverError,
    SolverOptions,
    StaticsSolver,
)
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.maths.units import GRAM_FORCE

S_COMMAND = np.array([150, 160, 180, 310, 310, 340]) / 1000
C_COMMAND = np.array([160, 145, 160, 290, 290, 320]) / 1000
HANGING = np.array([9.81, 0.0, 0.0])  # backbone hangs along gravity


def mean_curvatures(model, q):
    names = model.coordinate_names()
    return [
        np.array([q[names.index(f'{m}.bend_y_0')], q[names.index(f'{m}.bend_z_0')]])
        for m in ('module_1', 'module_2')
    ]


@pytest.mark.parametrize(
    'scene', [Scene(), Scene(gravity=HANGING, tip_wrench=[300 * GRAM_FORCE, 0, 0, 0, 0, 0])]
)
def test_s_and_c_commands(two_module, scene):
    solver = StaticsSolver(StaticsProblem(two_module, scene))
    s = solver.solve(S_COMMAND).require()
    c = solver.solve(C_COMMAND).require()
    k1, k2 = mean_curvatures(two_module, s.q)
    assert k1 @ k2 < 0, 'S: the bending direction reverses between the modules'
    k1, k2 = mean_curvatures(two_module, c.q)
    assert k1 @ k2 > 0, 'C: both modules bend the same way'
    for result in (s, c):
        assert result.residual_norm <= solver.options.tolerance
        assert np.all(np.isfinite(result.rod_forces))


def test_result_reports_what_it_did(two_module):
    result = StaticsSolver(StaticsProblem(two_module, Scene(gravity=HANGING))).solve(S_COMMAND)
    assert result.converged and result.reason == 'converged'
    assert result.iterations > 0 and result.solve_time_s > 0
    assert 1.0 <= result.condition < 1e8
    assert result.residual_norm_unscaled < 1e-8


def test_exactly_straight_start(two_module):
    problem = StaticsProblem(two_module, Scene(gravity=HANGING, tip_wrench=[0, 0, -1.0, 0, 0, 0]))
    solver = StaticsSolver(problem)
    result = solver.solve(problem.rest_lengths).require()
    assert np.all(np.isfinite(result.q))
    assert solver.solve(problem.rest_lengths, result).iterations == 0


def test_strains_near_1e9_are_linear(two_module):
    problem = StaticsProblem(two_module, Scene())
    solver = StaticsSolver(problem)
    delta = np.array([1, -1, 0, 0, 1, -1]) * 1.6e-11  # bending ~1e-9 rad
    small = solver.solve(problem.rest_lengths + delta).require()
    big = solver.solve(problem.rest_lengths + 1e3 * delta).require()
    assert np.abs(small.q).max() < 1e-8
    assert np.allclose(small.q * 1e3, big.q, rtol=1e-5, atol=1e-14)


def test_module_bent_past_180_degrees(two_module):
    lengths = arc_rod_lengths(two_module, [(0.160, np.deg2rad(200), 0.7), (0.160, 0.0, 0.0)])
    result = (
        StaticsSolver(StaticsProblem(two_module, Scene(gravity=HANGING))).solve(lengths).require()
    )
    k1, _ = mean_curvatures(two_module, result.q)
    assert np.linalg.norm(k1) > np.pi


@pytest.mark.parametrize('direction', ['+x', '-x', '+y', '-y', '+z', '-z'])
def test_tip_loads_up_to_500_gf_in_every_direction(two_module, direction):
    axis = {'x': 0, 'y': 1, 'z': 2}[direction[1]]
    solver = StaticsSolver(StaticsProblem(two_module, Scene()))
    previous = None
    for grams in (100, 300, 500):
        force = np.zeros(6)
        force[axis] = (1 if direction[0] == '+' else -1) * grams * GRAM_FORCE
        solver.problem = StaticsProblem(two_module, Scene(gravity=HANGING, tip_wrench=force))
        result = solver.solve(S_COMMAND, previous).require()
        assert np.all(np.isfinite(result.x))
        previous = result


@pytest.mark.parametrize('pushed', [np.full(6, 0.020), np.r_[0.020, 0, 0, 0.020, 0, 0]])
def test_pushed_rods(two_module, pushed):
    problem = StaticsProblem(two_module, Scene(gravity=HANGING))
    command = problem.rest_lengths + pushed
    result = StaticsSolver(problem).solve(command).require()
    assert np.allclose(two_module.rod_paths.lengths(result.q), command, atol=1e-12)
    assert result.rod_forces[:3].sum() < 0, 'pushing lengthens module 1 against its stiffness'


def test_command_jump_of_30_mm_warm_started(two_module):
    problem = StaticsProblem(
        two_module, Scene(gravity=HANGING, tip_wrench=[2.0, 0, -1.0, 0, 0, 0])
    )
    solver = StaticsSolver(problem)
    first = solver.solve(S_COMMAND).require()
    jumped = S_COMMAND + np.r_[0.030, -0.030, 0, 0.030, 0, -0.030]
    second = solver.solve(jumped, first).require()
    cold = StaticsSolver(problem, SolverOptions(warm_start=False)).solve(jumped).require()
    assert np.allclose(second.x, cold.x, atol=1e-8)


def test_infeasible_command_is_reported(two_module):
    """
    An inextensible backbone and rods cannot meet the S command (the notes' counting argument).

    Each module's three rods at 120 degrees then sum to three lengths (dependent rods): as
    axial springs, the default there, they stretch to meet it.
    """
    overrides = [
        f'robot.links.{m}.strains={{bend_y: 3, bend_z: 3}}' for m in ('module_1', 'module_2')
    ]
    model = RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml', overrides))
    assert StaticsProblem(model, Scene()).rod_compliance
    solver = StaticsSolver(
        StaticsProblem(model, Scene(rod_compliance=False)),
        SolverOptions(max_iterations=20, continuation_depth=3)
    )
    result = solver.solve(S_COMMAND)
    assert not result.converged
    assert result.x is None
    assert 'infeasible' in result.reason
    with pytest.raises(SolverError):
        result.require()


def test_out_of_range_command_names_the_rod(two_module):
    solver = StaticsSolver(StaticsProblem(two_module, Scene()))
    with pytest.raises(ValueError, match=r'rod_lengths\[rod_3\].*accepted range'):
        solver.solve([0.16, 0.16, np.nan, 0.33, 0.33, 0.33])
    with pytest.raises(ValueError, match='expected 6 values'):
        solver.solve([0.16, 0.16])


def test_500_random_paper_configurations_converge(two_module):
    rng = np.random.default_rng(2024)
    problems = {
        g: StaticsProblem(two_module,
                          Scene(gravity=HANGING, tip_wrench=[g * GRAM_FORCE, 0, 0, 0, 0, 0]))
        for g in (0, 100, 200, 300)
    }
    solvers = {g: StaticsSolver(p) for g, p in problems.items()}
    failures = []
    previous = {g: None for g in problems}
    for i in range(500):
        lengths = arc_rod_lengths(two_module, random_arcs(two_module, rng))
        for grams, solver in solvers.items():
            result = solver.solve(lengths, previous[grams])
            if not result.converged:
                failures.append((i, grams, result.reason))
            else:
                previous[grams] = result
    assert not failures


def test_a_failing_solve_stops_at_its_time_budget(two_module):
    problem = StaticsProblem(two_module, Scene(gravity=HANGING))
    slow = problem.rest_lengths * np.array([0.5, 2.0, 2.0, 0.5, 2.0, 2.0])  # fails in ~80 steps
    unlimited = StaticsSolver(problem).solve(slow)      # 2.5 ms here, warm
    assert not unlimited.converged and 'budget' not in unlimited.reason
    budgeted = StaticsSolver(problem, SolverOptions(time_budget=0.0003)).solve(slow)
    assert not budgeted.converged and budgeted.x is None
    assert budgeted.reason.startswith('gave up at the time budget of 0.3 ms')
    assert budgeted.iterations < unlimited.iterations
    assert StaticsSolver(problem, SolverOptions(time_budget=1.0)).solve(S_COMMAND).converged


def test_rod_length_bounds_are_options(two_module):
    problem = StaticsProblem(two_module, Scene())
    strict = StaticsSolver(problem, SolverOptions(min_length_ratio=0.9, max_length_ratio=1.1))
    with pytest.raises(ValueError, match=r'rod_lengths\[rod_1\]: 0.14 m outside the accepted '
                                         r'range \[0.144, 0.176\] m'):
        strict.solve([0.14, 0.16, 0.16, 0.33, 0.33, 0.33])
    with pytest.raises(ValueError, match=r'rod_lengths\[rod_2\]: not finite, outside'):
        strict.solve([0.16, np.inf, 0.16, 0.33, 0.33, 0.33])
    assert strict.solve([0.15, 0.16, 0.17, 0.33, 0.33, 0.33]).converged
    for bad in ({'min_length_ratio': 0.0}, {'max_length_ratio': 0.9}, {'time_budget': -1.0},
                {'time_budget': np.inf}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            SolverOptions(**bad)


def test_newton_names_why_it_stops(two_module, monkeypatch):
    problem = StaticsProblem(two_module, Scene(gravity=HANGING))
    start = np.zeros(problem.size)
    solved = StaticsSolver(problem).solve(S_COMMAND).require()

    def run(x0, deadline=np.inf, **options):
        newton = Newton(problem, SolverOptions(**options), deadline)
        return newton.run(x0, S_COMMAND, 1.0), newton

    converged, newton = run(solved.x)
    assert converged.reason == CONVERGED and converged.converged
    assert (newton.iterations, newton.jacobians) == (0, 1)
    with np.errstate(invalid='ignore'):
        assert run(np.full(problem.size, np.nan))[0].reason == NOT_FINITE
    capped, newton = run(start, max_iterations=1)
    assert capped.reason == 'no convergence in 1 iterations' and newton.iterations >= 1
    late = run(start, deadline=0.0, time_budget=0.001)[0]
    assert late.reason == 'gave up at the time budget of 1 ms' and not late.converged
    one_bend = [f'robot.links.{m}.strains={{bend_y: 1}}' for m in ('module_1', 'module_2')]
    flat = StaticsProblem(  # inextensible rods: as springs, their forces would be determined
        RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml', one_bend)),
        Scene(rod_compliance=False)
    )
    assert Newton(flat, SolverOptions()).run(np.zeros(flat.size), S_COMMAND, 1.0).reason == (
        SINGULAR  # 6 length rows, 2 coordinates: B has rank 2
    )
    step = solver_module.newton_step
    monkeypatch.setattr(solver_module, 'newton_step', lambda p, f, r: -step(p, f, r))
    uphill, newton = run(start)
    assert uphill.reason == STALLED and newton.iterations == LINE_SEARCH_TRIALS


def test_warm_start_handle_is_reused_only_while_current(two_module):
    problem = StaticsProblem(two_module, Scene(gravity=HANGING, tip_wrench=[1.0, 0, 0, 0, 0, 0]))
    solver = StaticsSolver(problem)
    first = solver.solve(S_COMMAND).require()
    handle = first.warm_start
    command = S_COMMAND + np.r_[1, -1, 0, 1, 0, -1] * 1e-3
    exact = solver.solve(command, first).require()
    predicted = handle.predict(problem, command)
    assert np.abs(predicted - exact.x).max() < 0.1 * np.abs(first.x - exact.x).max()
    other = StaticsProblem(two_module, problem.scene)
    assert handle.predict(other, command) is None, 'another problem'
    warm = StaticsSolver(other).solve(command, first).require()
    assert warm.iterations < StaticsSolver(other).solve(command).iterations, 'x still helps'
    problem.set_tip_wrench([0.5, 0, 0, 0, 0, 0])
    assert handle.predict(problem, command) is None, 'another load version'
    assert solver.solve(command, first).require().warm_start.predict(problem, command) is not None
    failed = StaticsSolver(problem, SolverOptions(max_iterations=1, continuation_depth=0))
    far = problem.rest_lengths * np.array([0.5, 2.0, 2.0, 0.5, 2.0, 2.0])
    assert failed.solve(far).warm_start is None


def test_cold_solves_follow_the_load_from_the_unloaded_state():
    """
    The equilibria issue's case: every strain, command C, gravity and 300 gf along -z.

    A cold solve used to land on another equilibrium (the tip 221 mm away at full load); it now
    returns the one reached by following the load from zero, at every fraction of it.
    """
    from rdsr_model.gvs.description import load_description, with_discretization
    from rdsr_model.gvs.model import RobotModel
    from rdsr_model.gvs.sampling import ShapeSampler
    from support import CONFIG

    description = with_discretization(
        load_description(CONFIG / 'rdsr_two_module.yaml', ['robot.links.connector.mass=0']),
        {'torsion': 3, 'bend_y': 5, 'bend_z': 5, 'stretch': 3, 'shear_y': 3, 'shear_z': 3},
        intervals=8, zanna_order=4)
    model = RobotModel(description)
    gravity = np.array([0.0, 0.0, -9.80665])
    tip = np.array([0.0, 0.0, -300 * GRAM_FORCE, 0, 0, 0])
    full = StaticsProblem(model, Scene(gravity=gravity, tip_wrench=tip))
    newton = Newton(full, SolverOptions())
    x = newton.run(np.zeros(full.size), C_COMMAND, 0.0).x
    path = {}
    for k in range(1, 41):                      # the reference: 40 small steps of the load
        run = newton.run(x, C_COMMAND, k / 40)
        assert run.converged
        x = path[k / 40] = run.x
    sampler = ShapeSampler(model, 2)
    for fraction in (0.1, 0.3, 0.5, 0.7, 0.9, 1.0):
        scene = Scene(gravity=fraction * gravity, tip_wrench=fraction * tip)
        cold = StaticsSolver(StaticsProblem(model, scene)).solve(C_COMMAND).require()
        reference = path[min(path, key=lambda s: abs(s - fraction))]
        tips = [sampler.poses(q)[1][:3, 3] for q in (cold.q, reference[:model.dof])]
        assert np.linalg.norm(tips[0] - tips[1]) < 1e-9, fraction
    assert np.allclose(tips[0], [0.11996, -0.06584, -0.20921], atol=1e-5)


def test_warm_up_solves_cold_then_warm_without_the_budget(two_module):
    """A budget no solve could meet: warm_up still converges, and leaves the options alone."""
    problem = StaticsProblem(two_module, Scene(gravity=[9.81, 0.0, 0.0]))
    solver = StaticsSolver(problem, SolverOptions(time_budget=1e-9))
    warm = solver.warm_up().require()
    np.testing.assert_array_equal(warm.lengths, problem.rest_lengths * 1.001)
    assert warm.continuation_steps == 0 and solver.options.time_budget == 1e-9
    assert not solver.solve(problem.rest_lengths * 1.003).converged


def test_broyden_starts_over_on_a_refreshed_factorisation(two_module, monkeypatch):
    """A step taken on an old factorisation is dropped when J is refreshed."""
    problem = StaticsProblem(two_module, Scene(gravity=HANGING,
                                               tip_wrench=[300 * GRAM_FORCE, 0, 0, 0, 0, 0]))
    solver = StaticsSolver(problem)
    target = solver.solve(S_COMMAND).require()
    old = solver.solve(S_COMMAND + 0.005).require().warm_start.factor
    monkeypatch.setattr(solver_module, 'REFRESH_RATIO', 1e-12)   # every chord step is slow
    newton = Newton(problem, solver.options)
    start = target.x * 0.99
    state = newton.init(start, S_COMMAND, 1.0, old)
    newton.step(state)
    assert not np.array_equal(state.x, start), 'the chord step was taken'
    assert state.fresh and state.jacobians == 1 and state.steps == []
    run = newton.run(state.x, S_COMMAND, 1.0)
    assert run.converged and np.abs(run.x - target.x).max() < 1e-8
