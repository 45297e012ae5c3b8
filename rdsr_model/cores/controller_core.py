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
Transport-free core of the controller node: tip references to closed-loop rod lengths.

Each tick (the node's timer, ``rate``) a ``TipController`` (``inverse/control.py``) turns the
reference of that time into a command on ``rod_lengths``: the inverse statics under the
estimated tip load (``tip_wrench/estimated``, base axes; with ``use_load_feedback``) and
body moduli (``body_modulus/estimated``; with ``use_modulus_feedback``), aimed at
the reference plus the integral of the sensed tip's error (``tip_pose/estimated``). The
reference is the last set-point (``tip_pose/target``) or trajectory (``tip_pose/trajectory``,
nav_msgs/Path: each pose at its stamp, linear between, held after the last); nothing is sent
before one. The rods start where the actuators last said they are (``rod_lengths/measured``,
before the first command), else at their rest lengths: the first command's speed limit is
from there.

Limits: the inverse's (rod length range, rod forces within ``max_rod_force`` and buckling),
each rod's speed (``max_rod_speed``; a cut command is checked by a forward solve), and a
hold: without a plausible sensed tip for ``feedback_timeout``, or when the inverse fails, the
last command is sent again and the status says why. A sensed tip is refused when it is not
finite, not newer than the last, or farther than ``max_feedback_error`` from the model's tip at
the command it answers. Every command is checked against the length range and the speed once
more before it goes out: none outside them is ever sent. Bad input never raises, is reported,
and changes no later command.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..gvs.solver import SolverError
from ..inverse.control import ControllerOptions, ControlStep, TipController, Trajectory
from ..inverse.statics import InverseStatics
from . import messages as msgs
from .node_core import ANOTHER_ROBOT, NodeCore, check_wrench, inverse_statics
from .parameters import CONTROLLER_PARAMETERS

OPTIONS = ('correction_gain', 'load_gain', 'load_step', 'max_correction', 'max_rod_speed',
           'feedback_timeout', 'actuation_latency', 'retry_period',
           'max_feedback_error', 'modulus_gain', 'solve_budget')   # ControllerOptions'
MODULUS_RANGE = (0.1, 10.0)     # a modulus scale outside is no estimate of this robot's
INVERSE = ('robot_description', 'strains', 'gravity_enabled', 'gravity', 'base_orientation',
           'rod_compliance', 'min_rod_length_ratio', 'max_rod_length_ratio', 'max_rod_force',
           'force_weight', 'tip_tolerance', 'max_iterations', 'solver_tolerance')
MAX_POSES = 100_000     # the longest trajectory accepted
SPEED_SLACK = 1e-12     # m: rounding allowed on a speed-limited step


def _options(params: dict) -> ControllerOptions:
    """Return the controller options of a parameter set."""
    return ControllerOptions(**{name: params[name] for name in OPTIONS})


class ControllerCore(NodeCore):
    """Closed-loop rod-length commands for tip references (module docstring)."""

    SPECS, NODE = CONTROLLER_PARAMETERS, 'controller_node'

    def __init__(self, factory, publish, parameters=None):
        super().__init__(factory, publish, parameters)
        inverse = inverse_statics(self.params)
        self.rod_names = inverse.problem.rod_names
        self.modulus_names = [inverse.model.links[i].name for i in inverse.problem.modulus_links]
        self.start = inverse.problem.rest_lengths.copy()   # where the rods are before a command
        self.controller = TipController(inverse, _options(self.params), start=self.start)
        self.reference: Trajectory | None = None
        self.published: tuple[int, np.ndarray] | None = None
        self.counts = {'commands': 0, 'held': 0, 'refused_feedback': 0, 'failed': 0}
        self.last_step: ControlStep | None = None

    # -- parameters ---------------------------------------------------------
    def _prepare(self, checked: dict, params: dict) -> dict[str, Any]:
        """Build new options, or a new inverse statics of the same robot, as the change needs."""
        built: dict[str, Any] = {}
        if set(checked) & set(OPTIONS):
            built['options'] = _options(params)
        if set(checked) & set(INVERSE):
            inverse = inverse_statics(params)
            if (inverse.problem.rod_names != self.rod_names
                    or inverse.modulus_scale.size != self.inverse.modulus_scale.size):
                raise ValueError(ANOTHER_ROBOT)
            built['inverse'] = inverse
        if 'use_modulus_feedback' in checked and not params['use_modulus_feedback']:
            built['modulus_scale'] = np.ones(self.inverse.modulus_scale.size)
        return built

    @property
    def options(self) -> ControllerOptions:
        """Return the controller's options."""
        return self.controller.options

    @options.setter
    def options(self, options: ControllerOptions) -> None:
        self.controller.options = options

    @property
    def inverse(self) -> InverseStatics:
        """Return the controller's inverse statics."""
        return self.controller.inverse

    @inverse.setter
    def inverse(self, inverse: InverseStatics) -> None:
        if self.controller.load is not None:
            inverse.set_tip_wrench(self.controller.load)
        inverse.set_modulus_scale(self.controller.inverse.modulus_scale)    # same links
        self.controller.inverse = inverse

    @property
    def modulus_scale(self) -> np.ndarray:
        """Return the modulus scales the controller's model solves with."""
        return self.controller.inverse.modulus_scale

    @modulus_scale.setter
    def modulus_scale(self, scale: np.ndarray) -> None:
        """Solve with these scales, and take the next estimate as it comes (no filter)."""
        self.controller.inverse.set_modulus_scale(scale)
        self.controller.modulus_at = None

    # -- inputs -------------------------------------------------------------
    def on_target(self, msg) -> bool:
        """Take a set-point (PoseStamped, base frame): the reference from now on."""
        try:
            stamp = msgs.stamp_ns(msg)
            self._check_frame(msg.header.frame_id, 'header.frame_id')
            self.reference = Trajectory([stamp], [self._position(msg.pose, 'pose.position')])
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.ERROR, f'tip_pose/target rejected: {err}')
            return False
        return True

    def on_trajectory(self, msg) -> bool:
        """Take a trajectory (nav_msgs/Path, base frame; poses at their stamps, in order)."""
        try:
            msgs.stamp_ns(msg)
            self._check_frame(msg.header.frame_id, 'header.frame_id')
            poses = list(msg.poses)
            if not 1 <= len(poses) <= MAX_POSES:
                raise ValueError(f'poses: {len(poses)}; accepted 1 to {MAX_POSES} poses')
            stamps, positions = [], []
            for i, pose in enumerate(poses):
                stamps.append(msgs.stamp_ns(pose))
                if pose.header.frame_id:
                    self._check_frame(pose.header.frame_id, f'poses[{i}].header.frame_id')
                positions.append(self._position(pose.pose, f'poses[{i}].pose.position'))
            bad = np.flatnonzero(np.diff(stamps) <= 0)
            if bad.size:
                raise ValueError(f'poses[{bad[0] + 1}].header.stamp: not after the pose before; '
                                 'stamps must increase')
            self.reference = Trajectory(stamps, positions)
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.ERROR,
                        f'tip_pose/trajectory rejected: {err}')
            return False
        return True

    def on_feedback(self, msg) -> bool:
        """Take a sensed tip (PoseWithCovarianceStamped, base frame); False if refused."""
        try:
            stamp = msgs.stamp_ns(msg)
            self._check_frame(msg.header.frame_id, 'header.frame_id')
            tip = self._position(msg.pose.pose, 'pose.pose.position')
            reason = self.controller.feedback(stamp, tip)
        except (ValueError, AttributeError, TypeError) as err:
            reason = str(err)
            stamp = msgs.stamp_or_now(msg)
        if reason:
            self.counts['refused_feedback'] += 1
            self.report(stamp, msgs.WARN, f'tip_pose/estimated refused: {reason}')
            return False
        return True

    def on_measured_lengths(self, msg) -> bool:
        """
        Take the rods' lengths as the actuators report them (JointState position, by name).

        Before the first command they are where the rods start (each within the command's
        length range); after it, the commands say where the rods go, and they are not used.
        """
        try:
            msgs.stamp_ns(msg)
            lengths = msgs.values_by_name(msg, self.rod_names)
            inverse = self.controller.inverse
            outside = np.flatnonzero(~np.isfinite(lengths) | (lengths < inverse.low)
                                     | (lengths > inverse.high))
            if outside.size:
                i = int(outside[0])
                raise ValueError(f'{self.rod_names[i]}: {lengths[i]:.6g} m outside '
                                 f'[{inverse.low[i]:.6g}, {inverse.high[i]:.6g}] m '
                                 '(min_rod_length_ratio, max_rod_length_ratio)')
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.ERROR,
                        f'rod_lengths/measured rejected: {err}')
            return False
        if self.published is None:
            self.controller.command = lengths.copy()
            self.start = lengths.copy()
        return True

    def on_modulus(self, msg) -> bool:
        """Take estimated modulus scales (JointState position, by module) for the model."""
        try:
            stamp = msgs.stamp_ns(msg)
            names = self.modulus_names
            scale = msgs.values_by_name(msg, names)
            low, high = MODULUS_RANGE
            bad = np.flatnonzero(~((scale >= low) & (scale <= high)))
            if bad.size:
                raise ValueError(f'{names[bad[0]]}: {scale[bad[0]]:.6g} outside [{low:g}, '
                                 f'{high:g}] (a scale of the description\'s modulus)')
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.ERROR,
                        f'body_modulus/estimated rejected: {err}')
            return False
        if self.params['use_modulus_feedback']:
            self.controller.set_modulus_scale(stamp, scale)
        return True

    def on_tip_wrench(self, msg) -> bool:
        """Take an estimated tip load (WrenchStamped, base axes) for the feed-forward."""
        try:
            stamp = msgs.stamp_ns(msg)
            frame, wrench = msgs.read_wrench(msg)
            self._check_frame(frame, 'header.frame_id')
            check_wrench(wrench, self.params)
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.ERROR, f'tip_wrench/estimated rejected: '
                        f'{err}')
            return False
        if self.params['use_load_feedback']:
            self.controller.set_tip_wrench(stamp, wrench)
        return True

    # -- the clock ------------------------------------------------------------
    def tick(self, stamp: int) -> bool:
        """Send the command for the reference at ``stamp`` (ns); True if one was published."""
        started = time.perf_counter()
        try:
            msgs.check_stamp(stamp)
        except ValueError as err:
            self.report(time.time_ns(), msgs.ERROR, f'tick rejected: {err}')
            return False
        if self.reference is None:
            self.report(stamp, msgs.OK, 'waiting for a target')
            return False
        if self.published is not None and stamp <= self.published[0]:
            self.report(stamp, msgs.ERROR, 'tick rejected: not after the last command')
            return False
        try:
            step = self.controller.tick(stamp, self.reference.at(stamp))
        except (ValueError, ArithmeticError, SolverError, np.linalg.LinAlgError) as err:
            self.counts['failed'] += 1
            self.report(stamp, msgs.ERROR, f'control step failed: {err}')
            return False
        self.last_step = step       # its lengths: a command, or the one held (the rods start)
        problem = self._outside_limits(stamp, step.lengths)
        if problem:
            self.counts['failed'] += 1
            self.report(stamp, msgs.ERROR, f'command not sent: {problem}', started)
            return False
        self.publish('rod_lengths', msgs.joint_state(self.factory, stamp, self.rod_names,
                                                     position=step.lengths))
        self.published = (stamp, step.lengths.copy())
        self.counts['held' if step.held else 'commands'] += 1
        level = msgs.WARN if step.held or not step.reachable else msgs.OK
        self.report(stamp, level, ('holding: ' if step.held else '') + step.reason, started)
        return True

    # -- internals ----------------------------------------------------------
    def _check_frame(self, frame, field: str) -> None:
        """Raise ValueError unless ``frame`` is the base frame."""
        if str(frame) != self.params['base_frame']:
            raise ValueError(f"{field} '{frame}': expected the base frame "
                             f"'{self.params['base_frame']}'")

    @staticmethod
    def _position(pose, field: str) -> np.ndarray:
        """Return a Pose's position; ValueError names the field when it is not finite."""
        p = pose.position
        position = np.array([p.x, p.y, p.z], dtype=float)
        if not np.all(np.isfinite(position)):
            raise ValueError(f'{field}: values must be finite numbers')
        return position

    def _outside_limits(self, stamp: int, lengths: np.ndarray) -> str | None:
        """Say which limit a command breaks (length range, rod speed), or None."""
        inverse = self.controller.inverse
        names = self.rod_names
        outside = np.flatnonzero(~np.isfinite(lengths) | (lengths < inverse.low)
                                 | (lengths > inverse.high))
        if outside.size:
            i = int(outside[0])
            return (f'{names[i]}: {lengths[i]:.6g} m outside [{inverse.low[i]:.6g}, '
                    f'{inverse.high[i]:.6g}] m (min_rod_length_ratio, max_rod_length_ratio)')
        last_stamp, last = self.published if self.published is not None else (
            None, self.start)
        reach = (self.options.max_rod_speed * (stamp - last_stamp) * 1e-9
                 if last_stamp is not None else 0.0)
        fast = np.flatnonzero(np.abs(lengths - last) > reach + SPEED_SLACK)
        if fast.size:
            i = int(fast[0])
            return (f'{names[i]}: a step of {1e3 * (lengths[i] - last[i]):.6g} mm, more than '
                    f'{1e3 * reach:.6g} mm at max_rod_speed {self.options.max_rod_speed:g} m/s')
        return None

    def report(self, stamp: int, level: int, message: str, started: float | None = None) -> None:
        """Publish the controller's status (also used by the transports for errors)."""
        if not self.status.would_publish(stamp, level):
            return
        c = self.controller
        values = dict(self.counts, reference='none' if self.reference is None else (
            'set-point' if self.reference.stamps.size == 1 else 'trajectory'),
            correction_mm=' '.join(msgs.number(1e3 * v, '.3f') for v in c.correction),
            load_n=('none' if c.load is None
                    else ' '.join(msgs.number(v, '.3f') for v in c.load[:3])),
            modulus_scale=' '.join(msgs.number(v, '.4f') for v in c.inverse.modulus_scale),
            feedback_age_ms=('none' if c.sensed_at is None
                             else f'{1e-6 * (stamp - c.sensed_at):.1f}'))
        step = self.last_step
        if step is not None:
            values.update(goal_m=' '.join(msgs.number(v, '.6f') for v in step.goal),
                          speed_limited=step.speed_limited, reachable=step.reachable,
                          solve_time_ms=f'{1e3 * step.solve_time_s:.3f}')
        if started is not None:
            values['callback_time_ms'] = f'{1e3 * (time.perf_counter() - started):.3f}'
        self.status.report(stamp, level, message, values)
