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
Node parameters: one table of names, defaults, descriptions and ranges.

The transport-free cores validate against it; the rclpy nodes declare their
parameters (with descriptors and ranges) from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class ParameterSpec:
    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    step: int = 0
    read_only: bool = False

    def check(self, value: Any) -> Any:
        """Return the value in the parameter's type; ValueError names the parameter."""
        kind = type(self.default)
        if kind is bool:
            if not isinstance(value, bool):
                raise ValueError(f'{self.name}: expected true or false, got {value!r}')
            return value
        if kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f'{self.name}: expected an integer, got {value!r}')
        elif kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'{self.name}: expected a number, got {value!r}')
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f'{self.name}: {value!r} is not finite')
        elif kind is str:
            if not isinstance(value, str):
                raise ValueError(f'{self.name}: expected a string, got {value!r}')
            return value
        elif kind is list:
            if (
                not isinstance(value, (list, tuple))
                or len(value) != len(self.default)
                or not all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                    for v in value
                )
            ):
                raise ValueError(
                    f'{self.name}: expected {len(self.default)} finite numbers, got {value!r}'
                )
            return [float(v) for v in value]
        if self.low is not None and self.high is not None and not self.low <= value <= self.high:
            raise ValueError(
                f'{self.name}: {value!r} outside the accepted range [{self.low}, {self.high}]'
            )
        if self.step and (value - self.low) % self.step:
            raise ValueError(
                f'{self.name}: {value!r}; accepted values {self.low} to {self.high} '
                f'in steps of {self.step}'
            )
        return value


def load_ros_parameters(path, node_name: str, specs: tuple[ParameterSpec, ...]) -> dict[str, Any]:
    """Read one node's parameters from a standard ``/node: ros__parameters:`` YAML file."""
    from .description import DescriptionError, read_yaml
    data = read_yaml(path)
    for key in (f'/{node_name}', node_name, '/**'):
        if isinstance(data, dict) and isinstance(data.get(key), dict):
            params = data[key].get('ros__parameters')
            if isinstance(params, dict):
                try:
                    return validate(specs, params)
                except ValueError as err:
                    raise DescriptionError(f'{path}: /{node_name}: {err}') from err
    raise DescriptionError(f'{path}: no /{node_name}: ros__parameters: section')


def with_defaults(specs: tuple[ParameterSpec, ...], values: dict[str, Any] | None) -> dict:
    """Return every parameter: the checked ``values``, and the defaults for the rest."""
    out = {spec.name: spec.default for spec in specs}
    out.update(validate(specs, values or {}))
    return out


def validate(specs: tuple[ParameterSpec, ...], values: dict[str, Any]) -> dict[str, Any]:
    """Return the checked values; ValueError for an unknown name or a bad value."""
    table = {spec.name: spec for spec in specs}
    out = {}
    for name, value in values.items():
        if name not in table:
            raise ValueError(f'{name}: unknown parameter; accepted: {", ".join(sorted(table))}')
        out[name] = table[name].check(value)
    return out


MODEL_PARAMETERS = (
    ParameterSpec(
        'robot_description', '', 'robot description YAML; empty: the bundled two-module robot'
    ),
    ParameterSpec(
        'rod_lengths_topic',
        'rod_lengths',
        'sensor_msgs/JointState rod-length commands (m)',
        read_only=True,
    ),
    ParameterSpec(
        'tip_wrench_topic',
        'tip_wrench',
        'geometry_msgs/WrenchStamped tip load estimate',
        read_only=True,
    ),
    ParameterSpec('queue_depth', 100, 'depth of the input subscriptions (keep last)', 1, 10000,
                  read_only=True),
    ParameterSpec('base_frame', 'base_link', 'frame of the outputs, and of dead tip loads'),
    ParameterSpec('tip_frame', 'rdsr_tip', 'frame of follower tip loads'),
    ParameterSpec('gravity_enabled', False, 'simulate gravity'),
    ParameterSpec('gravity', [9.81, 0.0, 0.0], 'gravity in the base frame (m/s^2)'),
    ParameterSpec('tip_load_enabled', True, 'use the tip_wrench messages'),
    ParameterSpec(
        'load_timeout', 0.5, 'a tip load older than this (s) is stale and ignored', 0.0, 3600.0
    ),
    ParameterSpec('bending_order', 3, 'Legendre order of the bend_y and bend_z strains', 0, 8),
    ParameterSpec('stretch_order', 0, 'Legendre order of the stretch strain', 0, 8),
    ParameterSpec('torsion_order', -1, 'Legendre order of the torsion strain; -1: none', -1, 8),
    ParameterSpec('shear_order', -1, 'Legendre order of the shear strains; -1: none', -1, 8),
    ParameterSpec('intervals', 4, 'integration intervals per soft module', 1, 64),
    ParameterSpec('zanna_order', 4, 'Zanna collocation order: 2 or 4', 2, 4, step=2),
    ParameterSpec('solver_tolerance', 1e-10, 'scaled residual tolerance', 1e-14, 1e-4),
    ParameterSpec('max_iterations', 40, 'Newton steps per run', 1, 1000),
    ParameterSpec('warm_start', True, 'start from the last good solution'),
    ParameterSpec('backbone_samples', 34, 'poses in the backbone PoseArray', 2, 1000),
    ParameterSpec('marker_period', 0.033,
                  'least time (s, by command stamps) between marker arrays; 0: every command',
                  0.0, 60.0),
    ParameterSpec('diagnostics_period', 0.1,
                  'least time (s) between OK statuses; warnings and errors go at once', 0.0, 60.0),
)

SENSOR_PARAMETERS = (
    ParameterSpec('calibration', '', 'PSS calibration YAML; empty: the bundled one'),
    ParameterSpec(
        'voltages_topic', 'daq/voltages', 'std_msgs/Float64MultiArray DAQ voltages', read_only=True
    ),
    ParameterSpec('queue_depth', 100, 'depth of the input subscriptions (keep last)', 1, 10000,
                  read_only=True),
    ParameterSpec(
        'pairing_tolerance',
        0.05,
        'largest stamp difference (s) to pair measured with predicted',
        0.0,
        10.0,
    ),
    ParameterSpec('diagnostics_period', 0.1,
                  'least time (s) between OK statuses; warnings and errors go at once', 0.0, 60.0),
)
