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
Transport-free core of the inverse-statics node.

Each tip target (``tip_pose/target``, PoseStamped in the base frame; its orientation used only
when ``use_orientation`` says so) turns into the rod lengths that put the tip there under the
current tip load (``tip_wrench``, as the model node takes it, with ``load_timeout``) and
gravity (``inverse/statics.py``), staying close to the current command (``rod_lengths``,
the reference of the redundancy objective), warm from the last answer. The answer goes out on
``rod_lengths/target`` (JointState, stamped with the target's stamp), never on
``rod_lengths``: whether the robot follows it is the actuation stack's decision, made by a
remap. A target out of reach publishes nothing and says so with the nearest reachable point.
Bad input never raises, is reported in one line, and changes no later answer.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from ..inverse.statics import InverseResult, InverseStatics
from ..gvs.solver import SolverError
from . import messages as msgs
from .node_core import ANOTHER_ROBOT, NodeCore, check_wrench, inverse_statics
from .parameters import INVERSE_PARAMETERS

_KEEP = {'base_frame', 'tip_frame', 'diagnostics_period', 'use_orientation', 'tip_load_enabled',
         'max_tip_force', 'max_tip_moment', 'load_timeout'}   # changes that need no new solver


REACH_BOUND = 100.0    # a target farther from the base than this times the length: refused


class InverseCore(NodeCore):
    """Turns tip targets into rod-length targets under the current load."""

    SPECS, NODE = INVERSE_PARAMETERS, 'inverse_node'

    def __init__(self, factory, publish, parameters=None):
        super().__init__(factory, publish, parameters)
        self.inverses = {'base': inverse_statics(self.params)}
        self.rod_names = self.inverses['base'].problem.rod_names
        self.command: np.ndarray | None = None          # the current rod lengths
        self.load: tuple[int, str, np.ndarray] | None = None    # stamp, 'base'|'tip', wrench
        self.published = 0
        self.unreachable = 0
        self.failed = 0

    # -- parameters ---------------------------------------------------------
    def _prepare(self, checked: dict, params: dict) -> dict[str, Any]:
        """Build a new inverse statics (of the same robot) when the change needs one."""
        if not set(checked) - _KEEP:
            return {}
        inverse = inverse_statics(params)
        if inverse.problem.rod_names != self.rod_names:
            raise ValueError(ANOTHER_ROBOT)
        return {'inverses': {'base': inverse}}

    # -- inputs -------------------------------------------------------------
    def on_rod_lengths(self, msg) -> bool:
        """Keep the current command: the reference the answers stay close to."""
        return self._keep_command(msg, self.rod_names, self.inverses['base'].solver)

    def on_tip_wrench(self, msg) -> bool:
        """Keep the current tip load; reject (with a diagnostic) a bad stamp, frame or value."""
        try:
            stamp = msgs.stamp_ns(msg)
            frame, wrench = msgs.read_wrench(msg)
            kinds = {self.params['base_frame']: 'base', self.params['tip_frame']: 'tip'}
            if frame not in kinds:
                raise ValueError(f"header.frame_id '{frame}' is neither the base frame "
                                 f"'{self.params['base_frame']}' nor the tip frame "
                                 f"'{self.params['tip_frame']}'")
            check_wrench(wrench, self.params)
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.ERROR, f'tip_wrench rejected: {err}')
            return False
        self.load = (stamp, kinds[frame], wrench)
        return True

    def on_target(self, msg) -> bool:
        """Solve for a tip target; True if a rod-length target was published."""
        started = time.perf_counter()
        stamp = msgs.stamp_or_now(msg)
        try:
            msgs.stamp_ns(msg)
            frame = str(msg.header.frame_id)
            if frame != self.params['base_frame']:
                raise ValueError(f"header.frame_id '{frame}': targets are in the base frame "
                                 f"'{self.params['base_frame']}'")
            p, o = msg.pose.position, msg.pose.orientation     # checked before any use
            position = np.array([p.x, p.y, p.z], dtype=float)
            quaternion = np.array([o.x, o.y, o.z, o.w], dtype=float)
            if not np.all(np.isfinite(position)):
                raise ValueError('pose.position: values must be finite numbers')
            orientation = quaternion if self.params['use_orientation'] else None
            kind, wrench = self._load_for(stamp)
            inverse = self._inverse_for(kind, wrench)
            model = inverse.model
            distance = math.hypot(*(position - model.base[:3, 3]))
            if not distance <= REACH_BOUND * model.total_length:
                raise ValueError(f'pose.position: {distance:.6g} m from the robot\'s base, more '
                                 f'than {REACH_BOUND:g} times its length '
                                 f'({model.total_length:g} m): out of any reach')
            reference = self.command if self.command is not None else (
                inverse.problem.rest_lengths)
            answer = inverse.solve(position, orientation, reference=reference)
        except (ValueError, AttributeError, TypeError) as err:
            self.report(stamp, msgs.ERROR, f'tip_pose/target rejected: {err}')
            return False
        except (ArithmeticError, SolverError, np.linalg.LinAlgError) as err:
            self.report(stamp, msgs.ERROR, f'inverse statics failed: {err}')
            return False
        elapsed = time.perf_counter() - started
        if not answer.converged:
            self.report(stamp, msgs.ERROR, f'inverse statics failed: {answer.reason}', answer,
                        elapsed)
            return False
        if not answer.reachable:
            self.unreachable += 1
            self.report(stamp, msgs.WARN, f'target not published: {answer.reason}', answer,
                        elapsed)
            return False
        self.published += 1
        self.publish('rod_lengths/target',
                     msgs.joint_state(self.factory, stamp, self.rod_names, answer.lengths))
        self.report(stamp, msgs.OK, 'reached', answer, time.perf_counter() - started)
        return True

    # -- internals ----------------------------------------------------------
    def _inverse_for(self, kind: str, wrench: np.ndarray) -> InverseStatics:
        """
        Return the inverse statics of the load's frame with the load set.

        A tip-axes (follower) load needs its own problem; each keeps its own warm start.
        The load is set only when it changed, so the warm start stays valid.
        """
        if kind not in self.inverses:
            base = self.inverses['base']
            self.inverses[kind] = InverseStatics(base.model, base.problem.scene.gravity, kind,
                                                 base.solver.options, base.options,
                                                 base.rods.scene_setting)
        inverse = self.inverses[kind]
        if not np.array_equal(inverse.problem.scene.tip_wrench, wrench):
            inverse.set_tip_wrench(wrench)
        return inverse

    def _load_for(self, stamp: int) -> tuple[str, np.ndarray]:
        """Return the load's frame kind and wrench at a stamp: zero when off, absent or stale."""
        zero = np.zeros(6)
        if not self.params['tip_load_enabled'] or self.load is None:
            return 'base', zero
        load_stamp, kind, wrench = self.load
        if abs(stamp - load_stamp) > self.params['load_timeout'] * 1e9:
            return 'base', zero
        return kind, wrench

    def load_state(self, stamp: int) -> str:
        """Say which load a target at this stamp is solved under."""
        if not self.params['tip_load_enabled']:
            return 'disabled'
        if self.load is None:
            return 'none'
        if abs(stamp - self.load[0]) > self.params['load_timeout'] * 1e9:
            return 'stale'
        return self.load[1]

    def report(self, stamp: int, level: int, message: str,
               answer: InverseResult | None = None, elapsed: float | None = None) -> None:
        """Publish the inverse node's status (also used by the transports for errors)."""
        self.failed += level == msgs.ERROR
        values = {'published': self.published, 'unreachable': self.unreachable,
                  'failed': self.failed, 'load': self.load_state(stamp),
                  'reference': 'rod_lengths' if self.command is not None else 'rest lengths'}
        if answer is not None:
            values.update(
                reachable=answer.reachable, converged=answer.converged,
                iterations=answer.iterations,
                solve_time_ms=f'{1e3 * answer.solve_time_s:.3f}',
                position_error_mm=msgs.number(1e3 * answer.position_error),
                orientation_error_rad=msgs.number(answer.orientation_error),
                active_limits=', '.join(answer.active_limits) or 'none',
                max_rod_force_n=msgs.number(float(np.max(np.abs(answer.rod_forces)))))
            if answer.nearest is not None:
                values.update(nearest_m=' '.join(msgs.number(v, '.6f') for v in answer.nearest),
                              distance_mm=msgs.number(1e3 * answer.distance))
        if elapsed is not None:
            values['callback_time_ms'] = f'{1e3 * elapsed:.3f}'
        self.status.report(stamp, level, message, values)
