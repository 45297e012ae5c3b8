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
YAML configuration files: reading, typed access that names the full key, and the number rules.

Every file the package reads (robot descriptions, the PSS calibration, ROS parameter files)
goes through here, so a bad value is always one line naming the key and the accepted range.
Numbers follow YAML 1.2 (1e3 is a float, as a user expects).
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml


class ConfigError(ValueError):
    """A configuration value is missing, mistyped or out of range; the message names its key."""


def check_number(key: str, value: Any, low: float = -math.inf, high: float = math.inf,
                 low_open: bool = False) -> float:
    """Return value as a float in [low, high] (or (low, high]); ConfigError naming key."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{key}: expected a number, got {value!r} ({type(value).__name__})')
    value = float(value)
    too_low = value <= low if low_open else value < low
    if not math.isfinite(value) or too_low or value > high:
        bracket = '(' if low_open else '['
        raise ConfigError(
            f'{key}: {value!r} outside the accepted range {bracket}{low:g}, {high:g}]')
    return value


def check_integer(key: str, value: Any, low: float, high: float) -> int:
    """Return value as an int in [low, high]; ConfigError naming key."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f'{key}: expected an integer, got {value!r}')
    if not low <= value <= high:
        raise ConfigError(f'{key}: {value} outside the accepted range [{low}, {high}]')
    return value


class Reader:
    """Typed access to a YAML mapping that names the full key on error."""

    def __init__(self, data: Any, path: str):
        if not isinstance(data, dict):
            raise ConfigError(f'{path}: expected a mapping, got {type(data).__name__}')
        self.data = data
        self.path = path
        self.asked: list[str] = []

    def key(self, name: str) -> str:
        """Return the full dotted key of ``name``."""
        return f'{self.path}.{name}' if self.path else name

    def reject_unknown(self) -> None:
        """Raise ConfigError for a key nothing asked for, naming the nearest known one."""
        for name in self.data:
            if name not in self.asked:
                near = difflib.get_close_matches(str(name), self.asked, 1, 0.6)
                hint = (f'did you mean {self.key(near[0])}?' if near
                        else f'accepted: {", ".join(self.asked)}')
                raise ConfigError(f'{self.key(str(name))}: unknown key; {hint}')

    def get(self, name: str, default: Any = ...) -> Any:
        """Return the raw value of ``name``; ConfigError if missing without a default."""
        if name not in self.asked:
            self.asked.append(name)
        if name not in self.data:
            if default is ...:
                # The key that is there instead: a typo of this one, named with it.
                near = difflib.get_close_matches(name, [str(k) for k in self.data], 1, 0.6)
                typo = f'; {self.key(near[0])} is no key: a typo of {name}?' if near else ''
                raise ConfigError(f'{self.key(name)}: missing required key{typo}')
            return default
        return self.data[name]

    def child(self, name: str) -> 'Reader':
        """Return a reader of the mapping under ``name``."""
        return Reader(self.get(name), self.key(name))

    def number(
        self,
        name: str,
        low: float = -math.inf,
        high: float = math.inf,
        default: Any = ...,
        low_open: bool = False,
    ) -> float:
        """Return a finite number in [low, high] (or (low, high] with ``low_open``)."""
        return check_number(self.key(name), self.get(name, default), low, high, low_open)

    def integer(self, name: str, low: int, high: int, default: Any = ...) -> int:
        """Return an integer in [low, high]."""
        return check_integer(self.key(name), self.get(name, default), low, high)

    def vector(self, name: str, size: int, default: Any = ...) -> np.ndarray:
        """Return a list of ``size`` finite numbers as an array."""
        value = self.get(name, default)
        if (
            not isinstance(value, (list, tuple))
            or len(value) != size
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        ):
            raise ConfigError(
                f'{self.key(name)}: expected a list of {size} numbers, got {value!r}'
            )
        out = np.array(value, dtype=float)
        if not np.all(np.isfinite(out)):
            raise ConfigError(f'{self.key(name)}: values must be finite, got {value!r}')
        return out

    def boolean(self, name: str, default: Any = ...) -> bool:
        """Return a YAML true or false as a bool."""
        value = self.get(name, default)
        if not isinstance(value, bool):
            raise ConfigError(f'{self.key(name)}: expected true or false, got {value!r}')
        return value


