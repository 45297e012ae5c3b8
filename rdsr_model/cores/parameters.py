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

from ..inverse.control import ControllerOptions
from ..inverse.statics import ORIENTATIONS, InverseOptions
from ..gvs.checks import ValidityLimits
from ..gvs.strain_presets import PRESETS
from ..gvs.strain_selection import SENSOR_TOLERANCE, TIP_TOLERANCE
from ..inverse.tip_load import EstimatorOptions
from ..gvs.description_schema import QUATERNION_NORM_TOLERANCE
from ..gvs.scene import ROD_COMPLIANCE
from ..gvs.simulated_robot import ActuatorOptions
from ..gvs.yaml_config import ConfigError, check_integer, check_number, read_yaml


@dataclass(frozen=True)
class ParameterSpec:
    """
    One parameter: its default (which sets its type), description and accepted values.

    Numbers lie in [low, high] (in steps of ``step`` from low, when set); lists of
    numbers have a Euclidean norm of at most ``high`` (of 1, with ``unit_norm``);
    ``nonempty`` strings must not be empty; strings with ``choices`` must be one of them.
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    step: int = 0
    read_only: bool = False
    nonempty: bool = False
    choices: tuple[str, ...] = ()
    unit_norm: bool = False

    @property
    def constraints(self) -> str:
        """Describe the accepted values in words, for the ROS descriptor; empty if any."""
        if self.choices:
            return f'one of: {", ".join(self.choices)}'
        if self.nonempty:
            return 'must not be empty'
        if self.unit_norm:
            return f'Euclidean norm 1 (within {QUATERNION_NORM_TOLERANCE:g})'
        if isinstance(self.default, list) and self.high is not None:
            return f'Euclidean norm at most {self.high}'
        return ''

    def check(self, value: Any) -> Any:
        """Return the value in the parameter's type; ValueError names the parameter."""
        kind = type(self.default)
        if kind is bool:
            if not isinstance(value, bool):
                raise ValueError(f'{self.name}: expected true or false, got {value!r}')
            return value
        low = -math.inf if self.low is None else self.low
        high = math.inf if self.high is None else self.high
        if kind is int:
            value = check_integer(self.name, value, low, high)
        elif kind is float:
            value = check_number(self.name, value, low, high)
        elif kind is str:
            if not isinstance(value, str):
                raise ValueError(f'{self.name}: expected a string, got {value!r}')
            if self.nonempty and not value:
                raise ValueError(f'{self.name}: must not be empty')
            if self.choices and value not in self.choices:
                raise ValueError(
                    f'{self.name}: {value!r}; accepted: {", ".join(self.choices)}')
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
            value = [float(v) for v in value]
            if self.high is not None and not math.hypot(*value) <= self.high:
                raise ValueError(
                    f'{self.name}: {value!r}; accepted: a Euclidean norm of at most {self.high}'
                )
            if self.unit_norm and not abs(math.hypot(*value) - 1.0) <= QUATERNION_NORM_TOLERANCE:
                raise ValueError(f'{self.name}: {value!r} has norm {math.hypot(*value):.6g}; '
                                 f'accepted: a unit quaternion (norm 1 within '
                                 f'{QUATERNION_NORM_TOLERANCE:g})')
            return value
        if self.step and (value - self.low) % self.step:
            raise ValueError(
                f'{self.name}: {value!r}; accepted values {self.low} to {self.high} '
                f'in steps of {self.step}'
            )
        return value


def load_ros_parameters(path, node_name: str, specs: tuple[ParameterSpec, ...]) -> dict[str, Any]:
    """
    Read one node's parameters from a standard ``/node: ros__parameters:`` YAML file.

    The node's section is ``/**/node`` (any namespace, as the bundled file has it), ``/node``,
    ``node`` or, for every node, ``/**``: the first found.
    """
    data = read_yaml(path)
    for key in (f'/**/{node_name}', f'/{node_name}', node_name, '/**'):
        if isinstance(data, dict) and isinstance(data.get(key), dict):
            params = data[key].get('ros__parameters')
            if isinstance(params, dict):
                try:
                    return validate(specs, params)
                except ValueError as err:
                    raise ConfigError(f'{path}: /{node_name}: {err}') from err
    raise ConfigError(f'{path}: no /{node_name}: ros__parameters: section')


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


