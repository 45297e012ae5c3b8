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
Side by side with other tools, in one run (prints figures; not a test).

The one-module cantilever with free rods (stiffness only) under 100-400 gf transverse tip
loads, no gravity, against the closed-form (shooting) inextensible elastica:
(a) ours, analytic Jacobian, cold from straight, bending orders 1-3 (inextensible strains);
(b) scipy.optimize.root(method='hybr') with a finite-difference Jacobian on our residual
    (the paper's fsolve approach), same problem and tolerance;
(c) PyElastica (PyPI ``pyelastica``), a Cosserat rod with the same EI and GJ (axial and
    shear stiffness raised to approach inextensibility), settled by damped dynamics.
Each tool's time is reported with the tip error it reached; the PyElastica ratio is taken
against our cheapest setting that is at least as accurate. Needs ``pip install -e .[study]``.

Usage: ``taskset -c 0 python benchmarks/compare_tools.py``
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import root  # noqa: E402

from rdsr_model.maths.closed_forms import elastica_tip  # noqa: E402
from rdsr_model.gvs.description import load_description  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402
from rdsr_model.gvs.scene import Scene  # noqa: E402
from rdsr_model.gvs.sampling import ShapeSampler  # noqa: E402
from rdsr_model.gvs.solver import StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402

LOADS_GF = (100, 200, 300, 400)


def one_module(order: int) -> RobotModel:
    overrides = [f'robot.links.module_1.strains={{bend_y: {order}, bend_z: {order}}}']
    return RobotModel(load_description(config_path('rdsr_one_module.yaml'), overrides))


def best_time(fn, repeats: int = 7) -> tuple[float, object]:
    out, best = None, np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def ours(order: int, force: np.ndarray) -> tuple[float, np.ndarray, StaticsProblem]:
    model = one_module(order)
    problem = StaticsProblem(model, Scene(gravity=[0, 0, 0], tip_wrench=np.r_[force, 0, 0, 0]))
    solver = StaticsSolver(problem)
    solver.solve([])
    seconds, result = best_time(lambda: solver.solve([]).require())
    return seconds, ShapeSampler(model, 2).poses(result.q)[1][:3, 3], problem


def fd_baseline(problem: StaticsProblem) -> tuple[float, np.ndarray]:
    def fun(x):
        return problem.residual(x, np.zeros(0)) / problem.row_scale
    seconds, sol = best_time(lambda: root(fun, np.zeros(problem.size), method='hybr',
                                          options={'xtol': 1e-10}))
    return seconds, ShapeSampler(problem.model, 2).poses(sol.x)[1][:3, 3]


def pyelastica(force: np.ndarray, sigma: np.ndarray, n_elem: int) -> tuple[float, np.ndarray]:
    import elastica as ea

    class Simulator(ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.Damping):
        pass

    length, radius, line_density = 0.160, 0.021, 0.957
    dt = 2e-5 * 40 / n_elem
    final_time = 0.8               # settled: 1.0 s changes the tip by < 1 um
    sim = Simulator()
    rod = ea.CosseratRod.straight_rod(
        n_elem, np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), length,
        radius, line_density / (np.pi * radius**2), youngs_modulus=1e5, shear_modulus=1e5 / 3)
    rod.bend_matrix[:] = np.diag([sigma[1, 1], sigma[2, 2], sigma[0, 0]])[:, :, None]
    rod.shear_matrix[:] = np.diag([30 * sigma[3, 3]] * 3)[:, :, None]
    sim.append(rod)
    sim.constrain(rod).using(ea.OneEndFixedBC, constrained_position_idx=(0,),
                             constrained_director_idx=(0,))
    sim.add_forcing_to(rod).using(ea.EndpointForces, np.zeros(3), force, ramp_up_time=0.2)
    sim.dampen(rod).using(ea.AnalyticalLinearDamper, damping_constant=0.2, time_step=dt)
    sim.finalize()
    t0 = time.perf_counter()
    ea.integrate(ea.PositionVerlet(), sim, final_time, int(round(final_time / dt)),
                 progress_bar=False)
    return time.perf_counter() - t0, rod.position_collection[:, -1].copy()


def main() -> None:
    sigma = one_module(3).screw_stiffness(0)
    pyelastica(np.array([0.0, 0.0, -GRAM_FORCE]), sigma, 10)    # compile PyElastica's kernels
    print('one-module cantilever, free rods, transverse tip load; errors against the '
          'closed-form elastica')
    print('load | ours b1 / b2 / b3: ms (tip error mm) | FD hybr: ms (mm) | '
          'PyElastica n=40 / n=80: s (mm) | ours b3 vs FD | PyElastica n=80 vs ours')
    ratios_fd, ratios_pe = [], []
    for grams in LOADS_GF:
        force = np.array([0.0, 0.0, -grams * GRAM_FORCE])
        reference = elastica_tip(sigma[1, 1], sigma[0, 0], 0.160, force)
        mine = {}
        for order in (1, 2, 3):
            seconds, tip, problem = ours(order, force)
            mine[order] = (seconds, 1e3 * np.linalg.norm(tip - reference))
        fd_s, fd_tip = fd_baseline(problem)
        fd_err = 1e3 * np.linalg.norm(fd_tip - reference)
        pe = {n: pyelastica(force, sigma, n) for n in (40, 80)}
        pe_err = {n: 1e3 * np.linalg.norm(tip - reference) for n, (_, tip) in pe.items()}
        matched = min((s for s, err in mine.values() if err <= pe_err[80]), default=mine[3][0])
        ratios_fd.append(fd_s / mine[3][0])
        ratios_pe.append(pe[80][0] / matched)
        cells = ' / '.join(f'{1e3 * s:.2f} ({e:.3g})' for s, e in mine.values())
        print(f'{grams} gf | {cells} | {1e3 * fd_s:.2f} ({fd_err:.3g}) | '
              f'{pe[40][0]:.2f} ({pe_err[40]:.3g}) / {pe[80][0]:.2f} ({pe_err[80]:.3g}) | '
              f'{ratios_fd[-1]:.1f}x | {ratios_pe[-1]:.0f}x')
    print(f'median speed-up: {np.median(ratios_fd):.1f}x over the FD baseline [target >= 10x], '
          f'{np.median(ratios_pe):.0f}x over PyElastica at matched accuracy [target >= 1e4x]')


if __name__ == '__main__':
    main()