@dataclass(frozen=True)
class Field:
    """
    One key of a YAML mapping: its kind, accepted values, default, unit and meaning.

    Kinds: number, integer, boolean, vector (``size`` numbers), text, choice (one of
    ``choices``), and mapping or list (read by their parser; listed here to be documented).
    ``rule`` states a condition on other keys that the parser checks.
    """

    name: str
    kind: str
    meaning: str
    unit: str = ''
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    default: Any = ...
    size: int = 0
    choices: tuple = ()
    rule: str = ''

    @property
    def required(self) -> bool:
        """Return whether the key must be given."""
        return self.default is ...

    @property
    def accepted(self) -> str:
        """Return the accepted values as text, e.g. ``(0, 1e+12]``."""
        if self.kind in ('number', 'integer'):
            return f'{"(" if self.low_open else "["}{self.low:g}, {self.high:g}]'
        if self.kind == 'vector':
            return f'{self.size} finite numbers'
        if self.kind == 'boolean':
            return 'true or false'
        if self.kind == 'choice':
            return ' or '.join(str(c) for c in self.choices)
        return self.kind

    def read(self, reader: 'Reader') -> Any:
        """Return this key's value from ``reader``, checked; ConfigError naming the key."""
        if self.default is None and self.name not in reader.data:
            return reader.get(self.name, None)
        if self.kind == 'number':
            return reader.number(self.name, self.low, self.high, self.default, self.low_open)
        if self.kind == 'integer':
            return reader.integer(self.name, int(self.low), int(self.high), self.default)
        if self.kind == 'boolean':
            return reader.boolean(self.name, self.default)
        if self.kind == 'vector':
            return reader.vector(self.name, self.size, self.default)
        value = reader.get(self.name, self.default)
        if self.kind == 'choice' and (value not in self.choices or isinstance(value, bool)):
            raise ConfigError(
                f'{reader.key(self.name)}: {value!r}; accepted values {self.accepted}')
        if self.kind == 'text':
            return str(value)
        return value


@dataclass(frozen=True)
class Section:
    """A YAML mapping's keys (``path`` as the reference shows it, e.g. ``robot.base``)."""

    path: str
    meaning: str
    fields: tuple[Field, ...]

    def __getitem__(self, name: str) -> Field:
        """Return the field called ``name``."""
        return next(f for f in self.fields if f.name == name)

    def read(self, reader: 'Reader') -> dict[str, Any]:
        """Return the checked values of the section's plain keys (not its mappings or lists)."""
        return {f.name: f.read(reader) for f in self.fields if f.kind not in ('mapping', 'list')}


class _Loader(yaml.SafeLoader):
    """YAML 1.1 safe loading, but with YAML 1.2 numbers: 1e3, 1E-5 and .5 are floats."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$'
               r'|^[-+]?\.(inf|Inf|INF)$|^\.(nan|NaN|NAN)$'),
    list('-+0123456789.'))


def parse_yaml(text: str, where: str) -> Any:
    """Parse YAML; ConfigError naming ``where``, the line and the column, on one line."""
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        at = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(err, 'problem', None) or type(err).__name__
        raise ConfigError(f'{where}: invalid YAML{at}: {problem}') from err


def read_yaml(path: str | Path) -> Any:
    """Read a YAML document; ConfigError if it cannot be read or parsed."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        reason = getattr(err, 'strerror', None) or 'not UTF-8 text'
        raise ConfigError(f'{path}: cannot read ({reason})') from err
    return parse_yaml(text, str(path))
