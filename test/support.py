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

"""Helpers shared by the tests: differences, message numbers, walks, kernel loads, Recorder."""

import array
import contextlib
import dataclasses
import io
import os
import pathlib
import re
import subprocess
import sys

import numpy as np

from rdsr_model.cores import messages as msgs

CONFIG = pathlib.Path(__file__).resolve().parent.parent / 'config'


def run_cli(*args) -> subprocess.CompletedProcess:
    """
    Run a command line in this process, reported as ``subprocess.run`` reports a process.

    ``run_command`` is what ``python -m rdsr_model`` runs: the same parsing, exit status and
    output, without a process's start (about 2 s of imports and kernel loading).
    """
    from rdsr_model.cli.commands import run_command
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = run_command([str(a) for a in args])
    return subprocess.CompletedProcess(list(args), code, out.getvalue(), err.getvalue())


def central_difference(f, x, eps=1e-6):
    """Columns df/dx_i by central differences."""
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * eps))
    return np.stack(cols, axis=-1)


NON_FINITE_WORD = re.compile(r'\b[+-]?(inf|infinity|nan)\b', re.IGNORECASE)


def message_numbers(msg) -> list[float]:
    """Every floating-point value of a message (rosbags or rclpy classes), in field order."""
    out: list[float] = []

    def walk(value):
        if isinstance(value, float):
            out.append(value)
        elif isinstance(value, np.ndarray):
            if value.dtype.kind == 'f':
                out.extend(value.ravel().tolist())
        elif isinstance(value, array.array):
            if value.typecode in 'fd':
                out.extend(value.tolist())
        elif isinstance(value, (list, tuple)):
            for item in value:
                walk(item)
        elif dataclasses.is_dataclass(value):
            for f in dataclasses.fields(value):
                walk(getattr(value, f.name))
        elif hasattr(value, 'get_fields_and_field_types'):
            for name in value.get_fields_and_field_types():
                walk(getattr(value, name))

    walk(msg)
    return out


def bending_walk(start: np.ndarray, steps: int, seed: int = 1) -> np.ndarray:
    """Return rod-length commands from ``start``, each rod moving 1 mm a step, within 20 mm."""
    rng = np.random.default_rng(seed)
    walk = np.cumsum(rng.choice([-1e-3, 1e-3], size=(steps, start.size)), axis=0)
    return start + 0.02 * np.tanh(walk / 0.02)


KERNELS_LOADED_BY = '''
import gc
import numpy as np
from numba.core.registry import CPUDispatcher
from rosbags.typesys import Stores, get_typestore
from rdsr_model.cores import messages as msgs
F = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))


def loaded():
    return {{kernel.py_func.__qualname__: len(kernel.signatures)
            for kernel in gc.get_objects() if isinstance(kernel, CPUDispatcher)}}


{build}
before = loaded()
{drive}
after = loaded()
print(sum(n > 0 for n in after.values()))
print(' '.join(sorted(name for name, n in after.items() if n != before.get(name, 0))))
'''


def kernels_loaded_by(build: str, drive: str) -> list[str]:
    """
    Return the compiled kernels that ``drive`` made their first calls to, after ``build``.

    Both run in a new interpreter, with numba on and ``F`` a rosbags message factory.

    Numba loads a kernel from its cache on its first call, at 5-20 ms each. Fails if the
    script fails or if no kernel was called at all (nothing compiled: nothing to tell).
    """
    script = KERNELS_LOADED_BY.format(build=build, drive=drive)
    env = dict(os.environ, RDSR_MODEL_NUMBA='1')
    run = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr[-2000:]
    called, new = (run.stdout.splitlines() + ['', ''])[:2]
    assert int(called) > 0, 'no compiled kernel was called'
    return new.split()


class Recorder:
    """A core's ``publish``: keeps what it publishes, as (topic, message) pairs."""

    def __init__(self):
        self.items = []

    def __call__(self, topic, msg):
        self.items.append((topic, msg))

    def take(self):
        """Return what was published since the last take, and forget it."""
        items, self.items = self.items, []
        return items

    def topics(self):
        return [t for t, _ in self.items]

    def last(self, topic, items=None):
        """Return the last message on ``topic`` in ``items`` (default: all kept)."""
        return [m for t, m in (self.items if items is None else items) if t == topic][-1]

    def status(self, items=None):
        """Return the level, message and values of the last status in ``items`` (or kept)."""
        status = self.last('/diagnostics', items).status[0]
        return msgs.diagnostic_level(status), status.message, {
            kv.key: kv.value for kv in status.values}
