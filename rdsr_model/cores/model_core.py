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
Transport-free core of the model node.

It takes message-shaped inputs (rclpy or rosbags messages) and hands
message-shaped outputs to ``publish(topic, message)``. The live rclpy node and
the offline replay both drive it. Bad input never raises: no shape is
published for it, the last good estimate stays, and the reason goes to
``diagnostics``.
"""

from __future__ import annotations

import math
import time
from typing import Any, NamedTuple

import numpy as np

from ..gvs.checks import (KeptStability, Stability, ValidityCheck, ValidityLimits,
                          rod_compliance_effect, stability)
from ..gvs.model import RobotModel
from ..gvs.sampling import ShapeSampler, sensor_lengths, strains_of
from ..gvs.scene import ROD_COMPLIANCE, Scene
from ..gvs.solver import OUT_OF_TIME, SolverOptions, StaticResult, StaticsSolver
from ..gvs.statics import StaticsProblem
from ..gvs.strain_presets import StrainSet
from ..gvs.strain_selection import Selection, StrainSelector
from ..maths.rotations import matrix_to_quaternion
from . import messages as msgs
from .markers import backbone_markers
from .node_core import broadcast_frames, NodeCore, robot_of
from .parameters import MODEL_PARAMETERS
from .topics import TRANSFORMS

_REBUILD = {
    'robot_description',
    'max_material_strain',
    'max_rod_force',
    'strains',
    'strain_tolerance',
    'strain_sensor_tolerance',
    'bending_order',
    'stretch_order',
    'torsion_order',
    'shear_order',
    'intervals',
    'zanna_order',
    'gravity_enabled',
    'gravity',
    'base_orientation',
    'rod_compliance',
    'solver_tolerance',
    'max_iterations',
    'solve_time_budget',
    'min_rod_length_ratio',
    'max_rod_length_ratio',
    'warm_start',
    'backbone_samples',
}

# The smallest scaled stiffness eigenvalue (1: as stiff as at rest) below which the solver's
# last Jacobian, perhaps a chord step's from a few mm of rod travel back, does not decide the
# stability: the Jacobian at the solution does.
STALE_JACOBIAN_MARGIN = 0.1

_PHYSICS = _REBUILD - {'max_material_strain', 'max_rod_force', 'solver_tolerance',
                       'max_iterations', 'solve_time_budget', 'min_rod_length_ratio',
                       'max_rod_length_ratio', 'warm_start', 'backbone_samples'}


class _Rung(NamedTuple):
    """What the outputs of one rung's answers need: its model, sampler and validity check."""

    model: RobotModel
    sampler: ShapeSampler
    validity: ValidityCheck


