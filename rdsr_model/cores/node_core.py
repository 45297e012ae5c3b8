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
What the four node cores share: parameters, a status reporter and atomic parameter changes.

A core is a ``NodeCore`` that names its parameter table (``SPECS``) and its node (``NODE``, a
key of ``diagnostics.STATUS_NAMES``), builds its own state after ``NodeCore.__init__``, and says
in ``_prepare`` what a parameter change needs; ``set_parameters`` does the rest.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from ..gvs.description import RobotDescription, load_description, mounted
from ..gvs.model import RobotModel
from ..gvs.scene import ROD_COMPLIANCE
from ..gvs.solver import SolverOptions
from ..gvs.strain_presets import DESCRIBED, StrainSet, ladder_of
from ..gvs.yaml_config import ConfigError
from ..inverse.statics import InverseOptions, InverseStatics
from ..resources import config_path
from . import messages as msgs
from .diagnostics import StatusReporter
from .parameters import ParameterSpec, check_together, validate, with_defaults
from .topics import TRANSFORMS

ANOTHER_ROBOT = 'robot_description: another robot needs a new node'


def robot_of(params: dict,
             custom: StrainSet = DESCRIBED) -> tuple[RobotDescription, tuple[StrainSet, ...]]:
    """
    Return the robot description a node's parameters name, on its mount, and their strains.

    Every rung is applied to the robot once, so a strain order it cannot take is found here;
    ConfigError names ``robot_description``. ``custom`` is the ladder's custom set.
    """
    path = params['robot_description'] or str(config_path('rdsr_two_module.yaml'))
    try:
        description = mounted(load_description(path), params['base_orientation'])
        ladder = ladder_of(params['strains'], custom)
        for strains in ladder:
            strains.apply(description)
    except ConfigError as err:
        raise ConfigError(f'robot_description: {err}') from err
    return description, ladder


def inverse_statics(params: dict) -> InverseStatics:
    """
    Return the inverse statics a node's parameters describe, its kernels loaded.

    ConfigError names the parameter; ``orientation_mode`` where the node has it.
    """
    robot, ladder = robot_of(params)
    description = ladder[0].apply(robot)
    options = InverseOptions(
        min_length_ratio=params['min_rod_length_ratio'],
        max_length_ratio=params['max_rod_length_ratio'],
        max_rod_force=params['max_rod_force'], force_weight=params['force_weight'],
        orientation=params.get('orientation_mode', InverseOptions.orientation),
        tip_tolerance=params['tip_tolerance'], max_iterations=params['max_iterations'])
    gravity = params['gravity'] if params['gravity_enabled'] else [0.0, 0.0, 0.0]
    inverse = InverseStatics(RobotModel(description), gravity, 'base',
                             SolverOptions(tolerance=params['solver_tolerance']), options,
                             ROD_COMPLIANCE[params['rod_compliance']])
    if not inverse.problem.rod_names:
        raise ConfigError(f'robot_description: {description.name} has no actuated rods')
    inverse.warm_up()       # loads the compiled kernels before the first target
    return inverse


def check_wrench(wrench: np.ndarray, params: dict) -> np.ndarray:
    """
    Return a tip wrench if it is finite and within ``max_tip_force`` and ``max_tip_moment``.

    ValueError names the field and the bound.
    """
    if not np.all(np.isfinite(wrench)):
        raise ValueError('wrench: values must be finite numbers')
    for part, values, name, unit in (('force', wrench[:3], 'max_tip_force', 'N'),
                                     ('torque', wrench[3:], 'max_tip_moment', 'N m')):
        if math.hypot(*values) > params[name]:
            raise ValueError(f'wrench.{part}: {values.tolist()} {unit}; accepted a magnitude '
                             f'of at most {params[name]:g} {unit} ({name})')
    return wrench


def broadcast_frames(factory: msgs.MessageFactory, model, params: dict, tip: str) -> list[str]:
    """
    Return the child frames a node broadcasts on /tf: each module's end, then the tip ``tip``.

    Modules are ``tf_prefix`` + their name, in the order of ``model.bases``; none without
    ``publish_tf`` or without tf2_msgs (``factory``).
    """
    if not (params['publish_tf'] and factory.available(TRANSFORMS.msgtype)):
        return []
    return [params['tf_prefix'] + model.links[i].name for i in model.bases] + [tip]


def check_range(field: str, names: list[str], values: np.ndarray, low: np.ndarray,
                high: np.ndarray, unit: str, why: str) -> np.ndarray:
    """
    Return the values (NaN: not measured) if each lies in its [low, high].

    ValueError names the first one outside: ``field[name]``, the value, its range in ``unit``
    and ``why`` that range.
    """
    bad = np.flatnonzero(~np.isnan(values) & ((values < low) | (values > high)))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f'{field}[{names[i]}]: {float(values[i])!r} {unit} outside the '
                         f'plausible range [{low[i]:.6g}, {high[i]:.6g}] {unit} ({why})')
    return values


class NodeCore:
    """The parameters and the status of a node core, and its all-or-nothing ``set_parameters``."""

    SPECS: tuple[ParameterSpec, ...] = ()
    NODE = ''

    def __init__(self, factory: msgs.MessageFactory, publish: Callable[[str, Any], None],
                 parameters: dict | None = None):
        """Check ``parameters`` (the rest default) and report to ``publish(topic, message)``."""
        self.factory = factory
        self.publish = publish
        self.params = with_defaults(self.SPECS, parameters)
        check_together(self.params)
        self.status = StatusReporter(factory, publish, self.NODE,
                                     self.params['diagnostics_period'])

    def set_parameters(self, changes: dict) -> tuple[bool, str]:
        """Apply parameter changes atomically; (False, reason) leaves everything as it was."""
        try:
            checked = validate(self.SPECS, changes)
            params = dict(self.params, **checked)
            check_together(params)
            built = self._prepare(checked, params)
        except (ValueError, OSError) as err:        # a ConfigError is a ValueError
            return False, f'rejected: {err}'
        for name, value in built.items():
            setattr(self, name, value)
        self.params = params
        self.status.period = params['diagnostics_period']
        return True, ''

    def _prepare(self, checked: dict, params: dict) -> dict[str, Any]:
        """
        Build what a parameter change needs, touching nothing of the core; {} for nothing.

        ``checked`` holds the changed parameters, ``params`` all of them with the change, both
        checked already. Raise ValueError (ConfigError) or OSError, with the reason, to reject
        the change (another robot, a file that does not load). Return the attributes to set,
        by name (a new solver, state to start afresh): they are set with ``params``, or none.
        """
        return {}

    def _keep_command(self, msg, rod_names: list[str], solver) -> bool:
        """Keep a rod-length command ``solver`` accepts as ``self.command``; report a bad one."""
        try:
            msgs.stamp_ns(msg)
            self.command = solver.check_lengths(msgs.values_by_name(msg, rod_names))
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.ERROR, f'rod_lengths rejected: {err}')
            return False
        return True

    @property
    def last_error(self) -> str:
        """Return the last warning or error reported."""
        return self.status.last_error
