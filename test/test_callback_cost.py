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
The compiled kernels allocate a fixed number of arrays per call, none per station.

Counted with numba's runtime statistics (not timed). Every array argument counts one
allocation (numba wraps it on entry; no data is copied), so the bounds below are the
arguments plus what the kernel allocates inside: its outputs and work arrays.
"""

import numpy as np
import pytest

from support import CONFIG
from rdsr_model.gvs import kinematics
from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem
from rdsr_model.maths.units import GRAM_FORCE

numba = pytest.importorskip('numba', reason='numba not installed: only the numpy path runs')
from numba.core.runtime import _nrt_python, rtsys  # noqa: E402

kn = pytest.importorskip('rdsr_model.gvs.kinematics_numba')

SCENE = Scene(gravity=[9.81, 0.0, 0.0], tip_wrench=[200 * GRAM_FORCE, 0, 0, 0, 0, 0])
# Internal allocations per call (outputs and work arrays), whatever the station count.
INTERNAL = {'load and Jacobian': 26, 'load': 19, 'poses': 6, 'body Jacobians': 14,
            'load cases': 31}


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
        tree, base = problem.tree, problem.model.base
        q = np.random.default_rng(intervals).normal(size=problem.dof) * 0.2
        loads = (problem.dead, problem.follower)
        cases = (np.stack([problem.dead, -problem.dead]),
                 np.stack([problem.follower, problem.follower]))
        calls = {
            'load and Jacobian': (kn.generalized_load_kernel, (*tree.arrays, q, base, *loads,
                                                               True)),
            'load': (kn.generalized_load_kernel, (*tree.arrays, q, base, *loads, False)),
            'poses': (kn.station_poses_kernel, (*tree.arrays, q, base)),
            'body Jacobians': (kn.station_jacobians_kernel, (*tree.arrays, q, base)),
            'load cases': (kn.generalized_loads_kernel, (*tree.arrays, q, base, *cases)),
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


def test_a_warm_solve_allocates_a_fixed_number_per_kernel_call(allocations, monkeypatch):
    problem = problem_with(4)
    solver = StaticsSolver(problem)
    lengths = problem.rest_lengths * 1.01
    previous = solver.solve(lengths).require()
    calls = []
    kernel = kinematics._KERNEL
    assert kernel is not None

    def counted(*args):
        calls.append(sum(isinstance(a, np.ndarray) for a in args))
        return kernel(*args)

    monkeypatch.setattr(kinematics, '_KERNEL', counted)
    total = 0
    for k in range(1, 6):       # warm 1 mm steps on one rod
        step = lengths.copy()
        step[0] += 1e-3 * k
        made, previous = allocations(solver.solve, step, previous)
        total += made
        previous.require()
    assert calls, 'the solves never reached the compiled kernel'
    # Arguments plus at most the load-and-Jacobian kernel's own, per call (the Python side
    # around the kernel allocates no numba arrays).
    assert total <= sum(calls) + INTERNAL['load and Jacobian'] * len(calls), (total, calls)