class _Estimator:
    """The strain selector and the output helpers of its rungs, for one parameter set."""

    def __init__(self, params: dict):
        custom = StrainSet.of('custom', params['intervals'], params['zanna_order'],
                              **strain_orders(params))
        description, ladder = robot_of(params, custom)
        gravity = np.array(params['gravity']) if params['gravity_enabled'] else np.zeros(3)
        self.options = SolverOptions(
            tolerance=params['solver_tolerance'],
            max_iterations=params['max_iterations'],
            warm_start=params['warm_start'],
            min_length_ratio=params['min_rod_length_ratio'],
            max_length_ratio=params['max_rod_length_ratio'],
            time_budget=params['solve_time_budget'],
        )
        scene = Scene(gravity=gravity, rod_compliance=ROD_COMPLIANCE[params['rod_compliance']])
        self.selector = StrainSelector(description, scene, self.options,
                                       ladder, params['strain_tolerance'],
                                       params['strain_sensor_tolerance'])
        self.limits = ValidityLimits(max_material_strain=params['max_material_strain'],
                                     max_rod_force=params['max_rod_force'])
        self.samples = params['backbone_samples']
        self.rungs: dict[int, _Rung] = {}
        model = self.rung(0).model
        self.actuated = np.array([rod.actuated for rod in model.rods], dtype=bool)
        self.rod_names = [rod.name for rod in model.rods if rod.actuated]
        self.sensor_names = [sensor.name for sensor in model.sensors]

    @property
    def model(self) -> RobotModel:
        """Return the model of the current rung (rods and sensors are those of every rung)."""
        return self.rung(self.selector.current).model

    def rung(self, k: int) -> _Rung:
        """Return the output helpers of rung k, built on first use."""
        if k not in self.rungs:
            model = self.selector.rung(k).model
            self.rungs[k] = _Rung(model, ShapeSampler(model, self.samples, span_points=2),
                                  ValidityCheck(model, self.limits))
        return self.rungs[k]

    def warm_up(self) -> None:
        """
        Build every rung; solve, check and sample a shape near rest, untimed.

        Each rung is solved with and without a tip load, and its shape made into what the
        outputs need: poses, their quaternions and the sensor lengths. So the models are built
        and the compiled kernels loaded before the first command, whose solve would otherwise
        spend its time budget on them (and its checks tens of ms).
        """
        for k in range(len(self.selector.ladder)):
            model = self.selector.rung(k).model
            for wrench in (None, np.r_[1e-3, np.zeros(5)]):
                problem = StaticsProblem(model, self.selector.scene.with_changes(
                    tip_wrench=wrench))
                result = StaticsSolver(problem, self.options).warm_up()     # untimed
                if result.converged:
                    stability(problem, result.x, result.lengths, result.jacobian)
                    if problem.active_index.size and not problem.rod_compliance:
                        rod_compliance_effect(problem, result.x, result.lengths,
                                              result.jacobian)      # a decision's kernels
            rung, q = self.rung(k), np.zeros(model.dof)
            backbone, _, _ = rung.sampler.shape(q)
            matrix_to_quaternion(backbone[:, :3, :3])
            sensor_lengths(model, q)
            rung.validity.warnings(q, np.zeros(len(model.rods)))


def strain_orders(params: dict) -> dict[str, int]:
    """Return the strain orders the custom-strain parameters ask for (-1: not modelled)."""
    return {'stretch': params['stretch_order'], 'bend_y': params['bending_order'],
            'bend_z': params['bending_order'], 'torsion': params['torsion_order'],
            'shear_y': params['shear_order'], 'shear_z': params['shear_order']}


