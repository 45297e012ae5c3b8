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
Inverse statics benchmark: warm and cold solve times against a baseline (markdown; not a test).

Two-module robot, hanging under gravity with a 200 gf tip force, on the paper's strains (18
DOF) or ``--strains`` another preset.

- warm: the target moves 1 mm per step around a circle of 30 mm radius through a reachable
  point; each solve starts from the last answer and stays close to it (the reference).
- cold: random reachable targets (forward solves of random arc configurations), each solved
  with no earlier answer, from the straight robot (start and reference: the rest lengths).

Baseline, in the same run, on the same targets: scipy ``minimize`` (SLSQP) on the same
objective, tip constraint and limits, with finite-difference gradients over whole forward
solves (each warm from the last solve). Times are medians and 95th percentiles of
``solve_time_s`` (ours) and wall time (baseline); the ratio is baseline / ours. The targets
are warm <= 2 ms and cold <= 20 ms (median). What the strains cost: the answers' rod lengths
are solved on the full strains (the robot as it is), and the column "full-model tip error"
says how far that tip lands from the target.

Run on one core: ``taskset -c 0 python benchmarks/bench_inverse.py``.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

from rdsr_model.gvs.checks import stability  # noqa: E402
from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs  # noqa: E402
from rdsr_model.gvs.description import load_description  # noqa: E402
from rdsr_model.inverse.statics import InverseStatics  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.gvs.sampling import ShapeSampler  # noqa: E402
from rdsr_model.gvs.scene import Scene  # noqa: E402
from rdsr_model.gvs.solver import StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.gvs.strain_presets import FULL, PRESETS, ladder_of  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402

HANGING = (9.81, 0.0, 0.0)
WRENCH = np.array([0.0, 0.0, -0.2 * 9.81, 0.0, 0.0, 0.0])
RADIUS = 0.03          # m, of the warm circle
STEP = 1e-3            # m per warm step


class Baseline:
    """SLSQP with finite differences over whole forward solves, each warm from the last."""

    def __init__(self, inverse: InverseStatics):
        self.inverse = inverse
        self.last = None
        self.solves = 0

    def forward(self, lengths):
        result = self.inverse.solver.solve(lengths, self.last)
        self.solves += 1
        if not result.converged:
            return None
        self.last = result
        return self.inverse.kinematics.pose_and_jacobian(result.q)[0][:3, 3], result.x[-6:]

    def solve(self, target, start, reference):
        opts = self.inverse.options

        def objective(lengths):
            answer = self.forward(lengths)
            forces = answer[1] if answer is not None else np.full(6, 1e3)
            return (np.sum(((lengths - reference) / opts.length_scale) ** 2)
                    + opts.force_weight * np.sum((forces / opts.force_scale) ** 2))

        def tip(lengths):
            answer = self.forward(lengths)
            return (answer[0] - target) / opts.length_scale if answer is not None else np.full(
                3, 1e3)

        def force(lengths):
            answer = self.forward(lengths)
            return opts.max_rod_force - np.abs(answer[1]) if answer is not None else -np.ones(6)

        started = time.perf_counter()
        out = minimize(objective, start, method='SLSQP',
                       bounds=list(zip(self.inverse.low, self.inverse.high)),
                       constraints=[{'type': 'eq', 'fun': tip}, {'type': 'ineq', 'fun': force}],
                       options={'ftol': 1e-12, 'maxiter': 200, 'eps': 1e-7})
        elapsed = time.perf_counter() - started
        reached = self.forward(out.x)
        error = np.linalg.norm(reached[0] - target) if reached is not None else np.inf
        return elapsed, error, out.nit, objective(out.x), out.x


def witness(model, inverse, rng):
    """
    Return the tip of a random arc configuration within the limits (a reachable target).

    Reachable means at a stable equilibrium: on the richer strains some random commands hang
    the robot at an unstable one (pushed rods), which the robot cannot hold.
    """
    while True:
        lengths = arc_rod_lengths(model, random_arcs(model, rng))
        if np.any(lengths < inverse.low) or np.any(lengths > inverse.high):
            continue
        result = inverse.solver.solve(lengths)
        if (result.converged and np.max(np.abs(result.x[-6:])) <= inverse.options.max_rod_force
                and stability(inverse.problem, result.x, lengths).stable):
            return inverse.kinematics.pose_and_jacobian(result.q)[0][:3, 3]


def fresh(inverse):
    """Forget the last answer: the next solve is cold."""
    inverse.last, inverse._answer = None, None


