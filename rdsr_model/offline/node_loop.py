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
The nodes' cores wired as ``sim.launch.py`` wires the nodes, on one clock, with no transport.

Each tick (``rate_hz``, 100 by default) the simulated robot (``SimCore``) takes a DAQ sample
and the controller (``ControllerCore``) sends its command; then every message goes where the
launch file's topics take it, in order: ``rod_lengths`` to the robot and the estimator,
``daq/voltages`` to the sensor core, ``rod_lengths/measured`` to the controller,
``pss_lengths/measured`` to the estimator, its sensed tip, load and moduli to the controller.
The cores are the nodes' own, so this is the live loop without rclpy's scheduling: what it
measures is the code's, not the executor's.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from rosbags.typesys import Stores, get_typestore

from ..cores import messages as msgs
from ..cores.controller_core import ControllerCore
from ..cores.estimator_core import EstimatorCore
from ..cores.sensor_core import SensorCore
from ..cores.sim_core import SimCore
from .closed_loop import Columns


@dataclass
class TickRecord(Columns):
    """Per tick: time (s), the robot's tip, whether a command went out, costs (s)."""

    time: list = field(default_factory=list)
    tip: list = field(default_factory=list)
    commanded: list = field(default_factory=list)
    controller_s: list = field(default_factory=list)
    estimator_s: list = field(default_factory=list)


class NodeLoop:
    """The simulated robot, sensor, estimator and controller cores on one clock."""

    def __init__(self, sim: dict | None = None, estimator: dict | None = None,
                 controller: dict | None = None, rate_hz: float = 100.0):
        """Build the cores with these parameters; the robot's DAQ samples at ``rate_hz``."""
        self.factory = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
        self.bus: list = []
        self.period = int(round(1e9 / rate_hz))
        send = self.bus.append
        self.sim = SimCore(self.factory, lambda t, m: send((t, m)),
                           dict({'daq_rate': rate_hz, 'truth_rate': 0.0, 'camera_rate': 0.0},
                                **(sim or {})))
        self.sensor = SensorCore(self.factory, lambda t, m: send((t, m)), {})
        self.estimator = EstimatorCore(self.factory, lambda t, m: send((t, m)),
                                       dict({'publish_tf': False}, **(estimator or {})))
        self.controller = ControllerCore(self.factory, lambda t, m: send((t, m)), controller)
        self.feedback = True        # False: the estimator's outputs do not reach the controller
        self.commands: list = []

    def run(self, start: int, seconds: float, record: TickRecord | None = None) -> int:
        """Run ``seconds`` from ``start`` (ns); return the stamp after the last tick."""
        ticks = int(round(seconds * 1e9 / self.period))
        for k in range(ticks):
            stamp = start + k * self.period
            self.sim.tick(stamp)
            started = time.perf_counter()
            sent = self.controller.tick(stamp)
            cost = time.perf_counter() - started
            estimating = self._deliver(stamp)
            if record is not None:
                record.time.append(stamp * 1e-9)
                record.tip.append(self.sim.state.tip if self.sim.state is not None
                                  else np.full(3, np.nan))
                record.commanded.append(sent)
                record.controller_s.append(cost)
                record.estimator_s.append(estimating)
        return start + ticks * self.period

    def _deliver(self, stamp: int) -> float:
        """Take every message where its topic goes; return the estimator's time (s)."""
        spent = 0.0
        while self.bus:
            topic, msg = self.bus.pop(0)
            if topic == 'rod_lengths':
                self.commands.append(msg)
                self.sim.on_rod_lengths(msg, stamp)
                self.estimator.on_rod_lengths(msg)
            elif topic == 'daq/voltages':
                self.sensor.on_voltages(msg, stamp)
            elif topic == 'rod_lengths/measured':
                self.controller.on_measured_lengths(msg)
            elif topic == 'pss_lengths/measured':
                started = time.perf_counter()
                self.estimator.on_measured(msg)
                spent += time.perf_counter() - started
            elif self.feedback and topic == 'tip_pose/estimated':
                self.controller.on_feedback(msg)
            elif self.feedback and topic == 'tip_wrench/estimated':
                self.controller.on_tip_wrench(msg)
            elif self.feedback and topic == 'body_modulus/estimated':
                self.controller.on_modulus(msg)
        return spent
