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

"""The simulated robot's core: its outputs, its actuators, its truth, and bad input."""

from collections import Counter

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from rdsr_model.cores import messages as msgs
from rdsr_model.cores.sim_core import SimCore
from rdsr_model.gvs.solver import SolverError

MS = 1_000_000
FACTORY = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
EXACT = {'voltage_noise': 0.0, 'voltage_drift': 0.0, 'camera_noise': 0.0, 'rod_force_noise': 0.0,
         'diagnostics_period': 0.0}
BENT = np.array([-4e-3, 2e-3, 2e-3, 6e-3, -3e-3, -3e-3])


def sim(params=None, **kwargs):
    out = []
    core = SimCore(FACTORY, lambda topic, msg: out.append((topic, msg)), params, **kwargs)
    return core, out


def command(core, delta, stamp=0, names=None):
    lengths = core.robot.problem.rest_lengths + delta
    return msgs.joint_state(FACTORY, stamp, names or core.rod_names, position=lengths)


def test_it_publishes_at_its_rates():
    core, out = sim({'camera_rate': 30.0, 'rod_force_rate': 100.0, 'diagnostics_period': 0.1})
    for k in range(1, 1001):                 # 1 s at the default 1 kHz DAQ
        assert core.tick(k * MS)
    counts = Counter(topic for topic, _ in out)
    assert counts == {'daq/voltages': 1000, 'tip/ground_truth': 30, 'rod_forces/measured': 100,
                      'rod_lengths/measured': 100, '/diagnostics': 10}
    assert core.solves == 100                # truth_rate 100 Hz


def test_the_voltages_read_as_the_truths_sensors_and_the_truth_is_not_the_model():
    core, out = sim(dict(EXACT, truth_rate=0.0, rod_force_rate=1000.0))
    nominal, _ = sim(dict(EXACT, modulus_scale=1.0, density_scale=1.0, truth_rate=0.0))
    load = msgs.wrench_stamped(FACTORY, 0, 'base_link', [0.0, 1.0, 0.0, 0, 0, 0])
    for c in (core, nominal):
        c.on_tip_wrench(load)
        c.on_rod_lengths(command(c, BENT), 0)
        c.tick(500 * MS)
    volts = msgs.read_floats(next(m for t, m in reversed(out) if t == 'daq/voltages'))
    assert np.allclose(core.calibration.lengths(volts), core.state.sensors[core.channels],
                       rtol=0, atol=1e-12)
    forces = next(m for t, m in reversed(out) if t == 'rod_forces/measured')
    assert np.allclose(forces.effort, core.state.rod_forces, rtol=0, atol=1e-12)
    measured = next(m for t, m in reversed(out) if t == 'rod_lengths/measured')
    assert np.array_equal(msgs.values_by_name(measured, core.rod_names), core.state.rod_lengths)
    # 15 % stiffer, 5 % heavier: under a 1 N load its tip is millimetres from the nominal's.
    assert np.linalg.norm(core.state.tip - nominal.state.tip) > 2e-3
    assert np.allclose(core.state.rod_lengths, nominal.state.rod_lengths, atol=1e-15)


def test_the_actuators_take_a_command_after_their_latency_at_their_speed():
    core, _ = sim(dict(EXACT, actuation_latency=0.05, max_rod_speed=0.02, truth_rate=0.0))
    rest = core.robot.problem.rest_lengths
    core.on_rod_lengths(command(core, BENT), 10 * MS)
    core.tick(59 * MS)
    assert np.array_equal(core.state.rod_lengths, rest)
    core.tick(159 * MS)                      # taken, and 0.1 s since the last tick: 2 mm
    assert np.allclose(np.abs(core.state.rod_lengths - rest),
                       np.minimum(np.abs(BENT), 2e-3 - 1e-10), atol=1e-9)


def test_random_steps_move_the_load_within_its_bound():
    core, _ = sim(dict(EXACT, load_source='random_steps', load_step_period=0.1, max_load=2.0,
                       truth_rate=0.0))
    loads = []
    for k in range(1, 51):
        core.tick(k * 10 * MS)
        loads.append(core.load.copy())
    distinct = np.unique(np.array(loads), axis=0)
    assert len(distinct) == 5 and np.all(np.linalg.norm(distinct[:, :3], axis=1) <= 2.0)
    assert np.all(distinct[:, 3:] == 0.0)
    wrench = msgs.wrench_stamped(FACTORY, 0, 'base_link', [1.0, 0, 0, 0, 0, 0])
    assert not core.on_tip_wrench(wrench) and 'load_source is random_steps' in core.last_error


@pytest.mark.parametrize('bad, named', [
    ('names', 'name'), ('nan', 'position'), ('long', 'rod_1'),
    ('load frame', 'frame_id'), ('load nan', 'finite'), ('load huge', 'max_tip_force')])
def test_bad_input_is_one_line_and_changes_nothing(bad, named):
    core, out = sim(dict(EXACT, truth_rate=0.0))
    twin, twin_out = sim(dict(EXACT, truth_rate=0.0))
    load = msgs.wrench_stamped(FACTORY, 0, 'base_link', [0.5, 0.2, 0, 0, 0, 0])
    for c in (core, twin):
        c.on_tip_wrench(load)
        c.on_rod_lengths(command(c, BENT), 0)
        c.tick(100 * MS)
    delta = {'nan': np.full(6, np.nan), 'long': np.full(6, 10.0)}.get(bad, -BENT)
    names = list(reversed(core.rod_names))[:5] if bad == 'names' else None
    if bad.startswith('load'):
        frame = 'tip' if bad == 'load frame' else 'base_link'
        force = {'load nan': np.nan, 'load huge': 1e6}.get(bad, 1.0)
        assert not core.on_tip_wrench(msgs.wrench_stamped(FACTORY, 0, frame,
                                                          [force, 0, 0, 0, 0, 0]))
    else:
        assert not core.on_rod_lengths(command(core, delta, names=names), 50 * MS)
    message = core.last_error
    assert named in message and '\n' not in message, message
    out.clear()
    twin_out.clear()
    for c in (core, twin):
        c.tick(200 * MS)
    assert np.array_equal(core.state.tip, twin.state.tip)
    assert [t for t, _ in out] == [t for t, _ in twin_out]


def test_a_truth_that_does_not_solve_publishes_nothing_and_recovers(monkeypatch):
    core, out = sim(dict(EXACT, truth_rate=0.0, camera_rate=0.0))
    advance = core.robot.advance

    def fail(stamp):
        raise SolverError('no equilibrium')

    monkeypatch.setattr(core.robot, 'advance', fail)
    assert not core.tick(MS) and not core.tick(2 * MS)
    assert 'does not solve: no equilibrium' in core.last_error
    assert all(topic == '/diagnostics' for topic, _ in out)
    monkeypatch.setattr(core.robot, 'advance', advance)
    out.clear()
    assert core.tick(3 * MS) and [topic for topic, _ in out] == [
        'daq/voltages', 'rod_lengths/measured', '/diagnostics']


def test_what_the_truth_is_built_from_cannot_change_live():
    core, _ = sim()
    ok, reason = core.set_parameters({'modulus_scale': 1.3})
    assert not ok and 'modulus_scale' in reason and 'restart' in reason
    ok, _ = core.set_parameters({'camera_rate': 5.0, 'voltage_noise': 1e-3})
    assert ok and core.params['camera_rate'] == 5.0