LENGTH_RATIOS = (   # plausible measured sensor lengths: the sensor and estimator nodes' bound
    ParameterSpec('min_length_ratio', 0.5,
                  'shortest plausible measured length, as a fraction of the rest length; '
                  'shorter channels are flagged and left out', 0.0, 1.0),
    ParameterSpec('max_length_ratio', 2.0,
                  'longest plausible measured length, as a multiple of the rest length; '
                  'longer channels are flagged and left out', 1.0, 1000.0),
)
ROBOT_DESCRIPTION = ParameterSpec(
    'robot_description', '', 'robot description YAML; empty: the bundled two-module robot')
DIAGNOSTICS_PERIOD = ParameterSpec(
    'diagnostics_period', 0.1,
    'least time (s) between OK statuses; warnings and errors go at once', 0.0, 60.0)
SCENE = (   # the model, estimator and inverse nodes' gravity, the robot's mount, the rods
    ParameterSpec('gravity_enabled', True, 'simulate gravity'),
    ParameterSpec('gravity', [9.81, 0.0, 0.0], 'gravity in the base frame (m/s^2)', high=100.0),
    ParameterSpec('base_orientation', [0.0, 0.0, 0.0, 1.0],
                  "orientation of the robot description's base in base_frame, quaternion x, y, "
                  'z, w; the backbone leaves it along its +x: [0, 0.7071068, 0, 0.7071068] hangs '
                  'it along -z of a z-up base_frame (REP 103), with gravity [0, 0, -9.81]',
                  unit_norm=True),
    ParameterSpec('rod_compliance', 'auto',
                  'the rods as axial springs (EA): auto where their lengths are dependent or '
                  'their stretch would move the tip 0.5 mm (strain_tolerance, on the model '
                  'node), from then on; on; or off (inextensible, with a warning)',
                  choices=tuple(ROD_COMPLIANCE)),
)
TIP_LOAD = (   # the tip_wrench input of the model and inverse nodes
    ParameterSpec('tip_load_enabled', True, 'solve under the tip_wrench messages'),
    ParameterSpec('max_tip_force', 100.0,
                  'largest accepted tip force magnitude (N); larger tip_wrench messages are '
                  'rejected', 1e-3, 1e4),
    ParameterSpec('max_tip_moment', 10.0,
                  'largest accepted tip moment magnitude (N m); larger tip_wrench messages are '
                  'rejected', 1e-4, 1e3),
    ParameterSpec('load_timeout', 0.5,
                  'a tip load older than this (s, by stamps) is stale: solved without it',
                  0.0, 3600.0),
)
BACKBONE_SAMPLES = ParameterSpec(   # the model and estimator nodes' backbone PoseArrays
    'backbone_samples', 34, 'poses in the backbone PoseArray', 2, 1000)
