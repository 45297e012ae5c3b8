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
Transport-free core of the tip-load estimator node.

Each measured set of sensor lengths (``pss_lengths/measured``) is paired with the last rod
command and, when fresh, the last measured rod forces, and turns into an estimate of the tip
load (``inverse/tip_load.py``), warm from the last good one: ``tip_wrench/estimated``
(stamped with the measurement's stamp, in ``base_frame`` or ``tip_frame`` axes), its
covariance, and a status with the observability. With each estimate goes the sensed state, the
model at the estimated load (same stamp; poses in ``base_frame``): ``backbone/estimated``
(sampled as the model node's ``backbone``), ``tip_pose/estimated`` with the covariance the
wrench's propagates to, and the sensors' ``pss_lengths/fitted``, ``pss_lengths/residual``
(measured - tare offset - fitted; NaN: left out) and ``pss_strains/estimated``. A tare request
makes the next measurement the unloaded reference; with a ``calibration`` file the core starts
from the tare recorded there and records each new one in it. Each module's body modulus is
estimated with the load, about a prior scale (1, or the calibration file's), and published
with each plausible, consistent estimate (``body_modulus/estimated``: by module, the scale of
the description's modulus; the controller's feed-forward takes it); with
``self_calibration`` the prior moves a little toward each consistent estimate where the data
fix the modulus, and is recorded in the calibration file now and then. A fit the model cannot
explain within its noise (the consistency check) is published with a WARN. Bad input never
raises, is reported, and changes no later estimate; nor does a measurement without a good
estimate (failed, or implausible): only a good one moves the warm start, and takes a requested
tare.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..gvs.checks import PUSH_LIMIT, ValidityCheck, ValidityLimits, rod_buckling_loads
from ..gvs.model import RobotModel
from ..gvs.sampling import ShapeSampler, sensor_lengths, strains_of
from ..gvs.scene import ROD_COMPLIANCE
from ..gvs.solver import SolverError, SolverOptions
from ..inverse.tip_load import (CONVERGED, MODULUS_RESOLVED, PLAUSIBLE_MISFIT, WRENCH_NAMES,
                                EstimatorOptions, TipLoadEstimate, TipLoadEstimator)
from ..gvs.yaml_config import ConfigError
from ..maths.rotations import matrix_to_quaternion
from . import messages as msgs
from .node_core import ANOTHER_ROBOT, broadcast_frames, NodeCore, check_range, robot_of
from .pss_calibration import (modulus_scales, record_modulus, record_tare, recorded_noise,
                              tare_offsets)
from .parameters import ESTIMATOR_PARAMETERS
from .topics import TRANSFORMS

_KEEP = {'base_frame', 'tip_frame', 'diagnostics_period', 'use_rod_forces', 'rod_force_timeout',
         'min_length_ratio', 'max_length_ratio', 'max_rod_force', 'record_tare',
         'backbone_samples', 'self_calibration', 'self_calibration_gain',
         'self_calibration_period'}
#         (changes that need no new estimator)


def _estimator(params: dict) -> TipLoadEstimator:
    """Build the estimator a parameter set describes; ConfigError names the parameter."""
    description, ladder = robot_of(params)
    model = RobotModel(ladder[0].apply(description))
    unknowns = WRENCH_NAMES[:3] if params['estimate'] == 'force' else WRENCH_NAMES
    # The calibration's residual per sensor where it records one, sensor_noise at least.
    noise = np.fmax(recorded_noise(params['calibration'], [s.name for s in model.sensors]),
                    params['sensor_noise'])
    options = EstimatorOptions(unknowns=unknowns, sensor_noise=tuple(noise.tolist()),
                               rod_force_noise=params['rod_force_noise'],
                               prior_std=params['prior_std'], weak_std=params['weak_std'],
                               modulus_std=params['modulus_std'],
                               time_budget=params['estimate_time_budget'])
    gravity = params['gravity'] if params['gravity_enabled'] else [0.0, 0.0, 0.0]
    solver = SolverOptions(tolerance=params['solver_tolerance'],
                           time_budget=params['solve_time_budget'])
    estimator = TipLoadEstimator(model, gravity, params['estimate_frame'], solver, options,
                                 rod_compliance=ROD_COMPLIANCE[params['rod_compliance']])
    estimator.warm_up()     # loads the compiled kernels: the first estimate has its budget
    return estimator


def _validity(model: RobotModel, params: dict) -> ValidityCheck:
    """Return the validity checks of the sensed equilibria (rod forces to max_rod_force)."""
    check = ValidityCheck(model, ValidityLimits(max_rod_force=params['max_rod_force']))
    check.warnings(np.zeros(model.dof), np.zeros(len(model.rods)))     # loads its kernel
    return check


def _sampler(model: RobotModel, samples: int) -> ShapeSampler:
    """Return the backbone sampler, the compiled kernels of its outputs loaded (at rest)."""
    sampler = ShapeSampler(model, samples)
    matrix_to_quaternion(sampler.poses(np.zeros(model.dof))[0][:, :3, :3])
    return sampler


def _buckling(model: RobotModel) -> np.ndarray:
    """Return each actuated rod's buckling load in its channel (N): the most it can push."""
    return rod_buckling_loads(model)[[rod.actuated for rod in model.rods]]


def check_plausible(field: str, model: RobotModel, measured: np.ndarray, min_ratio: float,
                    max_ratio: float) -> np.ndarray:
    """
    Return measured sensor lengths (m, NaN: not measured) if each is plausible.

    ValueError names the first one outside [min_ratio, max_ratio] times its rest length (the
    nodes' ``min_length_ratio`` and ``max_length_ratio``).
    """
    rest = model.sensor_rest_lengths
    return check_range(field, [sensor.name for sensor in model.sensors], measured,
                       min_ratio * rest, max_ratio * rest, 'm',
                       f'min_length_ratio {min_ratio:g}, max_length_ratio {max_ratio:g} of its '
                       'rest length')


class EstimatorCore(NodeCore):
    """Estimates the tip load from measured sensor lengths and publishes it with its spread."""

    SPECS, NODE = ESTIMATOR_PARAMETERS, 'estimator_node'

    def __init__(self, factory, publish, parameters=None):
        super().__init__(factory, publish, parameters)
        self.estimator = _estimator(self.params)
        model = self.estimator.model
        self.rod_names = [rod.name for rod in model.rods if rod.actuated]
        self.buckling = _buckling(model)
        self.validity = _validity(model, self.params)
        self.sampler = _sampler(model, self.params['backbone_samples'])
        self.sensor_names = [sensor.name for sensor in model.sensors]
        self.command: np.ndarray | None = None
        self.rod_forces: tuple[int, np.ndarray] | None = None      # stamp, forces
        self.offsets = tare_offsets(self.params['calibration'], self.sensor_names)
        self.modulus_prior = modulus_scales(self.params['calibration'],
                                            self.estimator.modulus_names)
        self.learned = 0                # estimates the self-calibration moved the prior by
        self.recorded_stamp: int | None = None     # of the last record of the learned scales
        self.tare_requested = False
        self.left_out: list[str] = []           # sensors missing from the last measurement
        self.last_good: TipLoadEstimate | None = None
        self.estimated = 0
        self.implausible = 0    # of the estimated: published with a WARN, not warm-started from
        self.inconsistent = 0   # of the plausible: the model does not fit within the noise
        self.failed = 0

    # -- parameters ---------------------------------------------------------
    def _prepare(self, checked: dict, params: dict) -> dict[str, Any]:
        """Build a new estimator (same robot) and tare offsets where the change needs them."""
        built = {}
        if set(checked) - _KEEP:
            built.update(estimator=_estimator(params), last_good=None)
            built['buckling'] = _buckling(built['estimator'].model)
            built['validity'] = _validity(built['estimator'].model, params)
        if 'max_rod_force' in checked and 'validity' not in built:
            built['validity'] = _validity(self.estimator.model, params)
        if 'estimator' in built or 'backbone_samples' in checked:
            model = built.get('estimator', self.estimator).model
            built['sampler'] = _sampler(model, params['backbone_samples'])
        if 'calibration' in checked:
            built['offsets'] = tare_offsets(params['calibration'], self.sensor_names)
            built['modulus_prior'] = modulus_scales(params['calibration'],
                                                    self.estimator.modulus_names)
        if 'estimator' in built and (
                [s.name for s in built['estimator'].model.sensors] != self.sensor_names):
            raise ValueError(ANOTHER_ROBOT)
        return built

    # -- inputs -------------------------------------------------------------
    def on_rod_lengths(self, msg) -> bool:
        """Keep the rod command the next measurements are paired with."""
        return self._keep_command(msg, self.rod_names, self.estimator.solver)

    def on_rod_forces(self, msg) -> bool:
        """Keep measured rod forces (effort, N) for the next measurements."""
        try:
            stamp = msgs.stamp_ns(msg)
            forces = self._plausible_forces(msgs.values_by_name(msg, self.rod_names, 'effort'))
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.ERROR,
                        f'rod_forces/measured rejected: {err}')
            return False
        self.rod_forces = (stamp, forces)
        return True

    def on_tare(self, msg=None) -> None:
        """Tare on the next measurement: the tip is known to be unloaded then."""
        self.tare_requested = True

    def on_measured(self, msg) -> bool:
        """Estimate the tip load for a measurement; True if an estimate was published."""
        started = time.perf_counter()
        stamp = msgs.stamp_or_now(msg)
        try:
            msgs.stamp_ns(msg)
            measured = self._plausible(msgs.values_by_name(msg, self.sensor_names, partial=True))
        except (ValueError, AttributeError, TypeError) as err:
            self.report(stamp, msgs.ERROR, f'pss_lengths/measured rejected: {err}')
            return False
        self.left_out = [n for n, v in zip(self.sensor_names, measured) if np.isnan(v)]
        if self.command is None:
            self.report(stamp, msgs.WARN, 'no rod_lengths command yet: nothing to estimate')
            return False
        # Nothing of the core changes before the estimate is good: a requested tare is tried
        # on this measurement and taken only with a good estimate (the next one tries again).
        offsets, previous, tare = self.offsets, self.last_good, self.tare_requested
        untaken = '; the tare is not taken: the next measurement tries it' if tare else ''
        try:
            if tare:
                tared = self.estimator.tare(self.command, measured, self.modulus_prior)
                offsets = np.where(np.isnan(tared), offsets, tared)     # unmeasured: kept
                previous = None
            estimate = self.estimator.estimate(self.command, measured, self._fresh_forces(stamp),
                                               offsets, previous, self.modulus_prior)
        except (ValueError, ArithmeticError, SolverError) as err:
            self.report(stamp, msgs.ERROR, f'estimate rejected: {err}{untaken}')
            return False
        if not estimate.converged:
            self.report(stamp, msgs.ERROR, f'estimate failed: {estimate.reason}{untaken}',
                        estimate)
            return False
        if estimate.plausible:
            self.last_good = estimate       # warm starts only from fits that explain their data
            if tare:
                self.offsets, self.tare_requested = offsets, False
                self.report(stamp, msgs.OK, 'tared: the tip taken as unloaded now')
                self._record_tare(stamp)
            if estimate.consistent:
                self._learn(stamp, estimate)
            else:
                self.inconsistent += 1
        else:
            self.implausible += 1
        self.estimated += 1
        frame = self.params['base_frame' if self.params['estimate_frame'] == 'base'
                            else 'tip_frame']
        self.publish('tip_wrench/estimated',
                     msgs.wrench_stamped(self.factory, stamp, frame, estimate.wrench))
        self.publish('tip_wrench/estimated/covariance',
                     msgs.matrix_array(self.factory, estimate.covariance))
        self._publish_sensed(stamp, estimate, measured - offsets)
        if (estimate.plausible and estimate.consistent        # a model that fits its data,
                and estimate.modulus_covariance.size):          # its moduli estimated
            self.publish('body_modulus/estimated', msgs.joint_state(
                self.factory, stamp, list(self.estimator.modulus_names),
                position=estimate.modulus_scale))
        # A weak direction is a property of the scene (the axial force of a straight robot),
        # not a fault: said in every status, at the OK statuses' rate.
        weak = estimate.observability.weak
        message = 'estimated' + ('; weakly observable: ' + '; '.join(weak) if weak else '')
        level = msgs.OK
        if not estimate.plausible:
            level = msgs.WARN
            message = (f'estimate implausible: the data misfit is {estimate.misfit:.3g} noise '
                       f'deviations (at most {PLAUSIBLE_MISFIT:g} expected): another '
                       f'equilibrium, or the model or the calibration is off{untaken}')
        elif not estimate.consistent:
            level = msgs.WARN
            message = ('estimate inconsistent: normalised misfit '
                       f'{estimate.normalised_misfit:.3g}, more than noise gives: the model no '
                       'longer fits the data (a modulus beyond its prior, a load not at the '
                       'tip, a sensor or its tare off)')
        if estimate.reason != CONVERGED:        # work skipped at the time budget, or the moduli
            message += f' ({estimate.reason})'
        result = estimate.result        # the equilibrium the sensed state is: past a limit?
        concerns = self.validity.warnings(result.q, result.rod_forces, result.condition)
        if concerns:
            level, message = msgs.WARN, '; '.join([message] + concerns)
        self.report(stamp, level, message, estimate, time.perf_counter() - started)
        return True

    @property
    def frames(self) -> list[str]:
        """Return the child frames broadcast on /tf (none without tf2_msgs or publish_tf)."""
        return broadcast_frames(self.factory, self.estimator.model, self.params,
                                self.params['tf_prefix'] + 'tip')

    # -- internals ----------------------------------------------------------
    def _publish_sensed(self, stamp: int, estimate: TipLoadEstimate, tared: np.ndarray) -> None:
        """Publish the model's shape, tip and sensors at an estimate; ``tared``: measured - c."""
        f, frame, model = self.factory, self.params['base_frame'], self.estimator.model
        q = estimate.result.q
        backbone, tip, ends = self.sampler.frames(q)
        fitted = sensor_lengths(model, q)
        self.publish('backbone/estimated', msgs.pose_array(f, stamp, frame, backbone))
        self.publish('tip_pose/estimated', msgs.pose_with_covariance_stamped(
            f, stamp, frame, tip, estimate.tip_covariance))
        frames = self.frames
        if frames:
            self.publish(TRANSFORMS.name, msgs.transforms(f, stamp, frame, frames,
                                                          np.concatenate([ends, tip[None]])))
        for topic, values in (('pss_lengths/fitted', fitted),
                              ('pss_lengths/residual', tared - fitted),
                              ('pss_strains/estimated', strains_of(model, fitted))):
            self.publish(topic, msgs.joint_state(f, stamp, self.sensor_names, position=values))

    def _plausible(self, measured: np.ndarray) -> np.ndarray:
        """Return measured lengths; ValueError for one outside the plausible length ratios."""
        return check_plausible('position', self.estimator.model, measured,
                               self.params['min_length_ratio'], self.params['max_length_ratio'])

    def _plausible_forces(self, forces: np.ndarray) -> np.ndarray:
        """Return measured rod forces (N); ValueError for one beyond max_rod_force or buckling."""
        largest = self.params['max_rod_force']
        return check_range('effort', self.rod_names, forces,
                           -np.minimum(self.buckling, largest), np.full(forces.size, largest),
                           'N', f'max_rod_force {largest:g} N; {PUSH_LIMIT}')

    def _learn(self, stamp: int, estimate: TipLoadEstimate) -> None:
        """Move the modulus prior toward a consistent estimate where the data fix it."""
        if not self.params['self_calibration'] or not estimate.modulus_covariance.size:
            return
        fixed = estimate.observability.modulus_resolution <= MODULUS_RESOLVED
        if not np.any(fixed):
            return
        gain = self.params['self_calibration_gain']
        log_prior = np.log(self.modulus_prior)
        self.modulus_prior = np.exp(np.where(
            fixed, log_prior + gain * (np.log(estimate.modulus_scale) - log_prior), log_prior))
        self.learned += 1
        path = self.params['calibration']
        if path and (self.recorded_stamp is None or stamp - self.recorded_stamp
                     >= self.params['self_calibration_period'] * 1e9):
            self.recorded_stamp = stamp
            try:
                record_modulus(path, dict(zip(self.estimator.modulus_names, self.modulus_prior)),
                               self.learned, stamp)
            except (ConfigError, OSError) as err:
                self.report(stamp, msgs.ERROR, f'modulus scales not recorded in {path}: {err}')

    def _record_tare(self, stamp: int) -> None:
        """Write the tare into the calibration file, when there is one and it is wanted."""
        path = self.params['calibration']
        if not path or not self.params['record_tare']:
            return
        try:
            record_tare(path, dict(zip(self.sensor_names, self.offsets)), self.command, stamp)
        except (ConfigError, OSError) as err:
            self.report(stamp, msgs.ERROR, f'tare not recorded in {path}: {err}')

    def _modulus_values(self, estimate: TipLoadEstimate) -> dict:
        """Return each module's modulus scale, its 95 % interval and how well the data fix it."""
        names = self.estimator.modulus_names
        values = {f'modulus_scale_{n}': f'{s:.4g}' for n, s in zip(names, estimate.modulus_scale)}
        values.update({f'modulus_prior_{n}': f'{s:.4g}'
                       for n, s in zip(names, self.modulus_prior)})
        values['self_calibrated_estimates'] = self.learned
        if estimate.modulus_covariance.size:
            for name, (low, high), ratio in zip(names, estimate.modulus_interval(),
                                                estimate.observability.modulus_resolution):
                values[f'modulus_interval_{name}'] = f'{low:.4g} {high:.4g}'
                values[f'modulus_resolution_{name}'] = f'{ratio:.3g}'
        return values

    def _fresh_forces(self, stamp: int) -> np.ndarray | None:
        if not self.params['use_rod_forces'] or self.rod_forces is None:
            return None
        forces_stamp, forces = self.rod_forces
        if abs(stamp - forces_stamp) > self.params['rod_force_timeout'] * 1e9:
            return None
        return forces

    def report(self, stamp: int, level: int, message: str,
               estimate: TipLoadEstimate | None = None, elapsed: float | None = None) -> None:
        """Publish the estimator status (also used by the transports for unexpected errors)."""
        self.failed += level == msgs.ERROR
        values = {'estimated': self.estimated, 'failed': self.failed,
                  'implausible': self.implausible, 'inconsistent': self.inconsistent,
                  'left_out': ' '.join(self.left_out) or 'none',
                  'has_estimate': self.last_good is not None,
                  'rod_forces': self._fresh_forces(stamp) is not None,
                  'tared': bool(np.any(self.offsets != 0.0))}
        if estimate is not None:
            values.update(converged=estimate.converged, iterations=estimate.iterations,
                          solve_time_ms=f'{1e3 * estimate.solve_time_s:.3f}')
            if estimate.converged:
                observability = estimate.observability
                values.update(
                    sensor_residual_rms_mm=f'{1e3 * estimate.sensor_residual_rms:.4f}',
                    misfit=f'{estimate.misfit:.3g}',
                    normalised_misfit=f'{estimate.normalised_misfit:.3g}',
                    consistent=estimate.consistent,
                    singular_values=' '.join(msgs.number(v) for v in
                                             observability.singular_values),
                    weak=('; '.join(observability.weak) or 'none'),
                    **{f'std_{name}': msgs.number(float(np.sqrt(estimate.covariance[i, i])))
                       for i, name in enumerate(WRENCH_NAMES)},
                    **self._modulus_values(estimate))
        if elapsed is not None:
            values['callback_time_ms'] = f'{1e3 * elapsed:.3f}'
        self.status.report(stamp, level, message, values)