def stats(values):
    values = np.asarray(values)
    return 1e3 * np.median(values), 1e3 * np.percentile(values, 95)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--cold', type=int, default=40, help='cold targets')
    parser.add_argument('--baseline-cold', type=int, default=10, help='of them, for SLSQP')
    parser.add_argument('--baseline-warm', type=int, default=40, help='warm steps for SLSQP')
    parser.add_argument('--strains', default='paper',
                        choices=[p for p in PRESETS if p not in ('auto', 'custom')])
    args = parser.parse_args()
    description = load_description(config_path('rdsr_two_module.yaml'))
    model = RobotModel(ladder_of(args.strains)[0].apply(description))
    inverse = InverseStatics(model, HANGING)
    inverse.set_tip_wrench(WRENCH)
    rng = np.random.default_rng(1)
    rest = inverse.problem.rest_lengths
    inverse.solve(witness(model, inverse, rng))      # compiles the kernels; not timed

    # Warm: a circle through a reachable point, 1 mm a step.
    centre = witness(model, inverse, rng)
    steps = int(round(2 * np.pi * RADIUS / STEP))
    angles = np.linspace(0.0, 2 * np.pi, steps + 1)
    circle = centre + RADIUS * np.stack([np.zeros_like(angles), np.cos(angles) - 1.0,
                                         np.sin(angles)], axis=1)
    fresh(inverse)
    first = inverse.solve(circle[0])
    warm = []
    lengths = first.lengths
    for point in circle[1:]:
        answer = inverse.solve(point, reference=lengths)
        assert answer.reachable, answer.reason
        warm.append(answer)
        lengths = answer.lengths
    baseline = Baseline(inverse)
    base_warm, lengths = [], first.lengths
    for point in circle[1:args.baseline_warm + 1]:
        base_warm.append(baseline.solve(point, lengths, lengths))
        lengths = base_warm[-1][4]

    # Cold: random reachable targets, from the straight robot.
    targets = [witness(model, inverse, rng) for _ in range(args.cold)]
    cold = []
    for point in targets:
        fresh(inverse)
        cold.append(inverse.solve(point, reference=rest, start=rest))
    base_cold = []
    for point in targets[:args.baseline_cold]:
        baseline.last = None
        base_cold.append(baseline.solve(point, rest, rest))

    truth = RobotModel(FULL.apply(description))
    robot = StaticsSolver(StaticsProblem(truth, Scene(gravity=HANGING, tip_wrench=WRENCH,
                                                      rod_compliance=True)))
    sampler = ShapeSampler(truth, 2)

    def landed(answers, points) -> str:
        """Return the full-strain robot's tip distance to the target (mm), median / max."""
        apart = [np.linalg.norm(sampler.poses(robot.solve(a.lengths).require().q)[1][:3, 3] - p)
                 for a, p in zip(answers, points) if a.reachable]
        return f'{1e3 * np.median(apart):.3g} / {1e3 * np.max(apart):.3g}'

    print(f'\n{args.strains} strains, {model.dof} DOF\n')
    print('| case | method | median ms | p95 ms | median iterations | max tip error mm | '
          'reached | median ratio | full-model tip error mm, median / max |')
    print('|---|---|---|---|---|---|---|---|---|')
    for case, ours, base, points, target in (
            ('warm (1 mm steps)', warm, base_warm, circle[1:], 2.0),
            ('cold (from straight)', cold, base_cold, targets, 20.0)):
        ours_med, ours_p95 = stats([a.solve_time_s for a in ours])
        base_med, base_p95 = stats([b[0] for b in base])
        reached = sum(a.reachable for a in ours)
        print(f'| {case} | inverse statics (SQP, IFT) | {ours_med:.2f} | {ours_p95:.2f} | '
              f'{np.median([a.iterations for a in ours]):.0f} | '
              f'{1e3 * max(a.position_error for a in ours):.2e} | {reached}/{len(ours)} | 1 | '
              f'{landed(ours, points)} |')
        within = sum(b[1] <= 1e-5 for b in base)
        print(f'| {case} | SLSQP, finite differences | {base_med:.2f} | {base_p95:.2f} | '
              f'{np.median([b[2] for b in base]):.0f} | {1e3 * max(b[1] for b in base):.2e} | '
              f'{within}/{len(base)} | {base_med / ours_med:.1f} | |')
        print(f'| {case} | target | {target:g} | | | | | | |')
    gaps = [(b[3] - a.objective) / a.objective for a, b in zip(cold, base_cold)]
    print(f'\ncold: objective of SLSQP relative to ours, median {np.median(gaps):+.2g}, '
          f'range [{min(gaps):+.2g}, {max(gaps):+.2g}] (0: the same minimum; > 0: ours is '
          f'lower); baseline forward solves: {baseline.solves}')


if __name__ == '__main__':
    main()