MODEL_PARAMETERS = (
    ROBOT_DESCRIPTION,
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
    ParameterSpec('base_frame', 'base_link', 'frame of the outputs, and of dead tip loads',
                  nonempty=True),
    ParameterSpec('tip_frame', 'rdsr_tip', 'frame of follower tip loads; not the base frame',
                  nonempty=True),
    ParameterSpec('publish_tf', True, 'broadcast the tip (tip_frame) and the module ends '
                  '(tf_prefix + module name) in base_frame on /tf, where tf2_msgs is installed'),
    ParameterSpec('tf_prefix', 'rdsr_', 'prefix of the module-end frames on /tf'),
    *SCENE,
    *TIP_LOAD,
    ParameterSpec('min_rod_length_ratio', 0.5,
                  'shortest accepted rod-length command, as a fraction of its rest length',
                  0.05, 1.0),
    ParameterSpec('max_rod_length_ratio', 2.0,
                  'longest accepted rod-length command, as a multiple of its rest length',
                  1.0, 10.0),
    ParameterSpec('strains', 'auto',
                  'strain preset: auto (the cheapest within strain_tolerance of full), paper '
                  "(the paper's 18 DOF), full (all six strains), custom (the *_order, intervals "
                  'and zanna_order parameters)', choices=PRESETS),
    ParameterSpec('strain_tolerance', TIP_TOLERANCE,
                  'auto: largest estimated tip error (m) against the full strain model',
                  1e-6, 0.1),
    ParameterSpec('strain_sensor_tolerance', SENSOR_TOLERANCE,
                  'auto: largest estimated sensor-length error (m) against the full strain '
                  'model; 0: not used', 0.0, 0.1),
    ParameterSpec('bending_order', 3, 'custom strains: Legendre order of bend_y and bend_z',
                  0, 8),
    ParameterSpec('stretch_order', 0, 'custom strains: Legendre order of stretch', 0, 8),
    ParameterSpec('torsion_order', -1, 'custom strains: Legendre order of torsion; -1: none',
                  -1, 8),
    ParameterSpec('shear_order', -1, 'custom strains: Legendre order of shear_y and shear_z; '
                  '-1: none', -1, 8),
    ParameterSpec('intervals', 4, 'custom strains: integration intervals per soft module', 1, 64),
    ParameterSpec('zanna_order', 4, 'custom strains: Zanna collocation order, 2 or 4', 2, 4,
                  step=2),
    ParameterSpec('solver_tolerance', 1e-10, 'scaled residual tolerance', 1e-14, 1e-4),
    ParameterSpec('max_iterations', 40, 'Newton steps per run', 1, 1000),
    ParameterSpec('max_material_strain', 0.5,
                  'surface strain beyond which the linear material law is not credible (a '
                  'WARN, the estimate is still published)', 0.01, 10.0),
    ParameterSpec('max_rod_force', 30.0,
                  'rod force (N) beyond which an estimate is flagged (WARN, still published)',
                  0.01, 1e4),
    ParameterSpec('solve_time_budget', 0.02,
                  'wall time (s) after which a solve gives up and reports it; 0: no limit',
                  0.0, 10.0),
    ParameterSpec('warm_start', True, 'start from the last good solution'),
    BACKBONE_SAMPLES,
    ParameterSpec('marker_period', 0.033,
                  'least time (s, by command stamps) between marker arrays; 0: every command',
                  0.0, 60.0),
    DIAGNOSTICS_PERIOD,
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
    ParameterSpec('max_stamp_gap', 1.0,
                  'largest stamp distance (s) from the newest measurement: a prediction farther '
                  'ahead is not paired, a measurement farther away restarts the pairing',
                  1e-3, 3600.0),
    ParameterSpec('max_pending', 1000,
                  'predictions waiting for a measurement at most; beyond, the oldest goes '
                  'unpaired', 1, 1000000),
    *LENGTH_RATIOS,
    DIAGNOSTICS_PERIOD,
)


