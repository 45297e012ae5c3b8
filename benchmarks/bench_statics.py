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
Solve-time benchmark of the statics core (prints figures; not a test).

18-DOF two-module robot, hanging under gravity with a 200 gf tip load:
- warm: a trajectory of 1 mm rod steps, each solve warm-started from the last;
- cold: random paper configurations, each solved from the straight state;
- baseline: the same problems with scipy.optimize.root(method='hybr') and a
  finite-difference Jacobian on the same residual (the paper's fsolve approach),
  warm- and cold-started alike. Ratios are of medians measured in this run.

Run on one core: ``taskset -c 0 python benchmarks/bench_statics.py``.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import root  # noqa: E402

from rdsr_model.gvs import kinematics  # noqa: E402
from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs  # noqa: E402
from rdsr_model.gvs.description import load_description  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402
from rdsr_model.gvs.scene import Scene  # noqa: E402
from rdsr_model.gvs.solver import StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402


def trajectory(model: RobotModel, steps: int, rng: np.random.Generator) -> np.ndarray:
    """Rod-length commands moving by at most 1 mm per rod per step."""
    start = arc_rod_lengths(model, random_arcs(model, rng))
    walk = np.cumsum(rng.uniform(-1e-3, 1e-3, size=(steps, start.size)), axis=0)
    return start + 0.03 * np.tanh(walk / 0.03)


def fd_solve(problem: StaticsProblem, lengths: np.ndarray, x0: np.ndarray, tol: float):
    scale = problem.row_scale

    def fun(x):
        return problem.residual(x, lengths) / scale

    return root(fun, x0, method='hybr', options={'xtol': tol})


def stats(times: list[float]) -> tuple[float, float]:
    t = np.array(times) * 1e3
    return float(np.median(t)), float(np.percentile(t, 95))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--warm-steps', type=int, default=300)
    parser.add_argument('--cold', type=int, default=100)
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    model = RobotModel(load_description(config_path('rdsr_two_module.yaml')))
    scene = Scene(gravity=[9.81, 0.0, 0.0], tip_wrench=[200 * GRAM_FORCE, 0, 0, 0, 0, 0])
    problem = StaticsProblem(model, scene)
    solver = StaticsSolver(problem)
    tol = solver.options.tolerance
    kernel = 'numba' if kinematics.using_compiled() else 'numpy'
    print(
        f'rdsr_model statics benchmark: {model.dof} DOF, {problem.size} unknowns, '
        f'{problem.tree.size} stations, load kernel: {kernel}'
    )
    solver.solve(problem.rest_lengths + 1e-3)  # compile / warm caches

    commands = trajectory(model, args.warm_steps, rng)
    warm, warm_fd, iters, tip_diff = [], [], [], []
    previous = solver.solve(commands[0]).require()
    x_fd = previous.x.copy()
    for lengths in commands[1:]:
        t0 = time.perf_counter()
        result = solver.solve(lengths, previous).require()
        warm.append(time.perf_counter() - t0)
        iters.append(result.iterations)
        t0 = time.perf_counter()
        fd = fd_solve(problem, lengths, x_fd, tol)
        warm_fd.append(time.perf_counter() - t0)
        tip_diff.append(np.max(np.abs(fd.x - result.x)))
        previous, x_fd = result, fd.x

    cold, cold_fd, cold_fail_fd = [], [], 0
    for _ in range(args.cold):
        lengths = arc_rod_lengths(model, random_arcs(model, rng))
        t0 = time.perf_counter()
        result = solver.solve(lengths)
        cold.append(time.perf_counter() - t0)
        assert result.converged, result.reason
        t0 = time.perf_counter()
        fd = fd_solve(problem, lengths, np.zeros(problem.size), tol)
        cold_fd.append(time.perf_counter() - t0)
        cold_fail_fd += int(not fd.success)

    wm, wp = stats(warm)
    fm, fp = stats(warm_fd)
    cm, cp = stats(cold)
    bm, bp = stats(cold_fd)
    print(
        f'warm ({len(warm)} solves, 1 mm steps): median {wm:.3f} ms, p95 {wp:.3f} ms, '
        f'mean {np.mean(iters):.2f} Newton iterations   [target median <= 0.5 ms]'
    )
    print(
        f'cold ({len(cold)} solves from straight):  median {cm:.3f} ms, p95 {cp:.3f} ms   '
        f'[target <= 10 ms]'
    )
    print(
        f'FD baseline (root hybr) warm: median {fm:.3f} ms, p95 {fp:.3f} ms; '
        f'max |x_fd - x| = {np.max(tip_diff):.2e}'
    )
    print(
        f'FD baseline (root hybr) cold: median {bm:.3f} ms, p95 {bp:.3f} ms, '
        f'{cold_fail_fd} of {len(cold)} reported failure'
    )
    print(
        f'speed-up over the FD baseline: warm {fm / wm:.1f}x, cold {bm / cm:.1f}x   '
        '[target >= 10x]'
    )


if __name__ == '__main__':
    main()
