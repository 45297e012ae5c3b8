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
Input-to-output latency of the model node on real rclpy, per executor (prints figures; not a test).

The model node runs in its own process, as with ``ros2 run``; this driver sends rod-length
commands at fixed rates (a slow trajectory, as from an actuation stack), stamps each with
its send time, and times the arrival of the last output of that command's set (the
predicted sensor lengths, published after the shape and the forces). Everything runs in a
private network namespace with only loopback, so no DDS traffic leaves the machine. Needs
root for ``unshare -n``.

Each node runs under each rclpy executor (its ``--executor``), and the same driver runs
against ``echo_node.py`` under that executor too: it answers without any work, the baseline
of what rclpy and DDS alone cost here. The driver spins on one fixed executor
(``--driver-executor``, single-threaded unless told). One repetition runs every executor
once, back to back, the order rotated from one repetition to the next so that a change of
load on the machine is spread over all of them. Targets: p99 <= 5 ms at 500 Hz, no losses.

Usage: ``python benchmarks/bench_node_latency.py [--rates 200 500] [--seconds 10]
[--repeats 3] [--executors single events] [--strains auto paper]``
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np
from loopback import inner_command, inside, stop

HERE = os.path.dirname(os.path.abspath(__file__))
EXECUTOR_NAMES = ('single', 'events')     # the nodes' --executor choices
ECHO = 'echo'


def cpu_seconds(pid: int) -> float:
    """User and system CPU time a process has used, all its threads (Linux /proc)."""
    fields = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_inner(rates: list[float], seconds: float, node_command: list[str],
              driver_executor: str) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    from rdsr_model.cores import messages as msgs
    from rdsr_model.gvs.configurations import arc_rod_lengths
    from rdsr_model.gvs.description import load_description
    from rdsr_model.gvs.model import RobotModel
    from rdsr_model.nodes.ros_glue import EXECUTORS, spin_executor
    from rdsr_model.resources import config_path

    node_proc = subprocess.Popen(node_command, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node('latency_driver')
    lock = threading.Lock()
    arrivals: dict[int, int] = {}
    callback_ms: list[float] = []
    failures: list[str] = []

    def on_predicted(msg):
        # The predicted sensor lengths are the last output of a command's set.
        now = time.time_ns()
        with lock:
            arrivals.setdefault(msgs.stamp_ns(msg), now)

    def on_diagnostics(msg):
        for status in msg.status:
            if status.name == 'rdsr_model: statics':
                values = {kv.key: kv.value for kv in status.values}
                with lock:
                    if msgs.diagnostic_level(status) == msgs.ERROR:
                        failures.append(status.message)
                    elif 'callback_time_ms' in values:
                        callback_ms.append(float(values['callback_time_ms']))

    node.create_subscription(JointState, 'pss_lengths/predicted', on_predicted, 1000)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 1000)
    publisher = node.create_publisher(JointState, 'rod_lengths', 1000)
    executor = EXECUTORS[driver_executor]()
    executor.add_node(node)
    spinner = threading.Thread(target=spin_executor, args=(executor,), daemon=True)
    spinner.start()
    factory = msgs.MessageFactory.for_rclpy()
    model = RobotModel(load_description(config_path('rdsr_two_module.yaml')))
    names = [rod.name for rod in model.rods]

    def command(t: float) -> np.ndarray:
        angle = np.deg2rad(20.0) * (1.0 + np.sin(0.5 * t))
        return arc_rod_lengths(model, [(0.160, angle, 0.3 * t), (0.160, 0.5 * angle, -0.2 * t)])

    end = time.monotonic() + 60.0
    while publisher.get_subscription_count() == 0 and time.monotonic() < end:
        time.sleep(0.05)
    for _ in range(20):          # warm up: loads the compiled kernel, first solves
        publisher.publish(factory.new('sensor_msgs/msg/JointState', name=names,
                                      position=command(0.0).tolist(),
                                      header=msgs.header(factory, time.time_ns(), '')))
        time.sleep(0.1)
    results = {}
    gc.collect()
    gc.freeze()
    gc.disable()        # the driver's own collector must not add pauses to what it measures
    for rate in rates:
        with lock:
            arrivals.clear()
            callback_ms.clear()
            failures.clear()
        sent = []
        period = 1.0 / rate
        cpu_start = cpu_seconds(node_proc.pid)
        start = time.perf_counter()
        k = 0
        while True:
            target = start + k * period
            if target - start >= seconds:
                break
            delay = target - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            stamp = time.time_ns()
            msg = factory.new('sensor_msgs/msg/JointState', name=names,
                              position=command(k * period).tolist(),
                              header=msgs.header(factory, stamp, ''))
            publisher.publish(msg)
            sent.append(stamp)
            k += 1
        time.sleep(1.0)
        node_cpu = cpu_seconds(node_proc.pid) - cpu_start
        with lock:
            latency = np.array([arrivals[s] - s for s in sent if s in arrivals]) / 1e6
            lost = sum(1 for s in sent if s not in arrivals)
            fails = len(failures)
            compute = np.array(callback_ms)
        results[rate] = {
            'sent': len(sent), 'answered': int(latency.size), 'lost': lost,
            'solver_failures': fails,
            'callback_p50_ms': float(np.percentile(compute, 50)) if compute.size else None,
            'callback_p99_ms': float(np.percentile(compute, 99)) if compute.size else None,
            **{f'p{q}_ms': float(np.percentile(latency, q)) if latency.size else None
               for q in (50, 90, 99)},
            'max_ms': float(latency.max()) if latency.size else None,
            'achieved_rate_hz': len(sent) / seconds,
            # What the node process spent per command answered, all threads (DDS's too):
            # unlike the latency, this hardly depends on what else runs on the machine.
            'node_cpu_ms': 1e3 * node_cpu / latency.size if latency.size else None,
        }
    gc.enable()
    gc.unfreeze()
    stop(executor, node, [node_proc])
    return results


