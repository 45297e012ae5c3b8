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
PSS calibration from a recorded calibration phase (Fig. 6).

During the phase all rods are pushed and pulled together. Each DAQ sample is paired with
the command in force; the sensor's true length is the model's prediction for that command
(the paper divides the rod length by three instead: both are reported). Per sensor, the
relative resistance change is fitted linearly against the strain.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from ..cores import messages as msgs
from ..cores.model_core import ModelCore
from ..cores.pss_calibration import load_calibration
from ..cores.parameters import MODEL_PARAMETERS, with_defaults
from ..cores.topics import TOPICS, resolve
from .bag_io import BagError, BagReader
from .replay import live_names, offline


def calibrate(bag: str | Path, out: str | Path, *, distro: str = 'jazzy',
              calibration: str | Path | None = None, model_parameters: dict | None = None,
              voltages_topic: str = TOPICS['daq/voltages'].name,
              phase: str = 'calibration', strains: str = 'full',
              remap: dict[str, str] | None = None) -> dict:
    """
    Fit gain and offset per sensor and write a calibration YAML; returns the fit.

    The commands are read from the model node's ``rod_lengths_topic`` and the samples from
    ``voltages_topic``, as the live nodes would; ``remap`` renames the bag's topics to those
    names first, as replay's does. The true lengths come from the ``strains`` preset, by
    default the full six-strain model: what a poorer model misses would otherwise go into the
    gains and offsets.
    """
    nominal = load_calibration(calibration)
    commands = with_defaults(MODEL_PARAMETERS, model_parameters)['rod_lengths_topic']
    used = {resolve(commands): 'rod_lengths', resolve(voltages_topic): 'daq/voltages',
            TOPICS['session/phase'].fully_qualified: 'session/phase'}
    predicted: dict[int, np.ndarray] = {}
    with BagReader(bag, distro) as reader:
        live = live_names(str(bag), reader.topics, remap or {})
        recorded = {new: old for old, new in live.items()}
        reader.require({recorded.get(name, name): TOPICS[key].msgtype
                        for name, key in used.items()})
        factory = msgs.MessageFactory.for_typestore(reader.typestore)

        def publish(topic, msg):
            if topic == 'pss_lengths/predicted':
                names, lengths = msgs.read_joint_positions(msg)
                by_name = dict(zip(names, lengths))
                predicted[msgs.stamp_ns(msg)] = np.array([by_name[n] for n in nominal.names])

        core = ModelCore(factory, publish, dict(offline(model_parameters), strains=strains))
        model = core.estimator.model
        sensors = [sensor.name for sensor in model.sensors]
        if sensors != list(nominal.names):
            raise ValueError(f'calibration: {len(nominal.names)} channels '
                             f'({", ".join(nominal.names)}), the robot '
                             f'{model.description.name} has {len(sensors)} sensors '
                             f'({", ".join(sensors)}): a nominal calibration of this robot, '
                             'one channel per sensor in order')
        rest = model.rod_paths.rest
        span = {s.name: s.span[1] - s.span[0] for s in model.sensors}
        sensor_rod = {s.name: s.rod for s in model.sensors}
        current, active, rows = None, False, []
        for message in reader.messages():
            topic = used.get(live[message.topic])
            if topic == 'session/phase':
                active = reader.deserialize(message).data == phase
            elif not active:
                continue
            elif topic == 'rod_lengths':
                msg = reader.deserialize(message)
                if core.on_rod_lengths(msg):
                    names, lengths = msgs.read_joint_positions(msg)
                    by_name = dict(zip(names, lengths))
                    current = (msgs.stamp_ns(msg), np.array([by_name[r.name] for r in model.rods]))
            elif topic == 'daq/voltages' and current is not None:
                volts = msgs.read_floats(reader.deserialize(message))
                rows.append((current[0], current[1], volts))
    if len(rows) < 3:
        raise BagError(f'{bag}: fewer than 3 DAQ samples in the {phase!r} phase')
    strain_model, strain_paper, relative = [], [], []
    for stamp, rods, volts in rows:
        lengths = predicted[stamp]
        strain_model.append(lengths / np.array([span[n] for n in nominal.names]) - 1.0)
        # The paper's estimate: a piece's share of its own module's rod path, rod length / 3.
        own = np.array([_module_path(rods, rest, sensor_rod[n], model) for n in nominal.names])
        module = np.array([_module_path(rest, rest, sensor_rod[n], model) for n in nominal.names])
        strain_paper.append(own / module - 1.0)
        relative.append(nominal.resistance(volts) / nominal.rest_resistance - 1.0)
    x, x_paper, y = (np.array(v) for v in (strain_model, strain_paper, relative))
    fit = {}
    for i, name in enumerate(nominal.names):
        gain, offset = np.polyfit(x[:, i], y[:, i], 1)
        residual = y[:, i] - (gain * x[:, i] + offset)
        r2 = 1.0 - residual.var() / y[:, i].var()
        # The residual's spread in length: dR/R0 = gain * strain, length = l0 (1 + strain).
        noise = nominal.rest_length[i] * np.sqrt(residual @ residual / max(1, residual.size - 2))
        noise /= abs(gain)
        length_gap = np.abs(x[:, i] - x_paper[:, i]) * span[name]
        fit[name] = {'gain': float(gain), 'offset': float(offset), 'r_squared': float(r2),
                     'length_noise': float(max(noise, 1e-9)),
                     'rest_resistance': float(nominal.rest_resistance[i]),
                     'rest_length': float(nominal.rest_length[i]),
                     'paper_estimate_max_gap_mm': float(1e3 * length_gap.max()),
                     'samples': int(x.shape[0])}
    _write(out, nominal, fit)
    return fit


def _module_path(rods: np.ndarray, rest: np.ndarray, k: int, model) -> float:
    """Path length of rod k over its own module: minus the proximal links it crosses."""
    link = model.rods[k].link
    proximal = [i for i, r in enumerate(model.rods) if r.link < link]
    if not proximal:
        return float(rods[k])
    inner = float(np.mean(rods[proximal]))
    between = sum(model.links[i].length for i in range(model.rods[proximal[0]].link + 1, link))
    return float(rods[k]) - inner - between


def _write(out: str | Path, nominal, fit: dict) -> None:
    circuit = {'type': nominal.circuit}
    if nominal.circuit == 'voltage_divider':
        circuit.update(supply_voltage=nominal.supply_voltage,
                       reference_resistance=nominal.reference_resistance)
    else:
        circuit['ohms_per_volt'] = nominal.ohms_per_volt
    sensors = {name: {k: v for k, v in values.items()
                      if k in ('gain', 'offset', 'rest_resistance', 'rest_length', 'r_squared',
                               'length_noise')}
               for name, values in fit.items()}
    data = {'pss_calibration': {
        'channels': list(nominal.names), 'circuit': circuit,
        'defaults': {'rest_length': float(nominal.rest_length[0]),
                     'rest_resistance': float(nominal.rest_resistance[0]),
                     'gain': float(np.mean([v['gain'] for v in fit.values()])), 'offset': 0.0},
        'sensors': sensors}}
    header = ('# PSS calibration fitted by `python -m rdsr_model calibrate` from a recorded\n'
              '# calibration phase: dR/R0 = gain * strain + offset; r_squared is the fit and\n'
              '# length_noise (m) the spread of its residual as a length.\n')
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(header + yaml.safe_dump(data, sort_keys=False))
