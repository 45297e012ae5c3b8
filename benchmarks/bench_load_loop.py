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
Latency of the sensing loop on real rclpy: measured sensors -> estimator -> model (a benchmark).

The estimator node and the model node run in their own processes, as with ``ros2 run``, the
model node remapped to take the estimate as its load (``-r tip_wrench:=tip_wrench/estimated``).
This driver holds the robot at a bent command (``rod_lengths`` at ``--command-rate``) and
publishes the sensor lengths a hanging robot (full strains) reads under a tip load that steps
between 0 and ``--step-force`` along +z every second, with 0.1 mm noise, at ``--rate``.
It times:

- the estimator: each measurement's send time to its ``tip_wrench/estimated``;
- the loop: a load step's first measurement to the first ``tip_pose`` of the model node that
  is nearer the new load's tip than the old one's. That is the estimator's latency, the wait
  for the next command, and the model node's own latency.

Everything runs in a private network namespace with only loopback; needs root (``unshare -n``).

Usage: ``python benchmarks/bench_load_loop.py [--rate 200] [--command-rate 100] [--seconds 10]
[--modulus-std 0.2]``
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

COMMAND = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])   # the S shape
HANGING = (9.81, 0.0, 0.0)
NOISE = 1e-4            # m, sensor noise
HOLD_S = 1.0            # each load is held this long


