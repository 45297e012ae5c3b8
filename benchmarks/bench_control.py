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
Closed-loop tip control against a robot that is not the model (prints markdown; not a test).

The loop of ``offline/closed_loop.py`` at 100 Hz: the robot has FULL strains and a body
modulus 10 % or 20 % above (or below, ``--errors``) the model's, rods as springs, and an
external tip load the controller is not told; its sensors have 0.1 mm of noise and its rod
forces 0.05 N (``--no-rod-forces``: not measured). The controller solves with the estimated
moduli (``--no-modulus-feedback``: the description's). The estimator and the controller run on
the node defaults (``medium`` strains).

- Set-points: ``--targets`` reachable targets (the robot's own tip at a random configuration
  under its load), each under a new load of 0-300 gf in a random direction, held ``--hold``
  s; the steady-state error is the distance from the target of the robot's mean tip over the
  hold's last 0.6 s, over the set-points the controller was tracking then (the others, held
  or aiming at the nearest reachable point, are counted with their reason). Open loop: the
  inverse statics alone (the load unknown to it: none) commands the robot once.
- Tracking: a circle of 60 mm diameter across the hanging axis at 0.1 and 0.5 Hz under one
  unknown load, two turns after a 2 s start on its first point; RMSE and maximum of the
  robot's tip against the reference over the second turn, closed and open loop.
- Timing: the controller's tick (inverse statics and limits) and the estimate before it
  (the measurement-to-command latency of the loop, offline: both, one after the other). The
  loop's clock does not count them, unless ``--real-time``: then a command takes effect its
  tick's computing time late, and ticks behind a long one are lost (counted). ``--solve-budget``
  sets the controller's (``inf``: every solve in one tick, however long).

``--plot FILE`` draws the 0.1 Hz circle at the largest modulus error (target, open loop,
closed loop). Run on one core: ``taskset -c 0 python benchmarks/bench_control.py``.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402

import numpy as np  # noqa: E402

from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs  # noqa: E402
from rdsr_model.inverse.control import ControllerOptions  # noqa: E402
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402
from rdsr_model.offline.closed_loop import LOST, ClosedLoop, LoopOptions  # noqa: E402

SETTLED = 0.6       # s: the end of a hold the steady state is taken over
DIAMETER = 0.06     # m, of the tracked circle
FREQUENCIES = (0.1, 0.5)
START = 2.0         # s on the circle's first point before it moves


def random_load(rng) -> np.ndarray:
    """Return a force of 0-300 gf in a random direction (N)."""
    direction = rng.standard_normal(3)
    return direction / np.linalg.norm(direction) * rng.uniform(0.0, 300.0) * GRAM_FORCE


def reachable_target(loop: ClosedLoop, rng, load) -> np.ndarray:
    """Return the robot's own tip at a random configuration under ``load``."""
    loop.truth.problem.set_tip_wrench(np.r_[load, np.zeros(3)])
    result = loop.truth.solve(arc_rod_lengths(loop.robot.model, random_arcs(loop.robot.model,
                                                                            rng)))
    return loop.robot.kinematics.pose_and_jacobian(result.require().q)[0][:3, 3]


def set_points(options: LoopOptions, targets: int, hold: float) -> dict:
    """Run the set-points; return the steady-state errors (m), open and closed, and timing."""
    loop = ClosedLoop(options)
    rng = np.random.default_rng(options.seed + 100)
    closed, open_loop, ticks, estimates, held, lost = [], [], [], [], [], 0
    settled = int(SETTLED * options.rate_hz)
    for _ in range(targets):
        load = random_load(rng)
        target = reachable_target(loop, rng, load)
        record = loop.run(lambda stamp: target, lambda stamp: load, hold).arrays()
        closed.append(np.linalg.norm(record['tip'][-settled:].mean(axis=0) - target))
        tip = loop.open_loop_tip(target, load)
        open_loop.append(np.nan if tip is None else np.linalg.norm(tip - target))
        reasons = {why.split(':')[0] for why in record['reason'][-settled:]
                   if not why.startswith('tracking') and why != LOST}
        held.append('; '.join(sorted(reasons)) or None)
        ran = record['reason'] != LOST
        lost += int(np.sum(~ran))
        ticks += record['controller_s'][ran].tolist()
        estimates += record['estimator_s'][ran].tolist()
    return dict(closed=np.array(closed), open=np.array(open_loop), ticks=np.array(ticks),
                estimates=np.array(estimates), held=held, lost=lost)


def circle(loop: ClosedLoop, frequency: float):
    """Return the reference of the circle at a stamp (ns), and its centre."""
    rest = loop.robot.state.tip
    centre = rest - np.array([0.01, 0.0, 0.0])
    radius = DIAMETER / 2

    def reference(stamp: int) -> np.ndarray:
        """Return the circle's point at ``stamp``."""
        t = max(0.0, stamp * 1e-9 - START)
        angle = 2 * np.pi * frequency * t
        return centre + radius * np.array([0.0, np.cos(angle), np.sin(angle)])
    return reference


def tracking(options: LoopOptions, frequency: float) -> dict:
    """Track the circle at ``frequency``; return the errors (m) of the second turn, and paths."""
    loop = ClosedLoop(options)
    rng = np.random.default_rng(options.seed + 200)
    load = random_load(rng)
    reference = circle(loop, frequency)
    turn = 1.0 / frequency
    record = loop.run(reference, lambda stamp: load, START + 2 * turn).arrays()
    second = record['time'] >= START + turn
    closed = np.linalg.norm(record['tip'][second] - record['reference'][second], axis=1)
    stride = max(1, int(round(options.rate_hz / (40 * frequency))))      # 40 points a turn
    references = record['reference'][second][::stride]
    opened = np.array([loop.open_loop_tip(p, load) for p in references])
    open_errors = np.linalg.norm(opened - references, axis=1)
    ran = record['reason'] != LOST
    return dict(closed=closed, open=open_errors, reference=record['reference'][second],
                tip=record['tip'][second], open_tip=opened, lost=int(np.sum(~ran)),
                ticks=record['controller_s'][ran], estimates=record['estimator_s'][ran])


