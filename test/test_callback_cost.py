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

"""
The compiled kernels allocate nothing of their own per call, and a warm solve nothing at all.

Counted with numba's runtime statistics (not timed). Every array argument counts one
allocation (numba wraps it on entry; no data is copied), so the bounds below are the
arguments plus what the kernel allocates inside: with the work arrays made once per tree
and per problem, that is nothing, except the poses kernel's output and its few vectors.
"""

import numpy as np
import pytest

from support import CONFIG
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.maths.units import GRAM_FORCE

numba = pytest.importorskip('numba', reason='numba not installed: only the numpy path runs')
from numba.core.runtime import _nrt_python, rtsys  # noqa: E402

kn = pytest.importorskip('rdsr_model.gvs.kinematics_numba')
sn = pytest.importorskip('rdsr_model.gvs.statics_numba')

SCENE = Scene(gravity=[9.81, 0.0, 0.0], tip_wrench=[200 * GRAM_FORCE, 0, 0, 0, 0, 0])
# Internal allocations per call, whatever the station count: the poses kernel's output and
# four vectors; none elsewhere.
INTERNAL = {'load and Jacobian': 0, 'load': 0, 'poses': 5, 'body Jacobians': 0,
            'load cases': 0, 'statics residual': 0}


@pytest.fixture
def allocations():
    """Return a counter of numba runtime allocations made by a call (stats on meanwhile)."""
    _nrt_python.memsys_enable_stats()

    def count(fn, *args):
        before = rtsys.get_allocation_stats()
        out = fn(*args)
        after = rtsys.get_allocation_stats()
        assert after.free - before.free <= after.alloc - before.alloc
        return after.alloc - before.alloc, out

    yield count
    _nrt_python.memsys_disable_stats()


def problem_with(intervals: int) -> StaticsProblem:
    overrides = [f'robot.links.module_1.discretization.intervals={intervals}']
    return StaticsProblem(RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml',
                                                      overrides)), SCENE)


def test_kernel_allocations_are_fixed_per_call(allocations):
    counts = []
    for intervals in (4, 12):
        problem = problem_with(intervals)
        tree, base, n = problem.tree, problem.model.base, problem.dof
        q = np.random.default_rng(intervals).normal(size=n) * 0.2
        x = np.concatenate([q, np.ones(problem.size - n)])
        loads = (problem.dead, problem.follower)
        cases = (np.stack([problem.dead, -problem.dead]),
                 np.stack([problem.follower, problem.follower]))
        work = w = tree.workspace
        common = tuple(work[:8])
        calls = {
            'load and Jacobian': (kn.generalized_load_kernel, (
                *tree.arrays, q, base, *loads, True, *work, np.empty(n), np.empty((n, n)))),
            'load': (kn.generalized_load_kernel, (
                *tree.arrays, q, base, *loads, False, *work, np.empty(n), np.empty((0, 0)))),
            'poses': (kn.station_poses_kernel, (*tree.arrays, q, base)),
            'body Jacobians': (kn.station_jacobians_kernel, (
                *tree.arrays, q, base, w.poses, w.ad_inv, w.coef, w.vec6, w.wide, w.ad_powers,
                w.frame, w.reach, np.empty((tree.size, 6, n)))),
            'load cases': (kn.generalized_loads_kernel, (
                *tree.arrays, q, base, *cases, *common, np.empty((2, n)))),
            'statics residual': (sn.residual_kernel, (
                *problem._compiled_args, x, problem.rest_lengths, 1.0, True,
                np.empty(problem.size))),
        }
        row = {}
        for name, (kernel, args) in calls.items():
            kernel(*args)       # compiled (or loaded from the cache) before counting
            arguments = sum(isinstance(a, np.ndarray) for a in args)
            row[name] = allocations(kernel, *args)[0] - arguments
        counts.append((tree.size, row))
    (small, few), (large, many) = counts
    assert large > small + 20
    assert few == many, f'{small} stations: {few}; {large} stations: {many}'
    for name, bound in INTERNAL.items():
        assert few[name] <= bound, f'{name}: {few[name]} allocations, bound {bound}'


def test_a_warm_solve_allocates_nothing(allocations, monkeypatch):
    problem = problem_with(4)
    solver = StaticsSolver(problem)
    lengths = problem.rest_lengths * 1.01
    previous = solver.solve(lengths).require()
    calls = []
    kernel = sn.warm_solve_kernel

    def counted(*args):
        calls.append(sum(isinstance(a, np.ndarray) for a in args))
        return kernel(*args)

    monkeypatch.setattr(sn, 'warm_solve_kernel', counted)
    total = 0
    for k in range(1, 6):       # warm 1 mm steps on one rod
        step = lengths.copy()
        step[0] += 1e-3 * k
        made, previous = allocations(solver.solve, step, previous)
        total += made
        assert previous.require().jacobian_evaluations == 0, 'solved by the compiled warm path'
    assert len(calls) == 5, 'every solve ran the compiled warm path'
    # The arguments alone: the kernel allocates nothing, nor does the Python side around it.
    assert total == sum(calls), (total, calls)