def node_commands(strains: list[str], executor: str) -> dict[str, list[str]]:
    """Return the commands of the echo node and of the model node per strains preset."""
    commands = {ECHO: [sys.executable, os.path.join(HERE, 'echo_node.py'), '--executor',
                       executor]}
    for preset in strains:
        commands[f'model node ({preset})'] = [
            sys.executable, '-m', 'rdsr_model.nodes.model_node', '--executor', executor,
            '--ros-args', '-p', 'gravity_enabled:=true', '-p', f'strains:={preset}']
    return commands


def run_all(args: argparse.Namespace) -> None:
    """Every repetition runs every executor once, each with the echo node and the model nodes."""
    executors = list(args.executors)
    for repeat in range(args.repeats):
        shift = repeat % len(executors)
        for executor in executors[shift:] + executors[:shift]:
            for name, command in node_commands(args.strains, executor).items():
                results = run_inner(args.rates, args.seconds, command, args.driver_executor)
                print(json.dumps({'node': name, 'executor': executor, 'repeat': repeat,
                                  'results': results}), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[200.0, 500.0])
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--executors', nargs='+', choices=EXECUTOR_NAMES,
                        default=list(EXECUTOR_NAMES))
    parser.add_argument('--driver-executor', choices=EXECUTOR_NAMES, default='single')
    parser.add_argument('--strains', nargs='+', choices=['auto', 'paper'],
                        default=['auto', 'paper'])
    args = parser.parse_args()
    if inside():
        run_all(args)
        return
    command, env = inner_command(__file__, [
        '--seconds', str(args.seconds), '--rates', *map(str, args.rates), '--repeats',
        str(args.repeats), '--executors', *args.executors, '--driver-executor',
        args.driver_executor, '--strains', *args.strains])
    print('latency on rclpy, command stamp -> its pss_lengths/predicted (the last output of the')
    print('set); callback times are from the OK statuses (one per diagnostics_period)')
    print(f'commands at each rate for {args.seconds:g} s, the node in its own process, loopback;')
    print(f'driver on the {args.driver_executor} executor; {args.repeats} repetitions')
    print(f'load before: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores', flush=True)
    runs = []
    with subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True) as proc:
        for line in proc.stdout:
            if line.startswith('{'):
                run = json.loads(line)
                runs.append(run)
                print(f"repetition {run['repeat'] + 1}, {run['executor']} executor, "
                      f"{run['node']}")
                report(run['results'])
        errors = proc.stderr.read()
    if proc.returncode != 0:
        sys.exit(errors[-3000:])
    print(f'load after: {os.getloadavg()[0]:.2f} (1 min)')
    summary(runs, args.executors, args.rates)
    silent = sorted({f"{run['node']} on {run['executor']}" for run in runs
                     if any(r['answered'] == 0 for r in run['results'].values())})
    if silent or not runs:
        sys.exit('no baseline or no answer: ' + ('; '.join(silent) or 'no run reported')
                 + ' answered no command at some rate; the ratios above mean nothing')


