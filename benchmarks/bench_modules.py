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
Warm-solve cost against the number of modules: 1, 2, 4 and 8 (prints a table, draws a plot).

Each robot repeats the bundled module (paper strains, 9 DOF a module) with a connector
between modules, three rods ending at each module's tip, each module's set turned 60 degrees
from the last. It hangs under gravity with a 200 gf tip load; the command is every module
bent 10 degrees and moving by up to 1 mm per rod per step. Per robot: DOF, the median warm
solve, one residual and one Jacobian evaluation, the rod Hessian alone, and the time per DOF.

Run on one core:
``taskset -c 0 python benchmarks/bench_modules.py [--plot doc/images/modules.png]``.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import copy  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
import timeit  # noqa: E402

import numpy as np  # noqa: E402

from rdsr_model.gvs.configurations import arc_rod_lengths  # noqa: E402
from rdsr_model.gvs.description import parse_description  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.gvs.scene import Scene  # noqa: E402
from rdsr_model.gvs.solver import StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.gvs.yaml_config import read_yaml  # noqa: E402
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402

MODULES = (1, 2, 4, 8)


def description(modules: int):
    """Return a description with ``modules`` copies of the bundled module."""
    data = read_yaml(config_path('rdsr_two_module.yaml'))
    module, connector = data['robot']['links'][0], data['robot']['links'][1]
    links, reach = [], 0.0
    for k in range(modules):
        link = copy.deepcopy(module)
        reach += link['length'] + (connector['length'] if k else 0.0)
        link['name'] = f'module_{k + 1}'
        link['rods']['rest_length'] = round(reach, 6)
        link['rods']['angle_offset'] = (k % 6) * math.pi / 3
        if k:
            links.append(dict(copy.deepcopy(connector), name=f'connector_{k}'))
        links.append(link)
    data['robot']['links'] = links
    data['robot']['name'] = f'rdsr_{modules}_module'
    return parse_description(data)


def measure(modules: int, steps: int, rng: np.random.Generator) -> dict:
    """Return the timings of one robot."""
    model = RobotModel(description(modules))
    scene = Scene(gravity=[9.81, 0, 0], tip_wrench=[200 * GRAM_FORCE, 0, 0, 0, 0, 0])
    problem = StaticsProblem(model, scene)
    solver = StaticsSolver(problem)
    arcs = [(0.160, np.deg2rad(10.0), k * 1.3) for k in range(modules)]
    start = arc_rod_lengths(model, arcs)
    walk = np.cumsum(rng.uniform(-1e-3, 1e-3, size=(steps, start.size)), axis=0)
    commands = start + 0.01 * np.tanh(walk / 0.01)
    last = solver.solve(commands[0]).require()
    times = []
    for lengths in commands[1:]:
        started = time.perf_counter()
        last = solver.solve(lengths, last).require()
        times.append(time.perf_counter() - started)
    x, lengths = last.x, commands[-1]
    cache = model.rod_paths.lengths_and_jacobian(last.q)[2]
    forces = x[problem.dof:]

    def best(call) -> float:
        return min(timeit.repeat(call, number=50, repeat=5)) / 50

    return dict(modules=modules, dof=model.dof, warm=float(np.median(times)),
                residual=best(lambda: problem.residual(x, lengths)),
                jacobian=best(lambda: problem.evaluate(x, lengths)),
                hessian=best(lambda: model.rod_paths.force_hessian(forces, cache)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--steps', type=int, default=100)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--plot', help='PNG of time against DOF')
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    measure(1, 5, rng)           # compile and warm the caches
    rows = [measure(m, args.steps, rng) for m in MODULES]
    print('| modules | DOF | warm solve | per DOF | residual | Jacobian | rod Hessian |')
    print('|---|---|---|---|---|---|---|')
    for r in rows:
        print(f"| {r['modules']} | {r['dof']} | {1e3 * r['warm']:.2f} ms | "
              f"{1e6 * r['warm'] / r['dof']:.1f} us | {1e6 * r['residual']:.0f} us | "
              f"{1e6 * r['jacobian']:.0f} us | {1e6 * r['hessian']:.1f} us |")
    dof = np.array([r['dof'] for r in rows], dtype=float)
    for key in ('warm', 'residual', 'jacobian', 'hessian'):
        slope = np.polyfit(np.log(dof[1:]), np.log([r[key] for r in rows[1:]]), 1)[0]
        print(f'{key}: grows as DOF^{slope:.2f} from 2 to 8 modules')
    if args.plot:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5.5, 4))
        for key, label in (('warm', 'warm solve'), ('jacobian', 'residual and Jacobian'),
                           ('residual', 'residual'), ('hessian', 'rod Hessian')):
            ax.loglog(dof, [1e3 * r[key] for r in rows], 'o-', label=label)
        ax.set_xlabel('DOF (1, 2, 4, 8 modules, paper strains)')
        ax.set_ylabel('time (ms)')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f'plot: {args.plot}')


if __name__ == '__main__':
    main()