_ESTIMATOR_DEFAULTS = EstimatorOptions()
ESTIMATOR_PARAMETERS = (
    ROBOT_DESCRIPTION,
    ParameterSpec('rod_lengths_topic', 'rod_lengths',
                  'sensor_msgs/JointState rod-length commands (m)', read_only=True),
    ParameterSpec('measured_topic', 'pss_lengths/measured',
                  'sensor_msgs/JointState measured sensor lengths (m)', read_only=True),
    ParameterSpec('rod_forces_topic', 'rod_forces/measured',
                  'sensor_msgs/JointState measured rod forces (effort, N)', read_only=True),
    ParameterSpec('tare_topic', 'tip_wrench/tare',
                  'std_msgs/Empty: tare on the next measurement (the tip known unloaded)',
                  read_only=True),
    ParameterSpec('queue_depth', 100, 'depth of the input subscriptions (keep last)', 1, 10000,
                  read_only=True),
    ParameterSpec('calibration', '',
                  'PSS calibration YAML whose tare the estimator starts from; empty: none'),
    ParameterSpec('record_tare', True, 'write each tare into the calibration file'),
    ParameterSpec('base_frame', 'base_link', 'frame of base-axes estimates', nonempty=True),
    ParameterSpec('tip_frame', 'rdsr_tip', 'frame of tip-axes estimates; not the base frame',
                  nonempty=True),
    ParameterSpec('publish_tf', True, 'broadcast the sensed tip (tf_prefix + tip) and module '
                  'ends (tf_prefix + module name) in base_frame on /tf, where tf2_msgs is '
                  'installed'),
    ParameterSpec('tf_prefix', 'rdsr_sensed_', 'prefix of the sensed frames on /tf'),
    ParameterSpec('estimate_frame', 'base', 'axes of the estimated wrench: base or tip',
                  choices=('base', 'tip')),
    ParameterSpec('estimate', 'force', 'unknowns: the tip force, or the force and the moment',
                  choices=('force', 'wrench')),
    ParameterSpec('strains', 'medium', "the estimator's strain preset",
                  choices=('paper', 'shear', 'medium', 'full')),
    *SCENE,
    ParameterSpec('sensor_noise', _ESTIMATOR_DEFAULTS.sensor_noise,
                  'standard deviation of a measured sensor length (m)', 1e-7, 0.01),
    ParameterSpec('rod_force_noise', _ESTIMATOR_DEFAULTS.rod_force_noise,
                  'standard deviation of a measured rod force (N)', 1e-4, 100.0),
    ParameterSpec('prior_std', _ESTIMATOR_DEFAULTS.prior_std,
                  'prior standard deviation of each unknown (N; moments / body length)',
                  1e-3, 1e6),
    ParameterSpec('modulus_std', _ESTIMATOR_DEFAULTS.modulus_std,
                  "prior standard deviation of ln(body modulus / the description's), each "
                  'module, estimated with the load; 0: the modulus is taken as exact', 0.0, 1.0),
    ParameterSpec('self_calibration', False,
                  "learn each module's modulus scale slowly over good estimates: the prior of "
                  'the next ones, recorded in the calibration file'),
    ParameterSpec('self_calibration_gain', 0.01,
                  'share of the way from the prior to an estimate each observable module moves',
                  1e-6, 1.0),
    ParameterSpec('self_calibration_period', 10.0,
                  'least time (s, of measurement stamps) between two records of the learned '
                  'scales in the calibration file', 0.0, 1e6),
    ParameterSpec('weak_std', _ESTIMATOR_DEFAULTS.weak_std,
                  'a direction the data fix worse than this (N) is weakly observable',
                  1e-4, 1e3),
    *LENGTH_RATIOS,
    ParameterSpec('use_rod_forces', True, 'use measured rod forces when they come'),
    ParameterSpec('rod_force_timeout', 0.5,
                  'measured rod forces older than this (s) are stale and left out', 0.0, 3600.0),
    ParameterSpec('max_rod_force', ValidityLimits.max_rod_force,
                  'largest plausible measured rod force magnitude (N); a push also at most the '
                  "rod's buckling load in its channel: rod_forces/measured beyond is rejected",
                  0.01, 1e4),
    ParameterSpec('solver_tolerance', 1e-10, 'scaled residual tolerance', 1e-14, 1e-4),
    ParameterSpec('solve_time_budget', 0.05,
                  'wall time (s) after which a statics solve of the fit gives up; 0: no limit',
                  0.0, 10.0),
    ParameterSpec('estimate_time_budget', 0.2,
                  'wall time (s) an estimate may take, all its solves included: the work left '
                  'is skipped and the status says what; 0: no limit', 0.0, 10.0),
    BACKBONE_SAMPLES,
    DIAGNOSTICS_PERIOD,
)


