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

"""Helpers shared by the tests: the config folder, central differences, message numbers."""

import array
import dataclasses
import pathlib
import re

import numpy as np

CONFIG = pathlib.Path(__file__).resolve().parent.parent / 'config'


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