class ModelCore(NodeCore):
    """Solves on each rod-length command and publishes shape, forces, sensors and diagnostics."""

    SPECS, NODE = MODEL_PARAMETERS, 'model_node'

    def __init__(self, factory, publish, parameters=None):
        super().__init__(factory, publish, parameters)
        self.estimator = _Estimator(self.params)
        self.estimator.warm_up()
        self.last_good: StaticResult | None = None
        self.cold_next = False  # the last solve ran out of time from last_good: start cold
        self.load: tuple[int, str, np.ndarray] | None = None  # stamp, 'base'|'tip', wrench
        self.solved = 0
        self.failed = 0
        self._last_markers: int | None = None   # stamp of the last marker array published
        self.stability = KeptStability(STALE_JACOBIAN_MARGIN)

    @property
    def frames(self) -> list[str]:
        """Return the child frames broadcast on /tf (none without tf2_msgs or publish_tf)."""
        return broadcast_frames(self.factory, self.estimator.model, self.params,
                                self.params['tip_frame'])

    # -- parameters ---------------------------------------------------------
    def _prepare(self, checked: dict, params: dict) -> dict[str, Any]:
        """Build a new estimator when the change needs one; other physics drop last_good."""
        if not _REBUILD & set(checked):
            return {}
        estimator = _Estimator(params)
        estimator.warm_up()
        if _PHYSICS & set(checked):     # other physics: the next solve follows its load path
            return {'estimator': estimator, 'last_good': None}
        return {'estimator': estimator}

    # -- inputs -------------------------------------------------------------
    def on_tip_wrench(self, msg) -> bool:
        """Keep a tip load; reject (with a diagnostic) a bad stamp, frame or value."""
        try:
            stamp = msgs.stamp_ns(msg)
            frame, wrench = msgs.read_wrench(msg)
            if frame == self.params['base_frame']:
                kind = 'base'
            elif frame == self.params['tip_frame']:
                kind = 'tip'
            else:
                raise ValueError(
                    f"header.frame_id '{frame}' is neither the base frame "
                    f"'{self.params['base_frame']}' nor the tip frame '{self.params['tip_frame']}'"
                )
            self._check_wrench(wrench)
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.WARN, f'tip_wrench rejected: {err}')
            return False
        self.load = (stamp, kind, wrench)
        return True

    def on_rod_lengths(self, msg) -> bool:
        """Solve for a command; True if a shape was published."""
        started = time.perf_counter()
        est = self.estimator
        try:
            stamp = msgs.stamp_ns(msg)  # a stamp that Time cannot hold is bad input
        except (ValueError, AttributeError, TypeError) as err:
            self.report(time.time_ns(), msgs.ERROR, f'rod_lengths rejected: {err}')
            return False
        try:
            lengths = msgs.values_by_name(msg, est.rod_names)
        except (ValueError, AttributeError, TypeError) as err:
            self.report(stamp, msgs.ERROR, f'rod_lengths rejected: {err}')
            return False
        load_state, frame, wrench = self._load_for(stamp)
        try:
            selection = est.selector.solve(lengths, frame, wrench,
                                           None if self.cold_next else self.last_good)
        except ValueError as err:
            self.report(stamp, msgs.ERROR, f'rod_lengths rejected: {err}', load_state)
            return False
        result = selection.result
        if not result.converged:
            # Out of time from the last answer (its branch ends past a fold, say, and the cold
            # start had no time left), later commands would fail the same way from it: the next
            # one starts cold. Other failures (a command no branch reaches) change nothing.
            self.cold_next = (self.last_good is not None
                              and result.reason.startswith(OUT_OF_TIME))
            self.report(stamp, msgs.ERROR, f'solver failed: {result.reason}', load_state, result,
                        selection=selection)
            return False
        self.cold_next = False
        rung = est.rung(selection.rung)
        try:
            # The solver's last Jacobian spares an evaluation on the callback's path where its
            # verdict is clear, made once while it is kept; near critical J at x decides.
            check = self.stability(result.problem, result.x, lengths, result.jacobian)
            concerns = rung.validity.warnings(result.q, result.rod_forces, result.condition)
        except (ValueError, np.linalg.LinAlgError) as err:
            check, concerns = None, [f'equilibrium checks failed: {err}']
        if check is None or check.stable:
            self.last_good = result     # warm starts stay on stable branches
        self.solved += 1
        self._publish_estimate(stamp, result, rung)
        for beyond in (est.selector.beyond_tolerance(selection.estimate),
                       est.selector.rods.warning(result.problem)):
            if beyond:
                concerns.insert(0, beyond)
        if check is not None and not check.stable:
            concerns.insert(0, f'unstable equilibrium (smallest scaled stiffness eigenvalue '
                               f'{check.min_eigenvalue:.3g})')
        if result.branch_end is not None:
            concerns.insert(0, f"snap-through, or nearly: the last answer's branch could not be "
                               f'followed past {result.branch_end:.3g} of this command step (its '
                               'stiffness vanishes near there); answered on the branch of the '
                               'unloaded state')
        if load_state == 'stale':
            concerns.insert(0, 'tip load stale, solved without it')
        # Still published: the model's answer, flagged where it is past its limits.
        level = msgs.WARN if concerns else msgs.OK
        message = '; '.join(concerns) if concerns else 'converged'
        self.report(stamp, level, message, load_state, result, time.perf_counter() - started,
                    check, selection)
        return True

    # -- internals ----------------------------------------------------------
    def _check_wrench(self, wrench: np.ndarray) -> None:
        """Raise ValueError, naming the field, for a wrench not finite or beyond the bounds."""
        if not np.all(np.isfinite(wrench)):
            raise ValueError('wrench: values must be finite numbers')
        for part, values, name, unit in (
            ('force', wrench[:3], 'max_tip_force', 'N'),
            ('torque', wrench[3:], 'max_tip_moment', 'N m'),
        ):
            bound = self.params[name]
            if math.hypot(*values) > bound:
                raise ValueError(
                    f'wrench.{part}: {values.tolist()} {unit}; accepted a magnitude of at most '
                    f'{bound:g} {unit} ({name})'
                )

    def _load_for(self, stamp: int) -> tuple[str, str | None, np.ndarray | None]:
        """Return the load state, and the frame and wrench to solve with (zero ones included)."""
        if not self.params['tip_load_enabled']:
            return 'disabled', None, None
        if self.load is None:
            return 'none', None, None
        load_stamp, kind, wrench = self.load
        if abs(stamp - load_stamp) > self.params['load_timeout'] * 1e9:
            return 'stale', None, None
        return kind, kind, wrench

    def _publish_estimate(self, stamp: int, result: StaticResult, rung: _Rung) -> None:
        est, f, frame = self.estimator, self.factory, self.params['base_frame']
        model = rung.model
        q = result.q
        backbone, tip, ends = rung.sampler.frames(q)
        lengths = sensor_lengths(model, q)
        poses = msgs.pose_array(f, stamp, frame, backbone)
        self.publish('backbone', poses)
        self.publish('tip_pose', msgs.pose_stamped(f, stamp, frame, tip))
        frames = self.frames
        if frames:
            self.publish(TRANSFORMS.name, msgs.transforms(f, stamp, frame, frames,
                                                          np.concatenate([ends, tip[None]])))
        forces = result.rod_forces[est.actuated]
        self.publish('rod_forces', msgs.joint_state(f, stamp, est.rod_names, effort=forces))
        if msgs.due(stamp, self._last_markers, self.params['marker_period']):
            self._last_markers = stamp
            strains = strains_of(model, lengths)
            line_points = [p.position for p in poses.poses]
            spans = rung.sampler.spans(q).reshape(-1, 3)
            markers = backbone_markers(f, stamp, frame, line_points, spans, strains)
            self.publish('backbone_markers', markers)
        self.publish(
            'pss_lengths/predicted',
            msgs.joint_state(f, stamp, est.sensor_names, position=lengths),
        )

    def report(
        self,
        stamp: int,
        level: int,
        message: str,
        load_state: str = '',
        result: StaticResult | None = None,
        elapsed: float | None = None,
        check: Stability | None = None,
        selection: Selection | None = None,
    ) -> None:
        """Publish the statics status (also used by the transports for unexpected errors)."""
        self.failed += level == msgs.ERROR
        if not self.status.would_publish(stamp, level):
            return      # an OK too soon after the last: its values would be dropped
        values = {
            'load': load_state or 'n/a',
            'has_estimate': self.last_good is not None,
            'solved': self.solved,
            'failed': self.failed,
        }
        if result is not None:
            values.update(
                converged=result.converged,
                iterations=result.iterations,
                residual=msgs.number(result.residual_norm),
                condition=msgs.number(result.condition),
                solve_time_ms=f'{1e3 * result.solve_time_s:.3f}',
            )
        if check is not None:
            values.update(stable=check.stable,
                          min_stiffness_eigenvalue=msgs.number(check.min_eigenvalue))
        if selection is not None:
            values.update(strains=f'{self.params["strains"]}: {selection.strains.label()}',
                          dof=selection.result.problem.dof)
            if selection.estimate is not None:
                values.update(strain_tip_error_estimate_mm=f'{1e3 * selection.estimate.tip:.3f}',
                              strain_sensor_error_estimate_mm=(
                                  f'{1e3 * selection.estimate.sensors:.3f}'))
            if selection.decided:
                values['strain_decision_ms'] = f'{1e3 * selection.decision_time_s:.3f}'
            problem = selection.result.problem
            values['rods'] = ('free' if not problem.active_index.size else 'axial springs'
                              if problem.rod_compliance else 'inextensible')
            if selection.compliance_effect is not None:
                values['rod_stretch_tip_effect_mm'] = f'{1e3 * selection.compliance_effect:.3f}'
        if elapsed is not None:
            values['callback_time_ms'] = f'{1e3 * elapsed:.3f}'
        self.status.report(stamp, level, message, values)