_INVERSE_DEFAULTS = InverseOptions()
INVERSE_PARAMETERS = (
    ROBOT_DESCRIPTION,
    ParameterSpec('target_topic', 'tip_pose/target',
                  'geometry_msgs/PoseStamped tip targets, in the base frame', read_only=True),
    ParameterSpec('rod_lengths_topic', 'rod_lengths',
                  'sensor_msgs/JointState current rod lengths (m): the reference of the '
                  'redundancy objective', read_only=True),
    ParameterSpec('tip_wrench_topic', 'tip_wrench',
                  'geometry_msgs/WrenchStamped current tip load', read_only=True),
    ParameterSpec('queue_depth', 10, 'depth of the input subscriptions (keep last)', 1, 10000,
                  read_only=True),
    ParameterSpec('base_frame', 'base_link', 'frame of the targets, and of dead tip loads',
                  nonempty=True),
    ParameterSpec('tip_frame', 'rdsr_tip', 'frame of follower tip loads; not the base frame',
                  nonempty=True),
    ParameterSpec('use_orientation', False,
                  "reach the target's orientation too (else its position alone)"),
    ParameterSpec('orientation_mode', _INVERSE_DEFAULTS.orientation,
                  "with use_orientation: the full orientation, or the tip's direction (its x "
                  'axis) alone', choices=ORIENTATIONS),
    ParameterSpec('strains', 'medium', "the inverse's strain preset (medium: within 0.6 mm of "
                  'full under load; paper: fast, but tens of mm off)',
                  choices=('paper', 'shear', 'medium', 'full')),
    *SCENE,
    *TIP_LOAD,
    ParameterSpec('min_rod_length_ratio', _INVERSE_DEFAULTS.min_length_ratio,
                  'shortest rod an answer may command, as a fraction of its rest length',
                  0.5, 1.0),
    ParameterSpec('max_rod_length_ratio', _INVERSE_DEFAULTS.max_length_ratio,
                  'longest rod an answer may command, as a multiple of its rest length',
                  1.0, 2.0),
    ParameterSpec('max_rod_force', _INVERSE_DEFAULTS.max_rod_force,
                  'largest rod force magnitude (N) an answer may need', 0.01, 1e4),
    ParameterSpec('force_weight', _INVERSE_DEFAULTS.force_weight,
                  'redundancy objective: weight of |rod forces / 1 N|^2 against |rod changes / '
                  '1 mm|^2', 0.0, 1e6),
    ParameterSpec('tip_tolerance', _INVERSE_DEFAULTS.tip_tolerance,
                  'a target is reached when the tip is this close (m)', 1e-9, 1e-2),
    ParameterSpec('max_iterations', _INVERSE_DEFAULTS.max_iterations,
                  'SQP steps per target at most', 1, 10000),
    ParameterSpec('solver_tolerance', 1e-10, 'statics: scaled residual tolerance', 1e-14, 1e-4),
    DIAGNOSTICS_PERIOD,
)


_ACTUATORS = ActuatorOptions()
SIM_PARAMETERS = (
    ParameterSpec('robot_description', '',
                  "the simulated robot's description YAML; empty: the bundled two-module robot"),
    ParameterSpec('strains', 'full', "the simulated robot's strains (its truth)",
                  choices=('paper', 'shear', 'medium', 'full')),
    ParameterSpec('modulus_scale', 1.15,
                  "the simulated body's Young's modulus over the description's (a real "
                  "robot's silicone is never its datasheet; 1: the nodes' model exactly)",
                  0.1, 10.0),
    ParameterSpec('density_scale', 1.05,
                  "the simulated body's density over the description's", 0.1, 10.0),
    *SCENE[:3],
    ParameterSpec('rod_lengths_topic', 'rod_lengths',
                  'sensor_msgs/JointState rod-length commands (m) the actuators follow',
                  read_only=True),
    ParameterSpec('load_topic', 'sim/tip_wrench',
                  'geometry_msgs/WrenchStamped external tip load (base_frame axes) with '
                  'load_source: topic', read_only=True),
    ParameterSpec('queue_depth', 10, 'depth of the input subscriptions (keep last)', 1, 10000,
                  read_only=True),
    ParameterSpec('base_frame', 'base_link', 'frame of the ground truth and of tip loads',
                  nonempty=True),
    ParameterSpec('daq_rate', 1000.0, 'DAQ sample rate (Hz): daq/voltages', 1.0, 10000.0,
                  read_only=True),
    ParameterSpec('truth_rate', 100.0,
                  'rate (Hz) the statics of the simulated robot are solved at, the DAQ samples '
                  'in between measuring the last solution; 0: at every DAQ sample',
                  0.0, 10000.0),
    ParameterSpec('camera_rate', 30.0, 'rate (Hz) of tip/ground_truth; 0: none', 0.0, 10000.0),
    ParameterSpec('camera_noise', 1.5e-4,
                  'standard deviation (m, per axis) of the ground-truth tip', 0.0, 0.1),
    ParameterSpec('rod_force_rate', 0.0,
                  'rate (Hz) of rod_forces/measured (load cells on the rods); 0: none',
                  0.0, 10000.0),
    ParameterSpec('rod_force_noise', 0.05,
                  'standard deviation (N) of a measured rod force', 0.0, 100.0),
    ParameterSpec('rod_length_rate', 100.0,
                  "rate (Hz) of rod_lengths/measured (the actuators' lengths); 0: none",
                  0.0, 10000.0),
    ParameterSpec('calibration', '',
                  'PSS calibration YAML whose inverse turns sensor lengths into voltages; '
                  'empty: the bundled one'),
    ParameterSpec('gain_spread', 0.0,
                  "relative spread of the simulated sensors' gains about the calibration's "
                  '(0: the calibration is exact)', 0.0, 1.0),
    ParameterSpec('offset_spread', 0.0,
                  "spread (V) of the simulated sensors' offsets about the calibration's",
                  0.0, 1.0),
    ParameterSpec('voltage_noise', 2e-3, 'standard deviation (V) of a DAQ voltage', 0.0, 1.0),
    ParameterSpec('voltage_drift', 2e-5,
                  'largest drift (V/s) of a DAQ channel; each has its own sign and size',
                  0.0, 1.0),
    ParameterSpec('actuation_latency', 0.01,
                  's from a rod-length command to the actuators taking it', 0.0, 9.0),
    ParameterSpec('max_rod_speed', _ACTUATORS.max_rod_speed,
                  "fastest a simulated rod moves (m/s)", 1e-4, 100.0),
    ParameterSpec('load_source', 'topic',
                  'the external tip load: topic (load_topic messages, none until one comes) or '
                  'random_steps (a new load every load_step_period, up to max_load, in a '
                  'random direction)', choices=('topic', 'random_steps')),
    ParameterSpec('load_step_period', 5.0, 's between random load steps', 0.01, 1e6),
    ParameterSpec('max_load', 2.94, 'largest random load (N; 2.94 N: 300 gf)', 0.0, 100.0),
    *TIP_LOAD[1:3],
    ParameterSpec('seed', 0, 'seed of the noise and the random loads', 0, 2**31 - 1),
    ParameterSpec('solver_tolerance', 1e-10, 'statics: scaled residual tolerance', 1e-14, 1e-4),
    DIAGNOSTICS_PERIOD,
)


