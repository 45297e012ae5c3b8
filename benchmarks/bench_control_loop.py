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
The node cores' control loop over minutes of simulated time: lost cycles, holds, costs.

``NodeLoop`` (the simulated robot, sensor, estimator and controller cores, wired as
``sim.launch.py`` wires the nodes) at ``--rate`` Hz for ``--minutes`` of simulated time. The
robot is ``--modulus`` times stiffer than the nodes' model, 5 % heavier, on full strains, with
the sim node's default latency (10 ms) and noise; its tip load steps every 5 s to a new one of
0-300 gf in a random direction, and the target moves every ``--target-period`` s to the tip of
a random configuration. Printed (markdown): the ticks, the ticks that sent no command (lost
cycles), the ticks that held the last command and why, the controller's callback (median, p99,
max) and the ticks whose callback overran the period, the estimator's time per tick, and the
tip's error against the target over each target's last second. Not a test; run on one core:
``taskset -c 0 python benchmarks/bench_control_loop.py``.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import sys  # noqa: E402
from collections import Counter  # noqa: E402

import numpy as np  # noqa: E402

from rdsr_model.cores import messages as msgs  # noqa: E402
from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs  # noqa: E402
from rdsr_model.inverse.control import ControllerOptions  # noqa: E402
from rdsr_model.offline.node_loop import NodeLoop, TickRecord  # noqa: E402

START = 10**9       # ns


def targets(loop: NodeLoop, rng, count: int) -> list[np.ndarray]:
    """Return the unloaded truth's tips at ``count`` random configurations."""
    robot = loop.sim.robot
    tips = []
    for _ in range(count):
        lengths = arc_rod_lengths(robot.model, random_arcs(robot.model, rng))
        result = robot.solver.solve(lengths).require()
        tips.append(robot.kinematics.pose_and_jacobian(result.q)[0][:3, 3])
    return tips


def main() -> None:
    """Run the loop and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--minutes', type=float, default=10.0)
    parser.add_argument('--rate', type=float, default=100.0, help='Hz')
    parser.add_argument('--modulus', type=float, default=1.2,
                        help="the robot's body modulus over the model's")
    parser.add_argument('--target-period', type=float, default=10.0, help='s')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--no-modulus-feedback', action='store_true',
                        help="the controller solves with the description's moduli")
    parser.add_argument('--solve-budget', type=float, default=ControllerOptions.solve_budget,
                        help="s of inverse solve a tick (the controller's solve_budget)")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    loop = NodeLoop(sim={'modulus_scale': args.modulus, 'load_source': 'random_steps',
                         'seed': args.seed}, rate_hz=args.rate,
                    controller={'use_modulus_feedback': not args.no_modulus_feedback,
                                'solve_budget': args.solve_budget})
    count = int(np.ceil(60.0 * args.minutes / args.target_period))
    goals = targets(loop, rng, count)
    record, stamp, errors = TickRecord(), START, []
    reasons: Counter = Counter()
    for i, goal in enumerate(goals):
        loop.controller.on_target(msgs.pose_stamped(loop.factory, stamp, 'base_link',
                                                    np.block([[np.eye(3), goal[:, None]],
                                                              [np.zeros((1, 3)), 1.0]])))
        begin = len(record.time)
        stamp = loop.run(stamp, args.target_period, record)
        step = loop.controller.last_step
        if step is not None and (step.held or not step.reachable):
            reasons[step.reason.split(':')[0]] += 1
        last = np.array(record.tip[begin:][-int(args.rate):])
        errors.append(float(np.linalg.norm(last.mean(axis=0) - goal)))
        print(f'{(i + 1) * args.target_period / 60:.1f} of {args.minutes:g} min', file=sys.stderr)
    r = record.arrays()
    period = 1.0 / args.rate
    counts = loop.controller.counts
    cost, estimating = 1e3 * r['controller_s'], 1e3 * r['estimator_s']
    print(f'| simulated | ticks | lost (no command) | held | controller callback p50 / p99 / '
          f'max (ms) | over {1e3 * period:g} ms | estimator per tick p50 / p99 (ms) | '
          'target error at the end: median / max (mm) | targets not tracking at the end |')
    print('|---|---|---|---|---|---|---|---|---|')
    print(f'| {args.minutes:g} min at {args.rate:g} Hz, modulus x{args.modulus:g} | '
          f'{r["time"].size} | {int(np.sum(~r["commanded"]))} | {counts["held"]} | '
          f'{np.median(cost):.2f} / {np.percentile(cost, 99):.2f} / {cost.max():.1f} | '
          f'{int(np.sum(r["controller_s"] > period))} | {np.median(estimating):.2f} / '
          f'{np.percentile(estimating, 99):.2f} | {1e3 * np.median(errors):.3f} / '
          f'{1e3 * max(errors):.2f} | {sum(reasons.values())} '
          f'({", ".join(f"{n} {k}" for k, n in reasons.items()) or "none"}) |')


if __name__ == '__main__':
    main()
