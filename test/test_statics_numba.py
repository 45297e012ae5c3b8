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

"""The compiled residual and warm solve agree with the numpy assembly and the Python solver."""

import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg.lapack import dgetrf, dgetrs

from support import CONFIG
from rdsr_model.gvs import kinematics
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.scene import PointWrench, Scene
from rdsr_model.gvs.solver import SolverOptions, StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.maths.units import GRAM_FORCE

numba = pytest.importorskip('numba', reason='numba not installed: only the numpy path runs')
sn = pytest.importorskip('rdsr_model.gvs.statics_numba')

FULL = '{torsion: 2, bend_y: 3, bend_z: 3, stretch: 1, shear_y: 1, shear_z: 1}'
SCENES = {
    'gravity and tip load': Scene(gravity=[9.81, 0.0, 0.0],
                                  tip_wrench=[200 * GRAM_FORCE, 0, 0, 0, 0, 0]),
    'follower and point loads': Scene(
        gravity=[1.0, 2.0, -9.81], tip_wrench=[1, 2, 3, 0.1, -0.2, 0.05], tip_frame='tip',
        point_wrenches=(PointWrench('module_1', 0.07, [0.3, 0.1, -0.2, 0.01, 0.02, 0.0]),)),
    'unloaded': Scene(),
    'free rods': Scene(gravity=[0.0, 0.0, -9.81], rod_actuation=False),
}


def model_with(strains: str | None = None) -> RobotModel:
    overrides = [] if strains is None else [
        f'robot.links.{m}.strains={strains}' for m in ('module_1', 'module_2')]
    return RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml', overrides))


def states_and_load_scales(problem: StaticsProblem, count: int, seed: int):
    """Yield random states x (q ~ 0.3, forces ~ 5 N) with the load scales 1, 0.4 and 0."""
    rng = np.random.default_rng(seed)
    spread = np.concatenate([np.full(problem.dof, 0.3), np.full(problem.size - problem.dof, 5.0)])
    for _ in range(count):
        x = rng.normal(size=problem.size) * spread
        for scale in (1.0, 0.4, 0.0):
            yield x, scale


@pytest.mark.parametrize('strains', [None, FULL])
@pytest.mark.parametrize('scene', list(SCENES))
def test_compiled_residual_matches_numpy(scene, strains):
    problem = StaticsProblem(model_with(strains), SCENES[scene])
    lengths = problem.rest_lengths * 1.02
    for x, scale in states_and_load_scales(problem, 5, 3):
        compiled = problem.residual(x, lengths, scale)
        reference = problem.assemble(x, lengths, scale, jacobian=False)[0]
        assert np.abs(compiled - reference).max() <= 1e-12 * max(1.0, np.abs(reference).max())
        with kinematics.compiled_kernels(False):    # then the numpy assembly's own
            assert np.array_equal(problem.residual(x, lengths, scale),
                                  problem.assemble(x, lengths, scale, jacobian=False)[0])


@pytest.mark.parametrize('strains', [None, FULL])
@pytest.mark.parametrize('scene', list(SCENES))
def test_compiled_jacobian_matches_numpy(scene, strains):
    """The r and J of ``evaluate`` (one compiled call) against ``assemble``'s, entry by entry."""
    problem = StaticsProblem(model_with(strains), SCENES[scene])
    lengths = problem.rest_lengths * 0.98
    n = problem.dof
    for x, scale in states_and_load_scales(problem, 3, 8):
        r, jac = problem.evaluate(x, lengths, scale)
        r_ref, jac_ref = problem.assemble(x, lengths, scale)
        assert np.abs(r - r_ref).max() <= 1e-12 * max(1.0, np.abs(r_ref).max())
        assert np.abs(jac - jac_ref).max() <= 1e-12 * np.abs(jac_ref).max()
        assert np.array_equal(jac[n:, n:], jac_ref[n:, n:])
        if scale and problem.tree is not None and problem.active_index.size:
            load_part = jac_ref - problem.assemble(x, lengths, 0.0)[1]
            assert np.abs(load_part).max() > 1e3 * np.abs(jac - jac_ref).max()


