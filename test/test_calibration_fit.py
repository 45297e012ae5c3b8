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

"""Calibration fitting recovers the gains and offsets a simulated session was made with."""

import numpy as np
import pytest

from rdsr_model.cores.parameters import MODEL_PARAMETERS, load_ros_parameters
from rdsr_model.cores.pss_calibration import load_calibration
from rdsr_model.offline.bag_io import BagError
from rdsr_model.offline.calibration_fit import calibrate
from rdsr_model.offline.session import SessionOptions, simulate_session
from support import CONFIG

MODEL = load_ros_parameters(CONFIG / 'params.yaml', 'model_node', MODEL_PARAMETERS)


def test_calibration_recovers_the_simulated_gains(tmp_path):
    recorded = tmp_path / 'session'
    truth = simulate_session(recorded, SessionOptions(configurations=1, seed=5))
    fit = calibrate(recorded, tmp_path / 'cal.yaml', model_parameters=MODEL)
    gains = np.array([v['gain'] for v in fit.values()])
    offsets = np.array([v['offset'] for v in fit.values()])
    assert np.allclose(gains, truth['gains'], rtol=0.02)
    assert np.allclose(offsets, truth['offsets'], atol=1e-3)
    assert min(v['r_squared'] for v in fit.values()) > 0.99
    fitted = load_calibration(tmp_path / 'cal.yaml')
    assert np.allclose(fitted.gain, gains)


def test_calibration_records_the_length_noise_of_its_residual(tmp_path):
    """The residual's spread, as a length, is the DAQ noise the session was made with."""
    recorded = tmp_path / 'session'
    options = SessionOptions(configurations=1, seed=6, drift_v_per_s=0.0)
    simulate_session(recorded, options)
    fit = calibrate(recorded, tmp_path / 'cal.yaml', model_parameters=MODEL)
    nominal = load_calibration()
    # Near rest the divider reads V = Vs / 2, where d(dR/R0)/dV = 4 / Vs.
    per_volt = 4.0 / nominal.supply_voltage
    expected = np.array([0.050 * per_volt * options.voltage_noise_v / abs(v['gain'])
                         for v in fit.values()])
    noise = np.array([v['length_noise'] for v in fit.values()])
    assert np.all((0.8 < noise / expected) & (noise / expected < 1.25)), noise / expected
    assert np.array_equal(load_calibration(tmp_path / 'cal.yaml').length_noise, noise)


def test_a_namespaced_recording_calibrates_with_remaps(tmp_path):
    """The same session recorded under /robot: with remaps, the same fit; without, refused."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore
    recorded, namespaced = tmp_path / 'session', tmp_path / 'namespaced'
    simulate_session(recorded, SessionOptions(configurations=1, seed=5))
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([recorded], default_typestore=typestore) as reader, \
            Writer(namespaced, version=9) as writer:
        out = {c.topic: writer.add_connection(f'/robot{c.topic}', c.msgtype, typestore=typestore)
               for c in reader.connections}
        for connection, stamp, raw in reader.messages():
            writer.write(out[connection.topic], stamp, raw)
    remaps = {f'/robot/{t}': t for t in ('rod_lengths', 'daq/voltages', 'session/phase')}
    fit = calibrate(namespaced, tmp_path / 'ns.yaml', model_parameters=MODEL, remap=remaps)
    assert fit == calibrate(recorded, tmp_path / 'cal.yaml', model_parameters=MODEL)
    with pytest.raises(BagError, match="topic '/rod_lengths'"):
        calibrate(namespaced, tmp_path / 'none.yaml', model_parameters=MODEL)
    with pytest.raises(BagError, match='--remap /robot/rods: the bag has no such topic'):
        calibrate(namespaced, tmp_path / 'bad.yaml', model_parameters=MODEL,
                  remap={'/robot/rods': 'rod_lengths'})


def test_a_robot_whose_sensors_the_calibration_lacks_is_refused_naming_both_counts(tmp_path):
    """The three-module robot (27 sensors) against the bundled 18-channel calibration."""
    recorded = tmp_path / 'session'
    simulate_session(recorded, SessionOptions(configurations=1, seed=5))
    three = dict(MODEL, robot_description=str(CONFIG.parent / 'examples' / 'three_module.yaml'))
    with pytest.raises(ValueError, match=r'calibration: 18 channels \(S1, .*S18\), the robot '
                                         r'three_module has 27 sensors'):
        calibrate(recorded, tmp_path / 'cal.yaml', model_parameters=three)
    assert not (tmp_path / 'cal.yaml').exists()
