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
Running a benchmark's rclpy half in a private network namespace with only loopback.

DDS traffic stays on this machine: the benchmark script runs itself again under
``unshare -n`` (needs root), with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and ``INNER`` set,
so that it knows it is the inner run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

INNER = 'RDSR_MODEL_BENCH_INNER'


def inside() -> bool:
    """Tell whether this process is a benchmark's inner run, in the namespace."""
    return os.environ.get(INNER) == '1'


def inner_command(script: str, argv: list[str]) -> tuple[list[str], dict]:
    """Return the command and environment that rerun ``script argv`` in the namespace."""
    if os.geteuid() != 0:
        sys.exit('needs root for a private network namespace (unshare -n); refusing to run '
                 'DDS outside one')
    inner = ' '.join([sys.executable, os.path.abspath(script), *argv])
    env = dict(os.environ, **{INNER: '1', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    return ['unshare', '-n', 'sh', '-c', f'ip link set lo up && exec {inner}'], env


def run_inside(script: str, argv: list[str]) -> dict:
    """Rerun ``script argv`` in the namespace; return the JSON of its last output line."""
    command, env = inner_command(script, argv)
    out = subprocess.run(command, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(out.stderr[-3000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def stop(executor, node, processes) -> None:
    """Shut the driver's executor, node and rclpy down, then end the node processes."""
    import rclpy

    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    for process in processes:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
