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

"""Simulated sessions: what the paper recorded, made by the model itself."""

from dataclasses import replace

import numpy as np
import pytest

from rdsr_model.cores import messages as msgs
from rdsr_model.cores.pss_calibration import load_calibration
from rdsr_model.maths.units import GRAM_FORCE
from rdsr_model.offline.bag_io import BagReader
from rdsr_model.offline.session import SessionOptions, simulate_session

EXACT = SessionOptions(configurations=2, calibration_steps_mm=(0.0, -3.0, 3.0), seed=4,
                       camera_noise_m=0.0, voltage_noise_v=0.0, drift_v_per_s=0.0)


@pytest.fixture(scope='module')
def session(tmp_path_factory):
    path = tmp_path_factory.mktemp('session') / 'exact'
    summary = simulate_session(path, EXACT)
    with BagReader(path) as reader:
        messages = [(m.topic, reader.deserialize(m)) for m in reader.messages()]
    return summary, messages


def test_the_plan_is_the_papers(session):
    summary, messages = session
    commands = [msg for topic, msg in messages if topic == '/rod_lengths']
    assert len(commands) == len(summary['commands']) == 3 + 2 * 4
    phases = [msg.data for topic, msg in messages if topic == '/session/phase']
    assert phases == ['calibration', 'evaluation']
    loads = [msgs.read_wrench(msg)[1][0] / GRAM_FORCE for topic, msg in messages
             if topic == '/tip_wrench']
    assert np.allclose(loads[3:], [0, 100, 200, 300] * 2)
    samples = sum(topic == '/daq/voltages' for topic, _ in messages)
    assert samples == len(commands) * round(EXACT.hold_s * EXACT.daq_rate_hz)


def test_without_noise_the_truth_is_the_model(session):
    summary, messages = session
    truths = [np.array([m.point.x, m.point.y, m.point.z]) for t, m in messages
              if t == '/tip/ground_truth']
    assert np.array_equal(truths, [c['tip'] for c in summary['commands']])
    truth = replace(load_calibration(), gain=np.array(summary['gains']),
                    offset=np.array(summary['offsets']))
    command, lengths = -1, []
    for topic, msg in messages:
        if topic == '/rod_lengths':
            command += 1
        elif topic == '/daq/voltages':
            lengths.append((command, truth.lengths(msgs.read_floats(msg))))
    for k, measured in lengths:
        assert np.allclose(measured, summary['commands'][k]['sensors'], rtol=0, atol=1e-12)
    assert not np.allclose(summary['gains'], load_calibration().gain)   # the truth is perturbed
