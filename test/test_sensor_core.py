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

from support import CONFIG
from rdsr_model.cores import messages as msgs
from rdsr_model.cores.pss_calibration import load_calibration
from rdsr_model.gvs.yaml_config import ConfigError
from rdsr_model.cores.sensor_core import SensorCore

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
    with pytest.raises(ConfigError, match=fragment):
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
    status = last(out, '/diagnostics').status[0]
    assert msgs.diagnostic_level(status) == msgs.ERROR and fragment in status.message
    assert core.on_voltages(msgs.float_array(F, [2.5] * 18), 1)


def test_bad_prediction_is_reported_at_its_stamp(core):
    core, out = core
    assert not core.on_predicted(msgs.joint_state(F, 600 * MS, NAMES[:3],
                                                  position=np.full(3, 0.05)))
    diagnostics = last(out, '/diagnostics')
    assert 'missing' in diagnostics.status[0].message
    assert msgs.stamp_ns(diagnostics) == 600 * MS


def test_ok_statuses_are_rate_limited_but_errors_are_not(core):
    core, out = core
    volts = core.calibration.voltages_for(np.full(18, 0.05))
    for k in range(50):                                    # pairs 2 ms apart
        core.on_voltages(msgs.float_array(F, volts), k * 2 * MS)
        core.on_predicted(msgs.joint_state(F, k * 2 * MS + MS, NAMES, position=np.full(18, 0.05)))
    core.on_voltages(msgs.float_array(F, volts), 100 * MS)
    statuses = [m.status[0] for t, m in out if t == '/diagnostics']
    assert core.errors.count == 50
    assert 1 <= len(statuses) <= 2                         # one per 0.1 s of stamps
    core.on_voltages(msgs.float_array(F, volts[:3]), 101 * MS)
    assert msgs.diagnostic_level(last(out, '/diagnostics').status[0]) == msgs.ERROR


def volts_msg(core, lengths):
    return msgs.float_array(F, core.calibration.voltages_for(np.asarray(lengths, dtype=float)))


def prediction(stamp, value=0.05):
    return msgs.joint_state(F, stamp, NAMES, position=np.full(18, value))


def errors_at(out, stamp):
    return [m for t, m in out if t == 'pss_lengths/error' and msgs.stamp_ns(m) == stamp]


def test_a_far_future_prediction_is_a_warning_not_a_stall(core):
    core, out = core
    rest = np.full(18, 0.05)
    far = (2**31 - 1) * 10**9
    core.on_voltages(volts_msg(core, rest), 1000 * MS)
    for k in range(5000):
        assert core.on_predicted(prediction(far))
    assert len(core.pending) <= core.params['max_pending']
    for k in range(1, 4):
        stamp = 1000 * MS + k * 10 * MS
        assert core.on_predicted(prediction(stamp, 0.049))
        core.on_voltages(volts_msg(core, rest), stamp + MS)
        assert np.allclose(errors_at(out, stamp)[-1].position, 0.001)
        assert len(core.pending) == 0 and len(core.measured) <= 6  # 50 ms of 10 ms samples
    warnings = [m.status[0].message for t, m in out if t == '/diagnostics']
    assert any('more than max_stamp_gap (1 s): not paired' in w for w in warnings)
    assert core.unpaired == 5000


def test_pending_predictions_are_bounded_without_measurements(core):
    core, out = core
    assert core.set_parameters({'max_pending': 100}) == (True, '')
    for k in range(1000):
        core.on_predicted(prediction(k * MS))
    assert len(core.pending) == 100 and core.unpaired == 900
    assert 'more than max_pending (100)' in last(out, '/diagnostics').status[0].message


def test_a_measurement_stamp_jump_restarts_the_pairing(core):
    core, out = core
    rest = np.full(18, 0.05)
    core.on_voltages(volts_msg(core, rest), 1000 * MS)
    core.on_voltages(volts_msg(core, rest), (2**31 - 1) * 10**9)   # a clock glitch
    status = last(out, '/diagnostics').status[0]
    assert msgs.diagnostic_level(status) == msgs.WARN and 'pairing restarted' in status.message
    core.on_voltages(volts_msg(core, rest), 1010 * MS)             # and back
    core.on_predicted(prediction(1015 * MS, 0.049))
    core.on_voltages(volts_msg(core, rest), 1020 * MS)
    assert np.allclose(errors_at(out, 1015 * MS)[-1].position, 0.001)
    assert core.restarts == 2


