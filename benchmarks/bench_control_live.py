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
The closed loop live on rclpy: measurement-to-command latency and lost cycles (a benchmark).

The simulated robot, the sensor, estimator and controller nodes run in their own processes,
as ``sim.launch.py`` starts them (the DAQ at ``--daq-rate``), with the controller reporting
every tick (``diagnostics_period`` 0). This driver sends a new set-point every
``--target-period`` seconds (tips of random unloaded commands) and records:

- per controller tick, from its status: ``feedback_age_ms``, the age of the sensed tip the
  command was computed from (its measurement's stamp to the tick: the DAQ sample, the sensor
  node, the estimate, the transport and the wait for the tick), and ``callback_time_ms``;
- the commands on ``rod_lengths`` against the ticks the controller's ``rate`` asks for
  (a cycle lost is a tick without a command, held ones included);
- the ground-truth tip against the set-point, once each has settled.

Everything runs in a private network namespace with only loopback; needs root (``unshare -n``).

Usage: ``python benchmarks/bench_control_live.py [--seconds 30] [--daq-rate 100]
[--target-period 5]``
"""

from __future__ import annotations

import argparse
import gc
import json
import subprocess
import sys
import threading
import time

import numpy as np
from loopback import inside, run_inside, stop

SETTLED_S = 2.0         # the last this many seconds of each set-point count as settled


def targets(count: int, seed: int) -> list[np.ndarray]:
    """Return tips of random paper configurations of the unloaded hanging robot."""
    from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs
    from rdsr_model.gvs.description import load_description
    from rdsr_model.gvs.model import RobotModel
    from rdsr_model.gvs.sampling import ShapeSampler
    from rdsr_model.gvs.scene import Scene
    from rdsr_model.gvs.solver import StaticsSolver
    from rdsr_model.gvs.statics import StaticsProblem
    from rdsr_model.gvs.strain_presets import LADDER
    from rdsr_model.resources import config_path

    model = RobotModel(LADDER[2].apply(load_description(config_path('rdsr_two_module.yaml'))))
    solver = StaticsSolver(StaticsProblem(model, Scene(gravity=(9.81, 0.0, 0.0))))
    sampler, rng, out = ShapeSampler(model, 2), np.random.default_rng(seed), []
    rest = solver.problem.rest_lengths
    while len(out) < count:
        lengths = arc_rod_lengths(model, random_arcs(model, rng))
        if np.all(np.abs(lengths / rest - 1.0) <= 0.06):
            result = solver.solve(lengths)
            if result.converged:
                out.append(sampler.poses(result.q)[1][:3, 3])
    return out


def run_inner(args) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped, PoseStamped
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from rdsr_model.cores import messages as msgs
    from rdsr_model.resources import config_path

    count = max(1, int(args.seconds // args.target_period))
    goals = targets(count, args.seed)
    launched = {'sim_node': ['-p', f'daq_rate:={args.daq_rate}'], 'sensor_node': [],
                'estimator_node': ['-p', 'publish_tf:=false'],
                'controller_node': ['-p', 'diagnostics_period:=0.0',
                                    '-p', f'rate:={args.rate}']}
    params = str(config_path('params.yaml'))        # as the launch file gives them
    nodes = [subprocess.Popen([sys.executable, '-m', f'rdsr_model.nodes.{name}', '--ros-args',
                               '--params-file', params, *extra],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for name, extra in launched.items()]
    rclpy.init()
    node = rclpy.create_node('control_driver')
    lock = threading.Lock()
    ticks, commands, truths = [], [], []

    def on_diagnostics(msg):
        for status in msg.status:
            if status.name != 'rdsr_model: control':
                continue
            values = {kv.key: kv.value for kv in status.values}
            if 'callback_time_ms' in values:
                age = values.get('feedback_age_ms', 'none')
                with lock:
                    ticks.append((float(values['callback_time_ms']),
                                  float(age) if age != 'none' else None))

    def on_command(msg):
        with lock:
            commands.append(msgs.stamp_ns(msg))

    def on_truth(msg):
        with lock:
            truths.append((time.monotonic(), np.array([msg.point.x, msg.point.y, msg.point.z])))

    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 1000)
    node.create_subscription(JointState, 'rod_lengths', on_command, 1000)
    node.create_subscription(PointStamped, 'tip/ground_truth', on_truth, 1000)
    publisher = node.create_publisher(PoseStamped, 'tip_pose/target', 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    factory = msgs.MessageFactory.for_rclpy()

    def send(goal):
        pose = np.eye(4)
        pose[:3, 3] = goal
        publisher.publish(msgs.pose_stamped(factory, time.time_ns(), 'base_link', pose))

    end = time.monotonic() + 90.0       # start-up: every node loads its compiled kernels
    while publisher.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.1)
    send(goals[0])
    time.sleep(args.target_period)      # the first set-point: warm-up, not counted
    with lock:
        ticks.clear()
        commands.clear()
        truths.clear()
    gc.collect()
    started, settled = time.monotonic(), []
    for k, goal in enumerate(goals):
        send(goal)
        hold_end = started + (k + 1) * args.target_period
        time.sleep(max(0.0, hold_end - time.monotonic()))
        with lock:
            last = [tip for t, tip in truths if t >= hold_end - SETTLED_S]
        settled.append(float(np.median([np.linalg.norm(tip - goal) for tip in last]))
                       if last else None)
    elapsed = time.monotonic() - started
    with lock:
        costs = np.array([c for c, _ in ticks])
        ages = np.array([a for _, a in ticks if a is not None])
        sent = len(commands)
    stop(executor, node, nodes)

    def percentiles(values):
        return ({f'p{q}': float(np.percentile(values, q)) for q in (50, 90, 99)}
                | {'max': float(values.max())}) if values.size else None

    errors = np.array([e for e in settled if e is not None])
    return {'seconds': elapsed, 'expected_ticks': int(round(elapsed * args.rate)),
            'commands': sent, 'ticks_reported': int(costs.size),
            'callback_ms': percentiles(costs), 'feedback_age_ms': percentiles(ages),
            'targets': len(goals), 'settled_error_mm': (
                {'median': float(1e3 * np.median(errors)), 'max': float(1e3 * errors.max())}
                if errors.size else None), 'over_period': int(np.sum(costs > 1e3 / args.rate))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=30.0)
    parser.add_argument('--daq-rate', type=float, default=100.0, help='the DAQ, samples/s')
    parser.add_argument('--rate', type=float, default=100.0, help="the controller's, Hz")
    parser.add_argument('--target-period', type=float, default=5.0, help='s per set-point')
    parser.add_argument('--seed', type=int, default=5)
    args = parser.parse_args()
    if inside():
        print(json.dumps(run_inner(args)))
        return
    r = run_inside(__file__, sys.argv[1:])
    if not r['ticks_reported'] or not r['commands']:
        sys.exit(f'the controller reported {r["ticks_reported"]} ticks and sent '
                 f'{r["commands"]} commands: nothing to measure')

    def row(values):
        return ' / '.join(f'{values[k]:.2f}' for k in ('p50', 'p90', 'p99', 'max'))

    print(f"{r['seconds']:.0f} s live, the DAQ at {args.daq_rate:g} Hz, the controller at "
          f"{args.rate:g} Hz, {r['targets']} set-points of {args.target_period:g} s\n")
    print('| measure | p50 / p90 / p99 / max |')
    print('|---|---|')
    print(f"| controller callback (ms) | {row(r['callback_ms'])} |")
    if r['feedback_age_ms']:
        print(f"| measurement to command (ms) | {row(r['feedback_age_ms'])} |")
    print(f"\ncommands {r['commands']} of {r['expected_ticks']} ticks; callbacks over the "
          f"period: {r['over_period']} of {r['ticks_reported']}")
    if r['settled_error_mm']:
        print(f"settled tip error against the set-point (last {SETTLED_S:g} s of each): "
              f"median {r['settled_error_mm']['median']:.3f} mm, max "
              f"{r['settled_error_mm']['max']:.3f} mm")


if __name__ == '__main__':
    main()
