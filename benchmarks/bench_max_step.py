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
The Newton step cap ``SolverOptions.max_step`` against cold-solve time (prints tables).

Cold solves follow the load path from the unloaded state (the equilibria issue); ``max_step``
caps the largest coordinate change of one Newton step. For each cap the same cold solves run
on three sets: the benchmark's (random paper configurations hanging under gravity, 200 gf
along it), hard ones (random configurations bent up to 90 degrees per module, horizontal,
300 gf in a random direction) on the paper's strains, and fewer of those on the full strains.
Against the smallest cap's answer (the most cautious Newton), each cap's answers are compared:
the largest tip distance, and how many are unstable or failed.

Run on one core: ``taskset -c 0 python benchmarks/bench_max_step.py``.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from rdsr_model.gvs.checks import stability  # noqa: E402
from rdsr_model.gvs.configurations import arc_rod_lengths  # noqa: E402
from rdsr_model.gvs.description import load_description  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.gvs.sampling import ShapeSampler  # noqa: E402
from rdsr_model.gvs.scene import Scene  # noqa: E402
from rdsr_model.gvs.solver import SolverOptions, StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.gvs.strain_presets import FULL, PAPER  # noqa: E402
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402

CAPS = (0.25, 0.5, 1.0, 2.0, 4.0)


def cases(model: RobotModel, count: int, hard: bool, rng: np.random.Generator) -> list:
    """Return (rod lengths, gravity, tip wrench) cases."""
    out = []
    for _ in range(count):
        if hard:
            arcs = [(rng.uniform(0.155, 0.165), np.deg2rad(rng.uniform(0.0, 90.0)),
                     rng.uniform(0.0, 2 * np.pi)) for _ in range(2)]
            direction = rng.standard_normal(3)
            force = 300 * GRAM_FORCE * direction / np.linalg.norm(direction)
            out.append((arc_rod_lengths(model, arcs), (0.0, 0.0, -9.81),
                        np.concatenate([force, np.zeros(3)])))
        else:
            arcs = [(rng.uniform(0.155, 0.165), np.deg2rad(rng.uniform(0.0, 40.0)),
                     rng.uniform(0.0, 2 * np.pi)) for _ in range(2)]
            out.append((arc_rod_lengths(model, arcs), (9.81, 0.0, 0.0),
                        np.array([200 * GRAM_FORCE, 0, 0, 0, 0, 0])))
    return out


def run(model: RobotModel, case_list: list, cap: float) -> list[dict]:
    """Solve every case cold with the cap; return time, work, tip and stability of each."""
    sampler = ShapeSampler(model, 2)
    out = []
    for lengths, gravity, wrench in case_list:
        problem = StaticsProblem(model, Scene(gravity=gravity, tip_wrench=wrench))
        solver = StaticsSolver(problem, SolverOptions(max_step=cap))
        started = time.perf_counter()
        result = solver.solve(lengths)
        elapsed = time.perf_counter() - started
        row = dict(time=elapsed, converged=result.converged, iterations=result.iterations,
                   jacobians=result.jacobian_evaluations, steps=result.continuation_steps)
        if result.converged:
            row['tip'] = sampler.poses(result.q)[1][:3, 3]
            row['stable'] = stability(problem, result.x, lengths).stable
        out.append(row)
    return out


def table(title: str, model: RobotModel, case_list: list) -> None:
    """Print one set's table: a row per cap."""
    run(model, case_list[:3], CAPS[0])        # compile and warm the caches
    rows = {cap: run(model, case_list, cap) for cap in CAPS}
    reference = rows[CAPS[0]]
    base = float(np.median([r['time'] for r in rows[0.5]]))
    print(f'\n**{title}** ({len(case_list)} cold solves, {model.dof} DOF)\n')
    print('| max_step | median | p95 | vs 0.5 | iterations (mean) | Jacobians (mean) | '
          'load steps (mean) | failed | unstable | largest tip distance to cap '
          f'{CAPS[0]:g} |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for cap, results in rows.items():
        times = 1e3 * np.array([r['time'] for r in results])
        apart = [np.linalg.norm(r['tip'] - ref['tip']) for r, ref in zip(results, reference)
                 if r['converged'] and ref['converged']]
        print(f'| {cap:g} | {np.median(times):.2f} ms | {np.percentile(times, 95):.2f} ms | '
              f'{base / np.median(times) * 1e3:.2f}x | '
              f'{np.mean([r["iterations"] for r in results]):.1f} | '
              f'{np.mean([r["jacobians"] for r in results]):.1f} | '
              f'{np.mean([r["steps"] for r in results]):.1f} | '
              f'{sum(not r["converged"] for r in results)} | '
              f'{sum(r["converged"] and not r["stable"] for r in results)} | '
              f'{1e3 * max(apart):.3g} mm |')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--cold', type=int, default=100, help='cases of each paper set')
    parser.add_argument('--full', type=int, default=30, help='hard cases on the full strains')
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    description = load_description(config_path('rdsr_two_module.yaml'))
    paper, full = RobotModel(PAPER.apply(description)), RobotModel(FULL.apply(description))
    table('hanging, 200 gf along gravity (the benchmark\'s cold set), paper strains', paper,
          cases(paper, args.cold, False, rng))
    hard = cases(paper, args.cold, True, rng)
    table('horizontal, bent up to 90 degrees, 300 gf in a random direction, paper strains',
          paper, hard)
    table('the same, full strains', full, hard[:args.full])


if __name__ == '__main__':
    main()
