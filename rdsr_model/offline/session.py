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
the tip load is a hanging weight. Ground-truth tip positions come from the model (its rods
axial springs, as real rods are) with camera-like noise; DAQ voltages from the model's sensor
lengths through the inverse of a "true" calibration (the nominal one with perturbed gains and
offsets) plus noise and drift.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..cores import messages as msgs
from ..cores.pss_calibration import Calibration, load_calibration
from ..gvs.configurations import arc_rod_lengths, random_arcs
from ..gvs.description import load_description
from ..gvs.model import RobotModel
from ..gvs.sampling import ShapeSampler, sensor_lengths
from ..gvs.scene import Scene
from ..gvs.solver import StaticsSolver
from ..gvs.statics import StaticsProblem
from ..gvs.strain_presets import FULL, StrainSet
from ..maths.units import GRAM_FORCE
from ..resources import config_path
from .bag_io import bag_writer
from .progress import Progress

GRAVITY = np.array([9.81, 0.0, 0.0])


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


def true_calibration(nominal: Calibration, rng: np.random.Generator,
                     options: SessionOptions) -> Calibration:
    """Return the nominal calibration with gains and offsets perturbed: the sensors' truth."""
    n = len(nominal.names)
    return replace(nominal,
                   gain=nominal.gain * (1.0 + options.gain_spread * rng.standard_normal(n)),
                   offset=nominal.offset + options.offset_spread * rng.standard_normal(n))


def simulate_session(out, options: SessionOptions = SessionOptions(), distro: str = 'jazzy',
                     storage: str = 'mcap', overwrite: bool = False,
                     progress: bool = False) -> dict:
    """
    Write a simulated session bag; returns what was simulated (for tests and reports).

    ``progress``: a progress bar of the commands on stderr, when it is a terminal.
    """
    rng = np.random.default_rng(options.seed)
    description = load_description(config_path('rdsr_two_module.yaml'),
                                   list(options.truth_overrides))
    model = RobotModel(options.truth_strains.apply(description))
    nominal = load_calibration()
    truth = true_calibration(nominal, rng, options)
    drift = options.drift_v_per_s * rng.uniform(-1.0, 1.0, len(nominal.names))
    order = [model.sensors.index(next(s for s in model.sensors if s.name == name))
             for name in nominal.names]
    solvers = {}

    def solve(lengths, grams, previous):
        solver = solvers.get(grams)
        if solver is None:
            wrench = [grams * GRAM_FORCE, 0, 0, 0, 0, 0] if grams else None
            scene = Scene(gravity=GRAVITY, tip_wrench=wrench, rod_compliance=True)
            solver = solvers[grams] = StaticsSolver(StaticsProblem(model, scene))
        return solver.solve(lengths, previous).require()

    sampler = ShapeSampler(model, 2)
    rest = model.rod_paths.rest
    uniform = np.array([1.0 if rod.link == 0 else 2.0 for rod in model.rods])
    plan = [('calibration', rest + 1e-3 * step * uniform, 0.0)
            for step in options.calibration_steps_mm]
    for _ in range(options.configurations):
        lengths = arc_rod_lengths(model, random_arcs(model, rng))
        plan += [('evaluation', lengths, grams) for grams in options.loads_gf]
    summary = {'commands': [], 'gains': truth.gain.tolist(), 'offsets': truth.offset.tolist()}
    bar = Progress('simulate', len(plan), 'commands', progress)
    with bag_writer(out, distro, storage, overwrite) as bag:
        f = msgs.MessageFactory.for_typestore(bag.typestore)
        stamp, phase, previous = options.start_ns, None, None
        hold = int(options.hold_s * 1e9)
        samples = max(1, int(round(options.hold_s * options.daq_rate_hz)))
        for done, (name, lengths, grams) in enumerate(plan, start=1):
            if name != phase:
                phase = name
                bag.write('session/phase', stamp, f.new('std_msgs/msg/String', data=name))
            result = solve(lengths, grams, previous)
            previous = result
            bag.write('tip_wrench', stamp,
                      msgs.wrench_stamped(f, stamp, 'base_link',
                                          [grams * GRAM_FORCE, 0, 0, 0, 0, 0]))
            command = msgs.joint_state(f, stamp, [rod.name for rod in model.rods],
                                       position=lengths)
            bag.write('rod_lengths', stamp, command)
            tip = sampler.poses(result.q)[1][:3, 3]
            seen = tip + options.camera_noise_m * rng.standard_normal(3)
            bag.write('tip/ground_truth', stamp + hold // 2, f.new(
                'geometry_msgs/msg/PointStamped', header=msgs.header(f, stamp, 'base_link'),
                point=msgs.point(f, seen)))
            true_lengths = sensor_lengths(model, result.q)[order]
            for k in range(samples):
                t = stamp + (k + 1) * hold // (samples + 1)
                volts = truth.voltages_for(true_lengths) + drift * (t - options.start_ns) / 1e9
                volts += options.voltage_noise_v * rng.standard_normal(volts.size)
                bag.write('daq/voltages', t, msgs.float_array(f, volts))
            summary['commands'].append({'stamp': stamp, 'phase': name, 'load_gf': grams,
                                        'tip': tip.tolist(), 'sensors': true_lengths.tolist()})
            stamp += hold
            bar.update(done)
    return summary
