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
Simulated recording sessions, made the way the paper collected its data.

A calibration phase (all rods pushed and pulled together, Fig. 6) is followed by N random
configurations (arc length 155-165 mm, bending angle 0-40 deg, plane angle 0-2 pi per
module), each held under 0, 100, 200 and 300 gf. The robot hangs along +x under gravity;
the tip load is a hanging weight. The robot is the simulated robot node's (``SimCore``): the
ground-truth tips come from its model (rods axial springs, as real rods are) with camera-like
noise; the DAQ voltages from its sensor lengths through the inverse of a "true" calibration
(the nominal one with perturbed gains and offsets) plus noise and drift.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cores import messages as msgs
from ..cores.sim_core import SimCore
from ..gvs.configurations import arc_rod_lengths, random_arcs
from ..gvs.description import load_description
from ..gvs.solver import SolverError
from ..gvs.strain_presets import FULL, StrainSet
from ..maths.units import GRAM_FORCE
from ..resources import config_path
from .bag_io import bag_writer
from .progress import Progress

GRAVITY = np.array([9.81, 0.0, 0.0])
RECORDED = ('daq/voltages', 'tip/ground_truth')     # of what the simulated robot publishes
# The session's robot: as described (overrides aside), immediate actuators, solved at every
# DAQ sample, the camera at each hold's middle (``capture``), no load cells.
SIMULATED = {'modulus_scale': 1.0, 'density_scale': 1.0, 'truth_rate': 0.0, 'camera_rate': 0.0,
             'actuation_latency': 0.0, 'max_rod_speed': 100.0, 'max_tip_force': 1e4,
             'diagnostics_period': 60.0}


@dataclass(frozen=True)
class SessionOptions:
    """What a simulated session holds, and the noise it is recorded with."""

    configurations: int = 10
    loads_gf: tuple[float, ...] = (0.0, 100.0, 200.0, 300.0)
    seed: int = 0
    hold_s: float = 0.5               # each command is held this long
    daq_rate_hz: float = 20.0
    camera_noise_m: float = 1.5e-3    # per axis, standard deviation
    voltage_noise_v: float = 2e-3
    drift_v_per_s: float = 2e-5       # per channel, a random sign and size up to this
    gain_spread: float = 0.05         # relative spread of the true gains
    offset_spread: float = 0.005
    calibration_steps_mm: tuple[float, ...] = tuple(
        [-float(k) for k in range(0, 11)] + [float(k) for k in range(-9, 11)])
    start_ns: int = 1_800_000_000 * 10**9
    truth_strains: StrainSet = FULL   # the strains the "real" robot has
    truth_overrides: tuple[str, ...] = ()   # --set changes of its description, e.g. its E


def simulate_session(out, options: SessionOptions = SessionOptions(), distro: str = 'jazzy',
                     storage: str = 'mcap', overwrite: bool = False,
                     progress: bool = False) -> dict:
    """
    Write a simulated session bag; returns what was simulated (for tests and reports).

    The robot, its sensors and its camera are the simulated robot node's core (``SimCore``),
    its actuators immediate; each hold's ground truth is stamped with its command.
    ``progress``: a progress bar of the commands on stderr, when it is a terminal.
    """
    rng = np.random.default_rng(options.seed)
    description = load_description(config_path('rdsr_two_module.yaml'),
                                   list(options.truth_overrides))
    with bag_writer(out, distro, storage, overwrite) as bag:
        f = msgs.MessageFactory.for_typestore(bag.typestore)
        now = [options.start_ns]    # the bag time of what the simulated robot publishes
        sim = SimCore(f, lambda topic, msg: topic in RECORDED and bag.write(topic, now[0], msg),
                      dict(SIMULATED, strains=options.truth_strains.name, seed=options.seed,
                           gravity=GRAVITY.tolist(), camera_noise=options.camera_noise_m,
                           gain_spread=options.gain_spread,
                           offset_spread=options.offset_spread,
                           voltage_noise=options.voltage_noise_v,
                           voltage_drift=options.drift_v_per_s),
                      description, options.start_ns)
        model = sim.robot.model
        rest = model.rod_paths.rest
        uniform = np.array([1.0 if rod.link == 0 else 2.0 for rod in model.rods])
        plan = [('calibration', rest + 1e-3 * step * uniform, 0.0)
                for step in options.calibration_steps_mm]
        for _ in range(options.configurations):
            lengths = arc_rod_lengths(model, random_arcs(model, rng))
            plan += [('evaluation', lengths, grams) for grams in options.loads_gf]
        summary = {'commands': [], 'gains': sim.calibration.gain.tolist(),
                   'offsets': sim.calibration.offset.tolist()}
        bar = Progress('simulate', len(plan), 'commands', progress)
        stamp, phase = options.start_ns, None
        hold = int(options.hold_s * 1e9)
        samples = max(1, int(round(options.hold_s * options.daq_rate_hz)))
        for done, (name, lengths, grams) in enumerate(plan, start=1):
            if name != phase:
                phase = name
                bag.write('session/phase', stamp, f.new('std_msgs/msg/String', data=name))
            wrench = msgs.wrench_stamped(f, stamp, 'base_link',
                                         [grams * GRAM_FORCE, 0, 0, 0, 0, 0])
            command = msgs.joint_state(f, stamp, sim.rod_names, position=lengths)
            bag.write('tip_wrench', stamp, wrench)
            bag.write('rod_lengths', stamp, command)
            sim.on_tip_wrench(wrench)
            sim.on_rod_lengths(command, stamp)
            for k in range(samples):
                now[0] = stamp + (k + 1) * hold // (samples + 1)
                if not sim.tick(now[0]):
                    raise SolverError(f'the simulated robot: {sim.last_error}')
            now[0] = stamp + hold // 2
            sim.capture(stamp)
            summary['commands'].append({
                'stamp': stamp, 'phase': name, 'load_gf': grams, 'tip': sim.state.tip.tolist(),
                'sensors': sim.state.sensors[sim.channels].tolist()})
            stamp += hold
            bar.update(done)
    return summary