def test_compiled_residual_follows_a_new_tip_load():
    problem = StaticsProblem(model_with(), SCENES['gravity and tip load'], tip_load=True)
    x = np.random.default_rng(4).normal(size=problem.size) * 0.2
    before = problem.residual(x, problem.rest_lengths)
    problem.set_tip_wrench([0.0, 0.5, 0.0, 0.0, 0.0, 0.01])
    after = problem.residual(x, problem.rest_lengths)
    assert not np.allclose(before, after)
    np.testing.assert_allclose(after, problem.assemble(x, problem.rest_lengths)[0],
                               rtol=0, atol=1e-12)


def test_lu_solve_matches_lapack():
    rng = np.random.default_rng(5)
    matrix = rng.normal(size=(24, 24))
    lu, piv, info = dgetrf(matrix)
    assert info == 0
    rhs = rng.normal(size=24)

    @numba.njit
    def solve(lu, piv, b):
        sn._lu_solve(lu, piv, b)
        return b

    np.testing.assert_allclose(solve(lu, piv, rhs.copy()), dgetrs(lu, piv, rhs)[0],
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize('strains', [None, FULL])
def test_warm_solves_equal_the_python_solver(strains):
    """The compiled warm path and the Python solver (compiled off) reach the same equilibria."""
    problem = StaticsProblem(model_with(strains), SCENES['gravity and tip load'])
    solver = StaticsSolver(problem)
    rng = np.random.default_rng(6)
    command = problem.rest_lengths.copy()
    compiled = solver.solve(command).require()
    with kinematics.compiled_kernels(False):
        reference = solver.solve(command).require()
    jacobians, steps = 0, 40
    for _ in range(steps):
        command = command + rng.uniform(-1e-3, 1e-3, size=command.size)
        compiled = solver.solve(command, compiled).require()
        jacobians += compiled.jacobian_evaluations
        with kinematics.compiled_kernels(False):
            reference = solver.solve(command, reference).require()
        assert compiled.residual_norm <= solver.options.tolerance
        np.testing.assert_allclose(compiled.x, reference.x, rtol=0, atol=1e-7)
        np.testing.assert_allclose(compiled.residual_norm_unscaled,
                                   np.linalg.norm(problem.assemble(compiled.x, command)[0]),
                                   rtol=1e-6, atol=1e-14)
    assert jacobians < 0.6 * steps, 'the warm path reuses the factorisation'


def test_warm_path_hands_over_where_the_python_solver_refreshes_j():
    problem = StaticsProblem(model_with(), SCENES['gravity and tip load'])
    solver = StaticsSolver(problem)
    first = solver.solve(problem.rest_lengths).require()
    far = problem.rest_lengths + np.array([-0.03, 0.02, 0.01, -0.03, 0.02, 0.01])
    warm = first.warm_start
    out = problem.warm_solve(
        warm.x, warm.residual, warm.lengths, far, warm.factor.lu, warm.factor.piv,
        solver.options.tolerance, solver.options.max_step, solver.options.max_iterations,
        0.05, 0.1)
    assert out.outcome == 'gave up' and out.norm > solver.options.tolerance
    np.testing.assert_allclose(out.r, problem.assemble(out.x, far)[0], rtol=0, atol=1e-12)
    handed_over = solver.solve(far, first).require()
    assert handed_over.jacobian_evaluations >= 1
    np.testing.assert_allclose(handed_over.x, solver.solve(far).require().x, atol=1e-8)


def test_a_non_finite_warm_path_falls_back():
    problem = StaticsProblem(model_with(), SCENES['gravity and tip load'])
    solver = StaticsSolver(problem, SolverOptions(max_step=10.0))
    first = solver.solve(problem.rest_lengths).require()
    poisoned = first.warm_start
    object.__setattr__(poisoned, 'residual', np.full_like(poisoned.residual, np.nan))
    result = solver.solve(problem.rest_lengths + 1e-3, first).require()
    assert np.isfinite(result.x).all() and result.jacobian_evaluations >= 1
    np.testing.assert_allclose(result.x, solver.solve(problem.rest_lengths + 1e-3).require().x,
                               atol=1e-8)


def test_a_load_change_is_solved_on_the_kept_factorisation():
    problem = StaticsProblem(model_with(), SCENES['gravity and tip load'], tip_load=True)
    solver = StaticsSolver(problem)
    previous = solver.solve(problem.rest_lengths * 1.01).require()
    problem.set_tip_wrench([200 * GRAM_FORCE, 0.2, 0.0, 0.0, 0.0, 0.0])   # 0.2 N added across
    changed = solver.solve(previous.lengths, previous).require()
    assert changed.jacobian_evaluations == 0
    with kinematics.compiled_kernels(False):
        reference = solver.solve(previous.lengths, previous).require()
    assert reference.jacobian_evaluations >= 1
    np.testing.assert_allclose(changed.x, reference.x, rtol=0, atol=1e-8)


def test_a_slow_warm_solve_refreshes_j_at_its_solution(monkeypatch):
    """Past the factorisation's first solve's evaluations plus WARM_SLOWDOWN, J is renewed."""
    from rdsr_model.gvs import solver as solver_module
    problem = StaticsProblem(model_with(), SCENES['gravity and tip load'])
    solver = StaticsSolver(problem)
    first = solver.solve(problem.rest_lengths).require()
    for slowdown, refreshed in ((-1, True), (10**6, False)):
        monkeypatch.setattr(solver_module, 'WARM_SLOWDOWN', slowdown)
        previous, jacobians = first, []
        for k in range(1, 6):
            previous = solver.solve(problem.rest_lengths + 1e-3 * k, previous).require()
            jacobians.append(previous.jacobian_evaluations)
        at_solution = np.allclose(previous.jacobian, problem.evaluate(previous.x,
                                                                      previous.lengths)[1])
        assert (jacobians[1:] == [1] * 4) == refreshed and at_solution == refreshed


def test_a_load_change_neither_sets_nor_trips_the_refresh(monkeypatch):
    from rdsr_model.gvs import solver as solver_module
    problem = StaticsProblem(model_with(), SCENES['gravity and tip load'], tip_load=True)
    solver = StaticsSolver(problem)
    previous = solver.solve(problem.rest_lengths * 1.01).require()
    monkeypatch.setattr(solver_module, 'WARM_SLOWDOWN', -1)     # any same-load solve refreshes
    problem.set_tip_wrench([200 * GRAM_FORCE, 0.2, 0.0, 0.0, 0.0, 0.0])
    changed = solver.solve(previous.lengths, previous).require()
    assert changed.jacobian_evaluations == 0 and changed.warm_start.baseline == 0
    moved = solver.solve(previous.lengths + 1e-3, changed).require()
    assert moved.jacobian_evaluations == 1


def cold_commands(problem: StaticsProblem, count: int) -> list[np.ndarray]:
    """Random paper configurations, with the hard cases S and C first."""
    from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs
    rng = np.random.default_rng(11)
    if not problem.active_index.size:
        return [problem.rest_lengths]
    hard = [np.array([150, 160, 180, 310, 310, 340]) / 1000,
            np.array([160, 145, 160, 290, 290, 320]) / 1000]
    return hard + [arc_rod_lengths(problem.model, random_arcs(problem.model, rng))
                   for _ in range(count)]


COLD_SCENES = dict(SCENES, **{
    'horizontal, 300 gf down': Scene(gravity=[0.0, 0.0, -9.81],
                                     tip_wrench=[0, 0, -300 * GRAM_FORCE, 0, 0, 0]),
    'hanging, 200 gf across': Scene(gravity=[9.81, 0.0, 0.0],
                                    tip_wrench=[0, 0, 200 * GRAM_FORCE, 0, 0, 0])})


@pytest.mark.parametrize('strains', [None, FULL])
@pytest.mark.parametrize('scene', list(COLD_SCENES))
def test_cold_solves_equal_the_python_solver(scene, strains):
    """The compiled cold path (rest, then each load step's corrector) and Python's agree."""
    scenes = COLD_SCENES
    problem = StaticsProblem(model_with(strains), scenes[scene])
    solver = StaticsSolver(problem)
    one_jacobian = 0
    for command in cold_commands(problem, 8):
        compiled = solver.solve(command)
        with kinematics.compiled_kernels(False):
            reference = StaticsSolver(problem).solve(command)
        assert compiled.converged == reference.converged, compiled.reason
        if reference.converged:
            np.testing.assert_allclose(compiled.x, reference.x, rtol=0, atol=1e-8)
            assert compiled.residual_norm <= solver.options.tolerance
            one_jacobian += compiled.jacobian_evaluations == 1
    if problem.tree is not None and problem.active_index.size and strains is None:
        assert one_jacobian >= 5, 'the compiled load step serves most cold solves'


def test_a_cold_solve_goes_on_in_python_where_the_load_step_misses_its_caps(monkeypatch):
    """Caps no compiled corrector meets: the Python load path answers, as without numba."""
    from rdsr_model.gvs import solver as solver_module
    problem = StaticsProblem(model_with(), SCENES['gravity and tip load'])
    command = cold_commands(problem, 0)[0]
    quick = StaticsSolver(problem).solve(command).require()
    monkeypatch.setattr(solver_module, 'WARM_CONTRACTION', 1e-12)     # no step meets it
    missed = StaticsSolver(problem).solve(command).require()
    assert missed.jacobian_evaluations > quick.jacobian_evaluations
    with kinematics.compiled_kernels(False):
        reference = StaticsSolver(problem).solve(command).require()
    np.testing.assert_allclose(missed.x, reference.x, rtol=0, atol=1e-8)


def test_a_predictor_longer_than_its_cap_is_not_taken():
    problem = StaticsProblem(model_with(), SCENES['gravity and tip load'])
    solver = StaticsSolver(problem)
    first = solver.solve(problem.rest_lengths).require()
    warm, far = first.warm_start, cold_commands(problem, 0)[0]
    out = problem.warm_solve(warm.x, warm.residual, warm.lengths, far, warm.factor.lu,
                             warm.factor.piv, solver.options.tolerance, 2.0, 40, 0.2, 0.1,
                             predictor_cap=1e-3)
    assert out.outcome == 'gave up' and out.evaluations == 0
    np.testing.assert_array_equal(out.x, warm.x)
    np.testing.assert_allclose(out.r, problem.assemble(warm.x, far)[0], rtol=0, atol=1e-12)
    assert np.max(np.abs(out.predicted - warm.x)[:problem.dof]) > 1e-3


BITS = """
import hashlib
import numpy as np
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.kinematics import generalized_load
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.resources import config_path
model = RobotModel(load_description(config_path('rdsr_two_module.yaml')))
problem = StaticsProblem(model, Scene(gravity=[9.81, 0, 0], tip_wrench=[1.9, 0, 0, 0, 0, 0]))
x = np.random.default_rng(0).normal(size=problem.size) * 0.2
lengths = problem.rest_lengths
solver = StaticsSolver(problem)
first = solver.solve(lengths * 1.01)
arrays = [problem.evaluate(x, lengths)[1], problem.residual(x, lengths),
          generalized_load(problem.tree, x[:problem.dof], model.base, problem.dead,
                           problem.follower, True)[1],
          first.x, solver.solve(lengths * 1.012, first).x]
print(' '.join(hashlib.sha1(a.tobytes()).hexdigest() for a in arrays))
"""


@pytest.mark.slow     # compiles every kernel afresh: about 40 s
def test_a_fresh_compile_and_a_cache_load_compute_the_same_bits(tmp_path):
    """
    The kernels a process compiles and those the next loads from numba's cache agree exactly.

    The Jacobian first, as the compiled Jacobian's callees were compiled for it (with LLVM's
    ``reassoc``, the cached load kernel then rounded differently: ``gvs/fastmath.py``).
    """
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    fresh, cached = (subprocess.run([sys.executable, '-c', BITS], env=env, capture_output=True,
                                    text=True, check=True).stdout.split() for _ in range(2))
    assert len(fresh) == 5 and fresh == cached
    assert any(tmp_path.rglob('*.nbi')), 'the second process had a cache to load'