def test_implausible_lengths_are_flagged_per_channel_and_left_out(core):
    core, out = core
    rest = np.full(18, 0.05)
    data = core.calibration.voltages_for(rest + 0.001)
    data[3], data[7] = 4.99, 4.9999999999                        # 10 m and 1e9 m
    assert core.on_voltages(msgs.float_array(F, data), 1000 * MS)
    status = last(out, '/diagnostics').status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert msgs.diagnostic_level(status) == msgs.WARN
    assert 'S4 reads' in status.message
    assert 'outside the plausible range [0.025, 0.1] m' in status.message
    assert '1 more' in status.message
    assert values['S4 implausible'] == values['S8 implausible'] == '1'
    assert values['implausible'] == '2'
    measured = last(out, 'pss_lengths/measured')
    assert list(measured.name) == [n for n in NAMES if n not in ('S4', 'S8')]
    assert np.allclose(measured.position, 0.051)
    core.on_predicted(prediction(1000 * MS))
    core.flush()
    error = last(out, 'pss_lengths/error')
    assert list(error.name) == list(measured.name) and np.allclose(error.position, 0.001)
    assert core.errors.count == 1 and list(core.errors.counts[[3, 7]]) == [0, 0]
    assert np.allclose(np.delete(core.errors.rmse, [3, 7]), 0.001)
    values = {kv.key: kv.value for kv in last(out, '/diagnostics').status[0].values}
    assert 'S4 rmse_mm' not in values and values['S1 rmse_mm'] == '1.000'


def test_bad_stamps_are_rejected(core):
    core, out = core
    rest = np.full(18, 0.05)
    assert not core.on_voltages(volts_msg(core, rest), 2**64 - 1)
    status = last(out, '/diagnostics').status[0]
    assert msgs.diagnostic_level(status) == msgs.ERROR
    assert 'does not fit builtin_interfaces/Time' in status.message
    assert not [t for t, _ in out if t == 'pss_lengths/measured']
    bad = prediction(0)
    bad.header.stamp.sec, bad.header.stamp.nanosec = 2**31 - 1, 2**32 - 1
    assert not core.on_predicted(bad) and not core.pending
    assert 'header.stamp' in last(out, '/diagnostics').status[0].message


@pytest.mark.parametrize('absurd', [1e300, 10.0, 1e-9])
def test_an_implausible_prediction_is_rejected_and_leaves_the_errors_finite(core, absurd):
    """A finite but absurd predicted length never enters the running errors."""
    core, out = core
    bad = np.full(18, 0.05)
    bad[4] = absurd
    core.on_voltages(volts_msg(core, np.full(18, 0.051)), 1000 * MS)
    assert not core.on_predicted(msgs.joint_state(F, 1000 * MS, NAMES, position=bad))
    status = last(out, '/diagnostics').status[0]
    assert msgs.diagnostic_level(status) == msgs.WARN
    assert 'position[S5]' in status.message and 'outside the plausible range' in status.message
    for k in range(1, 1001):
        core.on_voltages(volts_msg(core, np.full(18, 0.051)), (1000 + 10 * k) * MS)
        core.on_predicted(prediction((1000 + 10 * k) * MS))
    core.flush()
    assert core.errors.count == 1000 and np.allclose(core.errors.rmse, 0.001)


def test_a_robot_with_more_sensors_than_the_calibration_is_refused_naming_both_counts(core):
    """A three-module robot (27 sensors) against the 18-channel calibration: no pairing."""
    core, out = core
    core.on_voltages(volts_msg(core, np.full(18, 0.05)), 1000 * MS)
    names = [f'S{i}' for i in range(1, 28)]
    assert not core.on_predicted(msgs.joint_state(F, 1000 * MS, names,
                                                  position=np.full(27, 0.05)))
    message = last(out, '/diagnostics').status[0].message
    assert 'the robot predicts 27 sensors, the calibration has 18 channels' in message
    assert 'S19, S20' in message
    core.flush()
    assert core.errors.count == 0