def truth(step_force: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Return the sensor lengths and the tips of the full-strain robot at both loads."""
    from rdsr_model.gvs.description import load_description
    from rdsr_model.gvs.model import RobotModel
    from rdsr_model.gvs.sampling import ShapeSampler, sensor_lengths
    from rdsr_model.gvs.scene import Scene
    from rdsr_model.gvs.solver import StaticsSolver
    from rdsr_model.gvs.statics import StaticsProblem
    from rdsr_model.gvs.strain_presets import FULL
    from rdsr_model.resources import config_path

    model = RobotModel(FULL.apply(load_description(config_path('rdsr_two_module.yaml'))))
    sensors, tips = [], []
    for force in (0.0, step_force):
        scene = Scene(gravity=HANGING, tip_wrench=[0.0, 0.0, force, 0.0, 0.0, 0.0],
                      rod_compliance=True)      # the robot's rods stretch
        result = StaticsSolver(StaticsProblem(model, scene)).solve(COMMAND).require()
        sensors.append(sensor_lengths(model, result.q))
        tips.append(ShapeSampler(model, 2).poses(result.q)[1][:3, 3])
    return sensors, tips


def run_inner(args) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from rdsr_model.cores import messages as msgs

    sensors, tips = truth(args.step_force)
    ros = ['--ros-args', '-p', 'gravity_enabled:=true']
    estimator_args = ['-p', f'strains:={args.strains}', '-p', f'modulus_std:={args.modulus_std}']
    model_args = ['-p', f'strains:={args.model_strains}', '-r', 'tip_wrench:=tip_wrench/estimated']
    nodes = [subprocess.Popen([sys.executable, '-m', f'rdsr_model.nodes.{name}', *ros, *extra],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for name, extra in (('estimator_node', estimator_args), ('model_node', model_args))]
    rclpy.init()
    node = rclpy.create_node('loop_driver')
    lock = threading.Lock()
    estimated: dict[int, int] = {}
    poses: list[tuple[int, np.ndarray]] = []
    callback_ms = {'rdsr_model: tip load': [], 'rdsr_model: statics': []}

    def on_estimate(msg):
        now = time.time_ns()
        with lock:
            estimated.setdefault(msgs.stamp_ns(msg), now)

    def on_pose(msg):
        now = time.time_ns()
        p = msg.pose.position
        with lock:
            poses.append((now, np.array([p.x, p.y, p.z])))

    def on_diagnostics(msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name in callback_ms and 'callback_time_ms' in values:
                with lock:
                    callback_ms[status.name].append(float(values['callback_time_ms']))

    node.create_subscription(WrenchStamped, 'tip_wrench/estimated', on_estimate, 1000)
    node.create_subscription(PoseStamped, 'tip_pose', on_pose, 1000)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 1000)
    commands = node.create_publisher(JointState, 'rod_lengths', 100)
    measured = node.create_publisher(JointState, 'pss_lengths/measured', 1000)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    factory = msgs.MessageFactory.for_rclpy()
    rods = [f'rod_{i}' for i in range(1, 7)]
    names = [f'S{i}' for i in range(1, 19)]
    rng = np.random.default_rng(3)

    def send(publisher, names, values):
        stamp = time.time_ns()
        publisher.publish(factory.new('sensor_msgs/msg/JointState', name=names,
                                      position=[float(v) for v in values],
                                      header=msgs.header(factory, stamp, '')))
        return stamp

    end = time.monotonic() + 60.0
    while (commands.get_subscription_count() < 2 or measured.get_subscription_count() < 1) \
            and time.monotonic() < end:
        time.sleep(0.05)
    for _ in range(20):          # warm up: compiled kernels, first solves and estimates
        send(commands, rods, COMMAND)
        send(measured, names, sensors[0])
        time.sleep(0.1)
    time.sleep(1.0)
    with lock:
        estimated.clear()
        poses.clear()
        for times in callback_ms.values():
            times.clear()
    gc.collect()
    gc.freeze()
    gc.disable()
    sent, steps = [], []
    start = time.perf_counter()
    period, command_every = 1.0 / args.rate, max(1, round(args.rate / args.command_rate))
    k = 0
    while k * period < args.seconds:
        delay = start + k * period - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        load = int(k * period / HOLD_S) % 2
        if k % command_every == 0:
            send(commands, rods, COMMAND)
        stamp = send(measured, names, sensors[load] + NOISE * rng.standard_normal(18))
        if k == 0 or load != int((k - 1) * period / HOLD_S) % 2:
            steps.append((stamp, load))
        sent.append(stamp)
        k += 1
    time.sleep(1.0)
    with lock:
        latency = np.array([estimated[s] - s for s in sent if s in estimated]) / 1e6
        lost = sum(1 for s in sent if s not in estimated)
        loop = []
        for stamp, load in steps[1:]:
            after = [(t, tip) for t, tip in poses if t > stamp]
            nearer = [t for t, tip in after if np.linalg.norm(tip - tips[load])
                      < np.linalg.norm(tip - tips[1 - load])]
            loop.append((nearer[0] - stamp) / 1e6 if nearer else None)
        compute = {name: np.array(times) for name, times in callback_ms.items()}
    stop(executor, node, nodes)
    reached = np.array([t for t in loop if t is not None])
    return {
        'measurements': len(sent), 'estimated': int(latency.size), 'without_estimate': lost,
        'estimate_p50_ms': float(np.percentile(latency, 50)) if latency.size else None,
        'estimate_p99_ms': float(np.percentile(latency, 99)) if latency.size else None,
        'steps': len(loop), 'steps_not_reached': sum(t is None for t in loop),
        'loop_p50_ms': float(np.percentile(reached, 50)) if reached.size else None,
        'loop_max_ms': float(reached.max()) if reached.size else None,
        'tip_apart_mm': float(1e3 * np.linalg.norm(tips[1] - tips[0])),
        **{f'{name.split(": ")[1].replace(" ", "_")}_callback_p50_ms':
           float(np.median(times)) if times.size else None for name, times in compute.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--rate', type=float, default=200.0, help='measurements per second')
    parser.add_argument('--command-rate', type=float, default=100.0,
                        help='rod-length commands per second')
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--step-force', type=float, default=1.0, help='N, along +z')
    parser.add_argument('--strains', default='medium', help="the estimator's strains")
    parser.add_argument('--modulus-std', type=float, default=0.2,
                        help="the estimator's modulus prior (0: the modulus taken as exact)")
    parser.add_argument('--model-strains', default='auto', help="the model node's strains")
    args = parser.parse_args()
    if inside():
        print(json.dumps(run_inner(args)))
        return
    r = run_inside(__file__, sys.argv[1:])
    print(f'measurements at {args.rate:g} Hz, commands at {args.command_rate:g} Hz for '
          f'{args.seconds:g} s; the load steps 0 <-> {args.step_force:g} N along +z every '
          f'{HOLD_S:g} s (tips {r["tip_apart_mm"]:.1f} mm apart); estimator strains '
          f'{args.strains}, model node strains {args.model_strains}')
    fmt = (lambda v: 'n/a' if v is None else f'{v:.2f}')
    print(f"estimator: {r['estimated']} of {r['measurements']} estimated; latency p50 "
          f"{fmt(r['estimate_p50_ms'])} ms, p99 {fmt(r['estimate_p99_ms'])} ms; callback p50 "
          f"{fmt(r['tip_load_callback_p50_ms'])} ms")
    print(f"loop: {r['steps'] - r['steps_not_reached']} of {r['steps']} load steps reached the "
          f"model's tip; step to tip p50 {fmt(r['loop_p50_ms'])} ms, max "
          f"{fmt(r['loop_max_ms'])} ms; model callback p50 {fmt(r['statics_callback_p50_ms'])} ms")


if __name__ == '__main__':
    main()