def rms(values) -> float:
    """Return the root mean square."""
    return float(np.sqrt(np.mean(np.asarray(values)**2)))


def plot(path: str, run: dict, error: float) -> None:
    """Draw a tracked circle: the target, the open loop's tips and the closed loop's path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    ax.plot(1e3 * run['reference'][:, 1], 1e3 * run['reference'][:, 2], 'k-', lw=1,
            label='target')
    ax.plot(1e3 * run['open_tip'][:, 1], 1e3 * run['open_tip'][:, 2], 'o', ms=3,
            color='tab:red', label=f'open loop (RMSE {1e3 * rms(run["open"]):.1f} mm)')
    ax.plot(1e3 * run['tip'][:, 1], 1e3 * run['tip'][:, 2], '-', lw=1.2, color='tab:blue',
            label=f'closed loop (RMSE {1e3 * rms(run["closed"]):.2f} mm)')
    ax.set_xlabel('y (mm)')
    ax.set_ylabel('z (mm)')
    ax.set_aspect('equal')
    ax.set_title(f'60 mm circle at 0.1 Hz, robot modulus {100 * error:+.0f} %, unknown load')
    ax.legend(loc='upper right', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--targets', type=int, default=40)
    parser.add_argument('--hold', type=float, default=2.0, help='s at each set-point')
    parser.add_argument('--errors', type=float, nargs='+', default=[0.1, 0.2],
                        help="the robot's body modulus over the model's, less 1")
    parser.add_argument('--no-rod-forces', action='store_true')
    parser.add_argument('--no-modulus-feedback', action='store_true',
                        help="the controller solves with the description's moduli")
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--solve-budget', type=float, default=ControllerOptions.solve_budget,
                        help="s of inverse solve a tick (the controller's solve_budget; "
                             "inf: never pause)")
    parser.add_argument('--real-time', action='store_true',
                        help="the controller's computing time passes on the loop's clock: "
                             'its commands take effect that much later, and ticks are lost '
                             'behind a long one')
    parser.add_argument('--plot', help='PNG of the 0.1 Hz circle at the last modulus error')
    args = parser.parse_args()
    started = time.perf_counter()
    rods = None if args.no_rod_forces else 0.05
    print(f'\n### Closed-loop tip control ({args.targets} set-points of {args.hold:g} s; '
          f'rod forces {"not measured" if rods is None else "measured, 0.05 N"}'
          f'{"; in real time" if args.real_time else ""})\n')
    print('| modulus error | set-point error, closed (tracking): median / max (mm) | open loop: '
          'median / '
          'max (mm) | circle 0.1 Hz RMSE / max, closed (open) (mm) | circle 0.5 Hz RMSE / '
          'max, closed (open) (mm) | tick median / p99 (ms) | estimate + tick p99 (ms) | '
          'set-points not tracking at the end |' + (' ticks lost |' if args.real_time else ''))
    print('|---|---|---|---|---|---|---|---|' + ('---|' if args.real_time else ''))
    last = None
    for error in args.errors:
        options = LoopOptions(modulus_error=error, rod_force_noise=rods, seed=args.seed,
                              modulus_feedback=not args.no_modulus_feedback,
                              controller=ControllerOptions(solve_budget=args.solve_budget),
                              real_time=args.real_time)
        points = set_points(options, args.targets, args.hold)
        runs = {f: tracking(options, f) for f in FREQUENCIES}
        ticks = np.concatenate([points['ticks']] + [r['ticks'] for r in runs.values()])
        latency = np.concatenate([points['ticks'] + points['estimates']]
                                 + [r['ticks'] + r['estimates'] for r in runs.values()])
        acted = points['closed'][[why is None for why in points['held']]]
        cells = [f'{100 * error:+.0f} %',
                 f'{1e3 * np.median(acted):.3f} / {1e3 * acted.max():.3f}',
                 f'{1e3 * np.nanmedian(points["open"]):.2f} / '
                 f'{1e3 * np.nanmax(points["open"]):.2f}']
        for f in FREQUENCIES:
            r = runs[f]
            cells.append(f'{1e3 * rms(r["closed"]):.2f} / {1e3 * r["closed"].max():.2f} '
                         f'({1e3 * rms(r["open"]):.1f} / {1e3 * r["open"].max():.1f})')
        reasons = ', '.join(f'{n} {why}' for why, n in Counter(points['held']).items() if why)
        count = sum(why is not None for why in points['held'])
        cells += [f'{1e3 * np.median(ticks):.2f} / {1e3 * np.percentile(ticks, 99):.2f}',
                  f'{1e3 * np.percentile(latency, 99):.2f}',
                  f'{count}' + (f' ({reasons})' if reasons else '')]
        if args.real_time:
            lost = points['lost'] + sum(r['lost'] for r in runs.values())
            cells.append(f'{lost} of {len(ticks) + lost}')
        print('| ' + ' | '.join(cells) + ' |')
        last = (runs[0.1], error)
    if args.plot and last:
        plot(args.plot, *last)
    print(f'\nrun time {time.perf_counter() - started:.0f} s')


if __name__ == '__main__':
    main()
