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
The control loop offline, on a clock of its own: a simulated robot, the estimator, the controller.

Each tick (``rate_hz``) the robot (``SimulatedRobot``: FULL strains, its body modulus
``1 + modulus_error`` times the description's, rods as springs, an external tip load the
controller is not told) is advanced to the tick; its sensor lengths, with Gaussian noise,
go to a tip-load estimator (the estimator node's defaults: ``medium`` strains, each module's
modulus estimated with the tip force); the estimate's load (and, from a consistent estimate,
its moduli) sets the controller's feed-forward and its sensed tip the correction; the
controller's command goes to the robot. With ``real_time``, the controller's computing time
passes on the loop's clock, as on a live node's: its command takes effect that much after the
tick, and the ticks that came meanwhile are lost (no tick, no command: "lost"), so a long
solve costs the loop what it would cost live.
Open loop, the inverse statics alone (``InverseStatics`` with no tip load: the load is
unknown to it) commands the robot once per reference.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..gvs.description import RobotDescription, load_description, with_body_scaled
from ..gvs.model import RobotModel
from ..gvs.scene import Scene
from ..gvs.simulated_robot import ActuatorOptions, SimulatedRobot
from ..gvs.solver import StaticsSolver
from ..gvs.statics import StaticsProblem
from ..gvs.strain_presets import FULL, ladder_of
from ..inverse.control import ControllerOptions, ControlStep, TipController
from ..inverse.statics import InverseStatics
from ..inverse.tip_load import EstimatorOptions, TipLoadEstimator
from ..resources import config_path

HANGING = (9.81, 0.0, 0.0)
LOST = 'lost: the controller was still computing the tick before'


@dataclass(frozen=True)
class LoopOptions:
    """The loop's rate, the truth's difference from the model, the noise."""

    rate_hz: float = 100.0
    modulus_error: float = 0.2          # the robot's body modulus over the model's, less 1
    sensor_noise: float = 1e-4          # m, per sensor length
    rod_force_noise: float | None = 0.05    # N, of the measured rod forces; None: not measured
    strains: str = 'medium'             # the estimator's and controller's preset
    modulus_feedback: bool = True       # the controller solves with the estimated moduli
    seed: int = 0
    actuators: ActuatorOptions = ActuatorOptions()
    controller: ControllerOptions = ControllerOptions()
    gravity: tuple[float, float, float] = HANGING
    real_time: bool = False             # the controller's computing time passes on the clock


class Columns:
    """A record of lists, one a column, one item a tick."""

    def arrays(self) -> dict[str, np.ndarray]:
        """Return every column as an array."""
        return {name: np.array(values) for name, values in vars(self).items()}


@dataclass
class LoopRecord(Columns):
    """Per tick: time (s), reference, robot's tip, sensed tip, command, hold and why, costs."""

    time: list = field(default_factory=list)
    reference: list = field(default_factory=list)
    tip: list = field(default_factory=list)
    sensed: list = field(default_factory=list)
    command: list = field(default_factory=list)
    held: list = field(default_factory=list)
    reason: list = field(default_factory=list)
    controller_s: list = field(default_factory=list)
    estimator_s: list = field(default_factory=list)


def robot_description(modulus_error: float = 0.0) -> RobotDescription:
    """Return the bundled two-module robot, its body moduli scaled by 1 + modulus_error."""
    return with_body_scaled(load_description(config_path('rdsr_two_module.yaml')),
                            1.0 + modulus_error)


class ClosedLoop:
    """A simulated robot under the estimator and the controller (module docstring)."""

    def __init__(self, options: LoopOptions = LoopOptions()):
        self.options = options
        self.rng = np.random.default_rng(options.seed)
        truth = RobotModel(FULL.apply(robot_description(options.modulus_error)))
        self.robot = SimulatedRobot(truth, options.gravity, options.actuators)
        model = RobotModel(ladder_of(options.strains)[0].apply(robot_description()))
        self.estimator = TipLoadEstimator(model, options.gravity, options=EstimatorOptions(
            rod_force_noise=options.rod_force_noise or EstimatorOptions.rod_force_noise))
        self.inverse = InverseStatics(model, options.gravity)
        self.controller = TipController(self.inverse, options.controller)
        self.open_loop = InverseStatics(model, options.gravity)
        self.truth = StaticsSolver(StaticsProblem(truth, Scene(gravity=options.gravity,
                                                               rod_compliance=True),
                                                  tip_load=True))
        self.stamp = 0
        self.estimate = None
        self.busy_until = 0     # ns: the controller computes till then (``real_time``)

    def run(self, reference: Callable[[int], np.ndarray], load: Callable[[int], np.ndarray],
            seconds: float, record: LoopRecord | None = None) -> LoopRecord:
        """Run the loop for ``seconds`` on references and tip loads (N, base) of the stamp (ns)."""
        record = record or LoopRecord()
        period = int(round(1e9 / self.options.rate_hz))
        for _ in range(int(round(seconds * self.options.rate_hz))):
            self.stamp += period
            self.robot.set_tip_wrench(np.r_[load(self.stamp), np.zeros(3)])
            state = self.robot.advance(self.stamp)
            measured = state.sensors + self.options.sensor_noise * self.rng.standard_normal(
                state.sensors.size)
            forces = None
            if self.options.rod_force_noise is not None:
                forces = state.rod_forces + self.options.rod_force_noise * (
                    self.rng.standard_normal(state.rod_forces.size))
            estimate = self.estimator.estimate(state.rod_lengths, measured, forces,
                                               previous=self.estimate)
            sensed = np.full(3, np.nan)
            if estimate.converged and estimate.plausible:
                self.estimate = estimate
                sensed = self.estimator.kinematics.pose_and_jacobian(
                    estimate.result.q)[0][:3, 3]
                self.controller.set_tip_wrench(self.stamp, estimate.wrench)
                if self.options.modulus_feedback and estimate.consistent:  # as the node's
                    self.controller.set_modulus_scale(self.stamp, estimate.modulus_scale)
                self.controller.feedback(self.stamp, sensed)
            else:
                self.estimate = None
            target = np.asarray(reference(self.stamp), dtype=float)
            if self.stamp < self.busy_until:        # still computing the last tick
                step = ControlStep(lengths=None, held=True, reason=LOST, goal=target,
                                   correction=self.controller.correction.copy(),
                                   model_tip=None)
            else:
                step = self.controller.tick(self.stamp, target)
                done = self.stamp + (int(step.solve_time_s * 1e9) if self.options.real_time
                                     else 0)
                self.busy_until = done
                if step.lengths is not None and not step.held:
                    self.robot.command(done, step.lengths)
            record.time.append(self.stamp * 1e-9)
            record.reference.append(target)
            record.tip.append(state.tip)
            record.sensed.append(sensed)
            record.command.append(step.lengths if step.lengths is not None
                                  else np.full(len(self.robot.rod_names), np.nan))
            record.held.append(step.held)
            record.reason.append(step.reason)
            record.controller_s.append(step.solve_time_s)
            record.estimator_s.append(estimate.solve_time_s)
        return record

    def open_loop_tip(self, target: np.ndarray, wrench: np.ndarray) -> np.ndarray | None:
        """Return where the robot's tip rests under ``wrench`` (N) on the open-loop command."""
        answer = self.open_loop.solve(target)
        if not answer.reachable:
            return None
        self.truth.problem.set_tip_wrench(np.r_[wrench, np.zeros(3)])
        result = self.truth.solve(answer.lengths)
        if not result.converged:
            return None
        return self.robot.kinematics.pose_and_jacobian(result.q)[0][:3, 3]