_CONTROLLER_DEFAULTS = ControllerOptions()
CONTROLLER_PARAMETERS = (
    ROBOT_DESCRIPTION,
    ParameterSpec('target_topic', 'tip_pose/target',
                  'geometry_msgs/PoseStamped tip set-points, in the base frame', read_only=True),
    ParameterSpec('trajectory_topic', 'tip_pose/trajectory',
                  'nav_msgs/Path tip trajectories in the base frame: each pose at its stamp, '
                  'linear between, held after the last', read_only=True),
    ParameterSpec('feedback_topic', 'tip_pose/estimated',
                  'geometry_msgs/PoseWithCovarianceStamped sensed tip (the estimator\'s)',
                  read_only=True),
    ParameterSpec('load_topic', 'tip_wrench/estimated',
                  "geometry_msgs/WrenchStamped estimated tip load (the estimator's, base axes)",
                  read_only=True),
    ParameterSpec('modulus_topic', 'body_modulus/estimated',
                  "sensor_msgs/JointState modulus scales by module (position; the estimator's)",
                  read_only=True),
    ParameterSpec('measured_lengths_topic', 'rod_lengths/measured',
                  "sensor_msgs/JointState rod lengths the actuators report (position, m): "
                  'before its first command the controller starts from them, else from the '
                  'rest lengths', read_only=True),
    ParameterSpec('queue_depth', 10, 'depth of the input subscriptions (keep last)', 1, 10000,
                  read_only=True),
    ParameterSpec('rate', 100.0, 'control rate (Hz): a rod_lengths command each tick',
                  1.0, 2000.0, read_only=True),
    ParameterSpec('base_frame', 'base_link', 'frame of targets, sensed tips and loads',
                  nonempty=True),
    ParameterSpec('strains', 'medium', "the controller's strain preset (its inverse statics)",
                  choices=('paper', 'shear', 'medium', 'full')),
    *SCENE,
    ParameterSpec('use_load_feedback', True,
                  'feed the estimated tip load forward (else solve without a tip load)'),
    ParameterSpec('use_modulus_feedback', True,
                  "solve with the estimated body moduli (else the description's)"),
    *TIP_LOAD[1:3],
    ParameterSpec('min_rod_length_ratio', _INVERSE_DEFAULTS.min_length_ratio,
                  'shortest rod a command may have, as a fraction of its rest length',
                  0.5, 1.0),
    ParameterSpec('max_rod_length_ratio', _INVERSE_DEFAULTS.max_length_ratio,
                  'longest rod a command may have, as a multiple of its rest length', 1.0, 2.0),
    ParameterSpec('max_rod_force', _INVERSE_DEFAULTS.max_rod_force,
                  "largest rod force magnitude (N) a command may need (pushes also below the "
                  "rod's buckling load)", 0.01, 1e4),
    ParameterSpec('force_weight', _INVERSE_DEFAULTS.force_weight,
                  'redundancy objective: weight of |rod forces / 1 N|^2 against |rod changes / '
                  '1 mm|^2', 0.0, 1e6),
    ParameterSpec('tip_tolerance', _INVERSE_DEFAULTS.tip_tolerance,
                  "the inverse's tip tolerance (m)", 1e-9, 1e-2),
    ParameterSpec('max_iterations', _INVERSE_DEFAULTS.max_iterations,
                  'SQP steps per goal at most (over the ticks a paused solve resumes in)', 1,
                  10000),
    ParameterSpec('solver_tolerance', 1e-10, 'statics: scaled residual tolerance', 1e-14, 1e-4),
    ParameterSpec('solve_budget', _CONTROLLER_DEFAULTS.solve_budget,
                  "s an inverse solve may take in one tick: past it, it pauses (the tick "
                  'holds) and the next tick resumes it', 1e-4, 10.0),
    ParameterSpec('correction_gain', _CONTROLLER_DEFAULTS.correction_gain,
                  "integral gain (1/s) of the correction on the sensed tip's error", 1e-3, 100.0),
    ParameterSpec('load_gain', _CONTROLLER_DEFAULTS.load_gain,
                  "rate (1/s) the feed-forward's load follows the estimates", 1e-3, 1000.0),
    ParameterSpec('load_step', _CONTROLLER_DEFAULTS.load_step,
                  'an estimated load this far (N) from the filtered one is taken at once',
                  1e-3, 100.0),
    ParameterSpec('modulus_gain', _CONTROLLER_DEFAULTS.modulus_gain,
                  "rate (1/s) the model's moduli follow the estimates (in log scale)",
                  1e-3, 1000.0),
    ParameterSpec('max_correction', _CONTROLLER_DEFAULTS.max_correction,
                  'largest correction (m) of the goal', 1e-4, 1.0),
    ParameterSpec('max_rod_speed', _CONTROLLER_DEFAULTS.max_rod_speed,
                  'fastest a command moves a rod (m/s)', 1e-4, 10.0),
    ParameterSpec('feedback_timeout', _CONTROLLER_DEFAULTS.feedback_timeout,
                  'no plausible sensed tip for this long (s): hold the last command',
                  1e-3, 60.0),
    ParameterSpec('max_feedback_error', 0.15,
                  "a sensed tip farther than this (m) from the model's tip at the command it "
                  'answers is implausible: refused (a 20 % modulus error under 300 gf puts '
                  'them tens of mm apart)', 1e-3, 1.0),
    ParameterSpec('actuation_latency', _CONTROLLER_DEFAULTS.actuation_latency,
                  's from a command to the robot following it', 0.0, 9.0),
    ParameterSpec('retry_period', _CONTROLLER_DEFAULTS.retry_period,
                  's before a goal the inverse failed or could not reach is solved again (sooner '
                  'when it moves 1 mm or the load jumps)', 1e-3, 60.0),
    DIAGNOSTICS_PERIOD,
)


NODE_PARAMETERS = {'model_node': MODEL_PARAMETERS, 'sensor_node': SENSOR_PARAMETERS,
                   'estimator_node': ESTIMATOR_PARAMETERS, 'inverse_node': INVERSE_PARAMETERS,
                   'sim_node': SIM_PARAMETERS, 'controller_node': CONTROLLER_PARAMETERS}


def check_together(params: dict[str, Any]) -> None:
    """
    Check all of a node's parameters against each other; ValueError names the parameter.

    Each is valid on its own (``validate``); a node with a tip frame needs it apart from its
    base frame.
    """
    if 'tip_frame' in params and params['tip_frame'] == params['base_frame']:
        raise ValueError(
            f"tip_frame: '{params['tip_frame']}' is also the base_frame; the two must differ"
        )
