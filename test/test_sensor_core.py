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

"""The sensor node core and the calibration, with rosbags message classes."""

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from conftest import CONFIG
from rdsr_model import messages as msgs
from rdsr_model.calibration import load_calibration
from rdsr_model.description import DescriptionError
from rdsr_model.sensor_core import SensorCore

F = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
NAMES = [f'S{i}' for i in range(1, 19)]
MS = 1_000_000


@pytest.fixture
def core():
    out = []
    return SensorCore(F, lambda t, m: out.append((t, m))), out


def last(out, topic):
    return [m for t, m in out if t == topic][-1]


def test_calibration_inverts_exactly():
    cal = load_calibration(CONFIG / 'pss_calibration.yaml')
    lengths = np.linspace(0.045, 0.055, 18)
    assert np.allclose(cal.lengths(cal.voltages_for(lengths)), lengths, atol=1e-15)
    # Voltage divider: V = Vs R / (R_ref + R); at rest R = R_ref, V = Vs / 2.
    assert np.allclose(cal.voltages_for(np.full(18, 0.05)), 2.5)


def test_direct_circuit(tmp_path):
    text = (
        (CONFIG / 'pss_calibration.yaml')
        .read_text()
        .replace('type: voltage_divider', 'type: direct\n    ohms_per_volt: 2000.0')
    )
    path = tmp_path / 'cal.yaml'
    path.write_text(text)
    cal = load_calibration(path)
    assert np.allclose(cal.lengths(np.full(18, 5.0)), 0.05)


@pytest.mark.parametrize(
    'old, new, fragment',
    [
        ('type: voltage_divider', 'type: bridge', 'circuit.type'),
        ('gain: 2.5', 'gain: 0.0', 'gain: must be nonzero'),
        ('rest_length: 0.050', 'rest_length: -1', 'rest_length'),
        ('sensors: {}', 'sensors: {S99: {gain: 1.0}}', 'keys must be channel names'),
    ],
)
def test_bad_calibration_names_the_key(tmp_path, old, new, fragment):
    path = tmp_path / 'cal.yaml'
    path.write_text((CONFIG / 'pss_calibration.yaml').read_text().replace(old, new))
    with pytest.raises(DescriptionError, match=fragment):
        load_calibration(path)


def test_measured_lengths_and_pairing(core):
    core, out = core
    cal = core.calibration
    measured = np.linspace(0.048, 0.052, 18)
    predicted = measured - 0.002
    core.on_voltages(msgs.float_array(F, cal.voltages_for(measured)), 1000 * MS)
    assert np.allclose(last(out, 'pss_lengths/measured').position, measured)
    core.on_predicted(msgs.joint_state(F, 1010 * MS, NAMES[::-1], position=predicted[::-1]))
    assert not [t for t, _ in out if t == 'pss_lengths/error']  # a nearer sample may still come
    core.on_voltages(msgs.float_array(F, cal.voltages_for(measured + 0.001)), 1015 * MS)
    error = last(out, 'pss_lengths/error')
    assert msgs.stamp_ns(error) == 1010 * MS
    assert np.allclose(error.position, 0.003)  # the nearer (later) sample
    assert np.allclose(core.errors.rmse, 0.003)
    assert np.allclose(core.errors.relative_rmse, 0.003 / (measured + 0.001))


def test_prediction_without_a_near_measurement_is_counted(core):
    core, out = core
    cal = core.calibration
    core.on_voltages(msgs.float_array(F, cal.voltages_for(np.full(18, 0.05))), 0)
    core.on_predicted(msgs.joint_state(F, 500 * MS, NAMES, position=np.full(18, 0.05)))
    core.on_voltages(msgs.float_array(F, cal.voltages_for(np.full(18, 0.05))), 1000 * MS)
    assert core.unpaired == 1 and core.errors.count == 0
    core.on_predicted(msgs.joint_state(F, 1001 * MS, NAMES, position=np.full(18, 0.05)))
    core.flush()
    assert core.errors.count == 1


@pytest.mark.parametrize(
    'data, fragment',
    [
        ([2.5] * 5, 'expected 18 channels'),
        ([2.5] * 17 + [np.nan], 'data[17] (S18)'),
        ([2.5] * 3 + [5.0] + [2.5] * 14, 'outside the circuit range'),
    ],
)
def test_bad_voltages_are_reported(core, data, fragment):
    core, out = core
    assert not core.on_voltages(msgs.float_array(F, data), 0)
    status = last(out, 'diagnostics').status[0]
    assert msgs.diagnostic_level(status) == msgs.ERROR and fragment in status.message
    assert core.on_voltages(msgs.float_array(F, [2.5] * 18), 1)


def test_bad_prediction_is_reported(core):
    core, out = core
    assert not core.on_predicted(msgs.joint_state(F, 0, NAMES[:3], position=np.full(3, 0.05)))
    assert 'missing' in last(out, 'diagnostics').status[0].message


def test_ok_statuses_are_rate_limited_but_errors_are_not(core):
    core, out = core
    volts = core.calibration.voltages_for(np.full(18, 0.05))
    for k in range(50):                                    # pairs 2 ms apart
        core.on_voltages(msgs.float_array(F, volts), k * 2 * MS)
        core.on_predicted(msgs.joint_state(F, k * 2 * MS + MS, NAMES, position=np.full(18, 0.05)))
    core.on_voltages(msgs.float_array(F, volts), 100 * MS)
    statuses = [m.status[0] for t, m in out if t == 'diagnostics']
    assert core.errors.count == 50
    assert 1 <= len(statuses) <= 2                         # one per 0.1 s of stamps
    core.on_voltages(msgs.float_array(F, volts[:3]), 101 * MS)
    assert msgs.diagnostic_level(last(out, 'diagnostics').status[0]) == msgs.ERROR
