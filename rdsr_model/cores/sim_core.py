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
Transport-free core of the simulated robot (``sim_node``) and of the simulated sessions.

A stand-in for the rig that speaks its topics. Its truth is a ``SimulatedRobot``: the
description's robot with strains of its own (``full``) and its bodies' modulus and density
scaled (``modulus_scale``, ``density_scale``: never the nodes' model), rods axial springs,
actuators that take a ``rod_lengths`` command ``actuation_latency`` s after it arrives and move
at ``max_rod_speed`` at most. Each DAQ sample (``tick``) publishes ``daq/voltages``: the
sensor lengths of the last solution through the inverse of the sensors' true calibration (the
calibration's gains and offsets spread by ``gain_spread``, ``offset_spread``), with a drift per
channel and noise. The statics are solved at ``truth_rate`` (0: each sample); at
``camera_rate`` the tip goes out with noise (``tip/ground_truth``), at ``rod_force_rate`` the rod
forces (``rod_forces/measured``), at ``rod_length_rate`` the actuators' lengths as they are
(``rod_lengths/measured``). The external tip load comes on ``load_topic`` or as random
steps. Bad input never raises, is reported, and changes nothing; a truth that does not solve
publishes nothing until it solves again, and says so.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np

from ..gvs.description import RobotDescription, mounted, with_body_scaled
from ..gvs.model import RobotModel
from ..gvs.simulated_robot import ActuatorOptions, RobotState, SimulatedRobot
from ..gvs.solver import SolverError, SolverOptions
from ..gvs.strain_presets import ladder_of
from ..gvs.yaml_config import ConfigError
from . import messages as msgs
from .node_core import NodeCore, check_wrench, robot_of
from .parameters import SIM_PARAMETERS
from .pss_calibration import Calibration, load_calibration

# Parameters the truth is built from: a change needs a new node.
BUILT = ('robot_description', 'strains', 'modulus_scale', 'density_scale', 'gravity_enabled',
         'gravity', 'base_orientation', 'calibration', 'gain_spread', 'offset_spread',
         'voltage_drift', 'actuation_latency', 'max_rod_speed', 'seed', 'solver_tolerance')


def true_calibration(nominal: Calibration, rng: np.random.Generator, gain_spread: float,
                     offset_spread: float) -> Calibration:
    """Return the nominal calibration with gains and offsets perturbed: the sensors' truth."""
    n = len(nominal.names)
    return replace(nominal, gain=nominal.gain * (1.0 + gain_spread * rng.standard_normal(n)),
                   offset=nominal.offset + offset_spread * rng.standard_normal(n))


class SimCore(NodeCore):
    """A simulated robot and its sensors, stepped by the caller's clock (module docstring)."""

    SPECS, NODE = SIM_PARAMETERS, 'sim_node'

    def __init__(self, factory, publish, parameters=None,
                 description: RobotDescription | None = None, start_ns: int = 0):
        """
        Build the truth at rest at ``start_ns`` (ns).

        ``description``: the robot to simulate instead of ``robot_description``'s (a session's,
        with its overrides); the parameters scale and mount it alike.
        """
        super().__init__(factory, publish, parameters)
        p = self.params
        self.rng = np.random.default_rng(p['seed'])
        if description is None:
            description, ladder = robot_of(p)
        else:
            description, ladder = mounted(description, p['base_orientation']), ladder_of(
                p['strains'])
        truth = ladder[0].apply(with_body_scaled(description, p['modulus_scale'],
                                                 p['density_scale']))
        gravity = p['gravity'] if p['gravity_enabled'] else [0.0, 0.0, 0.0]
        self.robot = SimulatedRobot(
            RobotModel(truth), gravity, ActuatorOptions(p['actuation_latency'],
                                                        p['max_rod_speed']),
            SolverOptions(tolerance=p['solver_tolerance']), start_ns)
        self.rod_names = self.robot.rod_names
        nominal = load_calibration(p['calibration'] or None)
        self.calibration = true_calibration(nominal, self.rng, p['gain_spread'],
                                            p['offset_spread'])
        self.drift = p['voltage_drift'] * self.rng.uniform(-1.0, 1.0, len(nominal.names))
        sensors = [s.name for s in self.robot.model.sensors]
        missing = [name for name in nominal.names if name not in sensors]
        if missing:
            raise ConfigError(f'calibration: channels {missing} are not sensors of '
                              f'{truth.name} ({", ".join(sensors)})')
        self.channels = np.array([sensors.index(name) for name in nominal.names])
        self.start_ns = start_ns
        self.state: RobotState | None = self.robot.state    # None: the truth failed to solve
        self.load = np.zeros(6)
        self._last = {'truth': start_ns, 'camera': None, 'rod_forces': None, 'rod_lengths': None,
                      'load': None}
        self.samples = self.solves = self.failed = 0

    # -- parameters ---------------------------------------------------------
    def _prepare(self, checked: dict, params: dict) -> dict[str, Any]:
        """Refuse a change of what the truth is built from; the rest applies as it is."""
        built = [name for name in BUILT if name in checked and checked[name] != self.params[name]]
        if built:
            raise ValueError(f'{built[0]}: the simulated robot is built from it at start; '
                             'restart the node to change it')
        return {}

    # -- inputs -------------------------------------------------------------
    def on_rod_lengths(self, msg, received: int) -> bool:
        """Send a rod-length command to the actuators, as it arrives at ``received`` (ns)."""
        try:
            msgs.stamp_ns(msg)
            self.robot.command(received, msgs.values_by_name(msg, self.rod_names))
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.ERROR, f'rod_lengths rejected: {err}')
            return False
        return True

    def on_tip_wrench(self, msg) -> bool:
        """Set the external tip load (load_source topic): base axes, within the bounds."""
        try:
            msgs.stamp_ns(msg)
            frame, wrench = msgs.read_wrench(msg)
            if self.params['load_source'] != 'topic':
                raise ValueError(f"ignored: load_source is {self.params['load_source']}")
            if frame != self.params['base_frame']:
                raise ValueError(f"header.frame_id '{frame}': loads are in the base frame "
                                 f"'{self.params['base_frame']}'")
            check_wrench(wrench, self.params)
        except (ValueError, AttributeError, TypeError) as err:
            self.report(msgs.stamp_or_now(msg), msgs.ERROR, f'{self.params["load_topic"]} '
                        f'rejected: {err}')
            return False
        self._set_load(wrench)
        return True

    # -- the clock ------------------------------------------------------------
    def tick(self, stamp: int) -> bool:
        """
        Take one DAQ sample at ``stamp`` (ns); True if its voltages were published.

        The truth moves and is solved first when due; the camera and the rod forces follow
        at their rates.
        """
        p = self.params
        try:
            msgs.check_stamp(stamp)
        except ValueError as err:
            self.report(time.time_ns(), msgs.ERROR, f'tick rejected: {err}')
            return False
        if p['load_source'] == 'random_steps' and msgs.due(stamp, self._last['load'],
                                                           p['load_step_period']):
            self._last['load'] = stamp
            direction = self.rng.standard_normal(3)
            force = self.rng.uniform(0.0, p['max_load']) * direction / np.linalg.norm(direction)
            self._set_load(np.r_[force, 0.0, 0.0, 0.0])
        period = 1.0 / p['truth_rate'] if p['truth_rate'] else 0.0
        if self.state is None or msgs.due(stamp, self._last['truth'], period):
            if not self._advance(stamp):
                return False
        self.samples += 1
        lengths = self.state.sensors[self.channels]
        volts = (self.calibration.voltages_for(lengths)
                 + self.drift * (stamp - self.start_ns) * 1e-9
                 + p['voltage_noise'] * self.rng.standard_normal(lengths.size))
        self.publish('daq/voltages', msgs.float_array(self.factory, volts))
        if p['camera_rate'] and msgs.due(stamp, self._last['camera'], 1.0 / p['camera_rate']):
            self._last['camera'] = stamp
            self.capture(stamp)
        if p['rod_force_rate'] and msgs.due(stamp, self._last['rod_forces'],
                                            1.0 / p['rod_force_rate']):
            self._last['rod_forces'] = stamp
            forces = self.state.rod_forces + p['rod_force_noise'] * self.rng.standard_normal(
                self.state.rod_forces.size)
            self.publish('rod_forces/measured',
                         msgs.joint_state(self.factory, stamp, self.rod_names, effort=forces))
        if p['rod_length_rate'] and msgs.due(stamp, self._last['rod_lengths'],
                                             1.0 / p['rod_length_rate']):
            self._last['rod_lengths'] = stamp
            self.publish('rod_lengths/measured', msgs.joint_state(
                self.factory, stamp, self.rod_names, position=self.state.rod_lengths))
        self.report(stamp, msgs.OK, 'simulating')
        return True

    def capture(self, stamp: int) -> None:
        """Publish the tip of the last solution, with the camera's noise, stamped ``stamp``."""
        if self.state is None:
            return
        seen = self.state.tip + self.params['camera_noise'] * self.rng.standard_normal(3)
        self.publish('tip/ground_truth', self.factory.new(
            'geometry_msgs/msg/PointStamped',
            header=msgs.header(self.factory, stamp, self.params['base_frame']),
            point=msgs.point(self.factory, seen)))

    # -- internals ----------------------------------------------------------
    def _set_load(self, wrench: np.ndarray) -> None:
        """Set the truth's external tip load (base axes)."""
        self.load = np.asarray(wrench, dtype=float).copy()
        self.robot.set_tip_wrench(self.load)

    def _advance(self, stamp: int) -> bool:
        """Move and solve the truth at ``stamp``; False (reported) if it does not solve."""
        try:
            self.state = self.robot.advance(stamp)
        except ValueError as err:
            self.report(stamp, msgs.ERROR, f'tick rejected: {err}')
            return False
        except (SolverError, ArithmeticError, np.linalg.LinAlgError) as err:
            self.state = None
            self.report(stamp, msgs.ERROR, f'the simulated robot does not solve: {err}')
            return False
        self._last['truth'] = stamp
        self.solves += 1
        return True

    def report(self, stamp: int, level: int, message: str) -> None:
        """Publish the simulated robot's status (also used by the transports for errors)."""
        self.failed += level == msgs.ERROR
        if not self.status.would_publish(stamp, level):
            return
        values = {'samples': self.samples, 'solves': self.solves, 'failed': self.failed,
                  'tip_load_n': ' '.join(msgs.number(v, '.4f') for v in self.load[:3])}
        if self.state is not None:
            values.update(
                tip_m=' '.join(msgs.number(v, '.6f') for v in self.state.tip),
                rod_lengths_m=' '.join(msgs.number(v, '.6f') for v in self.state.rod_lengths),
                solve_time_ms=f'{1e3 * self.state.result.solve_time_s:.3f}')
        self.status.report(stamp, level, message, values)
