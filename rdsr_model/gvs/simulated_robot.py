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
A simulated robot: the truth a stand-in for the hardware answers with.

Its model is its own (strains, moduli, density: never the estimator's), its rods axial
springs as real rods are, under gravity and an external tip load it is given. Its actuators
take a command ``latency`` s after it is sent and move each rod towards it at
``max_rod_speed`` at most, so the rods' lengths at time t are

    l(t + dt) = l(t) + clip(l_cmd(t - latency) - l(t), -v dt, v dt),

and the statics (eq. 12) are solved warm at those lengths whenever they or the load changed.
Time is the caller's (ns), so a live node and an offline run step it alike.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .model import RobotModel
from .sampling import TipKinematics, sensor_lengths
from .scene import Scene
from .solver import SolverOptions, StaticResult, StaticsSolver
from .statics import StaticsProblem


@dataclass(frozen=True)
class ActuatorOptions:
    """How the simulated actuators follow a command; checked on construction."""

    latency: float = 0.0            # s from a command to the actuators taking it
    max_rod_speed: float = 0.05     # m/s per rod

    def __post_init__(self):
        if not 0.0 <= self.latency < 10.0:
            raise ValueError(f'latency: {self.latency}; accepted range [0, 10) s')
        if not 0.0 < self.max_rod_speed <= math.inf:
            raise ValueError(f'max_rod_speed: {self.max_rod_speed}; accepted range (0, inf] '
                             'm/s')


@dataclass(frozen=True)
class RobotState:
    """The simulated robot at one time: its rods, shape, tip, sensors and rod forces."""

    stamp: int                  # ns
    rod_lengths: np.ndarray     # m, the actuated rods as they are (not as commanded)
    tip: np.ndarray             # m, base frame
    sensors: np.ndarray         # m, S1..Sn
    rod_forces: np.ndarray      # N, the actuated rods
    result: StaticResult


class SimulatedRobot:
    """The truth of a simulation, stepped by the caller's clock."""

    def __init__(self, model: RobotModel, gravity=(0.0, 0.0, 0.0),
                 actuators: ActuatorOptions | None = None,
                 solver_options: SolverOptions | None = None, start_ns: int = 0):
        self.model = model
        self.actuators = actuators or ActuatorOptions()
        self.problem = StaticsProblem(model, Scene(gravity=gravity, rod_compliance=True),
                                      tip_load=True)
        self.solver = StaticsSolver(self.problem, solver_options)
        self.kinematics = TipKinematics.of(model)
        self.lengths = self.problem.rest_lengths.copy()
        self._commands: deque[tuple[int, np.ndarray]] = deque()   # sent, not yet taken
        self._target = self.lengths.copy()      # the command the actuators follow
        self._stamp = start_ns
        self.state = self._solve(start_ns, None)

    @property
    def rod_names(self) -> list[str]:
        """Return the actuated rods' names, in the order of every length and force."""
        return self.problem.rod_names

    def command(self, stamp: int, lengths) -> None:
        """Send rod lengths (m) at ``stamp`` (ns); ValueError names a bad one."""
        self._commands.append((stamp, self.solver.check_lengths(lengths)))

    def set_tip_wrench(self, wrench) -> None:
        """Set the external tip load (fx, fy, fz, mx, my, mz; N, N m, base axes)."""
        if not np.array_equal(self.problem.scene.tip_wrench, np.asarray(wrench, dtype=float)):
            self.problem.set_tip_wrench(wrench)

    def advance(self, stamp: int) -> RobotState:
        """Move the rods to ``stamp`` (ns) and return the robot there (solved if it moved)."""
        dt = (stamp - self._stamp) * 1e-9
        if dt < 0.0:
            raise ValueError(f'stamp: {stamp} ns is before the last ({self._stamp} ns)')
        taken = stamp - int(round(self.actuators.latency * 1e9))
        while self._commands and self._commands[0][0] <= taken:
            self._target = self._commands.popleft()[1]
        reach = self.actuators.max_rod_speed * dt
        self.lengths = self.lengths + np.clip(self._target - self.lengths, -reach, reach)
        self._stamp = stamp
        last = self.state.result
        if (np.array_equal(self.lengths, last.lengths)
                and last.warm_start.load_version == self.problem.load_version):
            self.state = RobotState(stamp, *self._measure(last), last)
        else:
            self.state = self._solve(stamp, last)
        return self.state

    def _solve(self, stamp: int, last: StaticResult | None) -> RobotState:
        """Solve the statics at the rods' lengths, warm from ``last``; SolverError if it fails."""
        result = self.solver.solve(self.lengths, last).require()
        return RobotState(stamp, *self._measure(result), result)

    def _measure(self, result: StaticResult):
        """Return the rods' lengths, the tip, the sensors and the rod forces of a solution."""
        q, forces = self.problem.split(result.x)
        tip = self.kinematics.pose_and_jacobian(q)[0][:3, 3]
        return (result.lengths.copy(), tip, sensor_lengths(self.model, q),
                forces[self.problem.active_index])