def ms(value: float | None) -> str:
    """Format a figure in ms with two decimals (n/a for None)."""
    return 'n/a' if value is None else f'{value:.2f}'


def report(results: dict) -> None:
    for rate, r in results.items():
        latency = ', '.join(f"{key} {ms(r[f'{key}_ms'])}" for key in ('p50', 'p90', 'p99', 'max'))
        compute = ''
        if r['callback_p50_ms'] is not None:
            compute = (f"; callback p50 {r['callback_p50_ms']:.2f} ms, "
                       f"p99 {r['callback_p99_ms']:.2f} ms")
        print(f"  {float(rate):5.0f} Hz: sent {r['sent']}, without output {r['lost']}, "
              f"solver failures {r['solver_failures']}; latency {latency} ms{compute}; "
              f"node CPU {ms(r['node_cpu_ms'])} ms a command")


def _pooled(runs: list[dict], node: str, executor: str, rate: float) -> dict:
    """Over the repetitions: median p50/p90/p99 and CPU, the p99 range, worst max, losses."""
    rows = [run['results'][str(rate)] for run in runs
            if run['node'] == node and run['executor'] == executor]

    def values(key):
        return [r[key] for r in rows if r[key] is not None]

    out = {key: float(np.median(values(f'{key}_ms'))) if values(f'{key}_ms') else None
           for key in ('p50', 'p90', 'p99')}
    out['p99_range'] = (min(values('p99_ms')), max(values('p99_ms'))) if values('p99_ms') \
        else None
    out['max'] = max(values('max_ms')) if values('max_ms') else None
    out['cpu'] = float(np.median(values('node_cpu_ms'))) if values('node_cpu_ms') else None
    out['lost'] = sum(r['lost'] for r in rows)
    out['sent'] = sum(r['sent'] for r in rows)
    return out


def summary(runs: list[dict], executors: list[str], rates: list[float]) -> None:
    """Print, per model node, a markdown table of it against the echo node per executor."""
    def cell(s):
        spread = '' if s['p99_range'] is None else \
            f" ({ms(s['p99_range'][0])}-{ms(s['p99_range'][1])})"
        return f"{ms(s['p50'])} / {ms(s['p90'])} / {ms(s['p99'])}{spread} / {ms(s['max'])}"

    repeats = 1 + max(run['repeat'] for run in runs)
    for node in dict.fromkeys(run['node'] for run in runs if run['node'] != ECHO):
        print(f'\n{node} against the echo node on the same executor; p50 / p90 / p99 '
              f'(range over {repeats} repetitions) / max in ms, medians but the worst max')
        print('\n| executor | rate | ours | echo | lost: ours, echo | node CPU a command: '
              'ours, echo |')
        print('|---|---|---|---|---|---|')
        for executor in executors:
            for rate in rates:
                ours = _pooled(runs, node, executor, rate)
                echo = _pooled(runs, ECHO, executor, rate)
                print(f"| {executor} | {rate:g} Hz | {cell(ours)} | {cell(echo)} | "
                      f"{ours['lost']}, {echo['lost']} of {ours['sent']} | "
                      f"{ms(ours['cpu'])}, {ms(echo['cpu'])} ms |")


if __name__ == '__main__':
    main()
