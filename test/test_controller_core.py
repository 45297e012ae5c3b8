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

"""The controller's core: closed on the sensing cores against a simulated robot (NodeLoop)."""

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from rdsr_model.cores import messages as msgs
from rdsr_model.cores.controller_core import ControllerCore
from rdsr_model.offline.node_loop import NodeLoop

MS = 1_000_000
RODS = [f'rod_{i}' for i in range(1, 7)]
FACTORY = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
TARGET = np.array([0.31, 0.03, 0.02])
UNTIMED = {'solve_budget': 10.0}    # a solve never pauses: ticks independent of the machine
ONE_STEP = {'solve_budget': 1e-4}   # every solve pauses after each step (one is longer)


def translation(p):
    g = np.eye(4)
    g[:3, 3] = p
    return g


def target(stamp, p=TARGET, frame='base_link'):
    return msgs.pose_stamped(FACTORY, stamp, frame, translation(p))


def path(stamps, points, frame='base_link'):
    return FACTORY.new('nav_msgs/msg/Path', header=msgs.header(FACTORY, 0, frame), poses=[
        msgs.pose_stamped(FACTORY, s, frame, translation(p)) for s, p in zip(stamps, points)])


def feedback(stamp, p, frame='base_link'):
    return msgs.pose_with_covariance_stamped(FACTORY, stamp, frame, translation(p),
                                             np.eye(6) * 1e-8)


def wrench(stamp, force, frame='base_link'):
    return msgs.wrench_stamped(FACTORY, stamp, frame, list(force) + [0.0, 0.0, 0.0])


def settle(controller=None):
    """Run 4 s to the target: a truth 15 % stiffer, 5 % heavier, under an untold 1.1 N load."""
    loop = NodeLoop(controller={**UNTIMED, **(controller or {})})
    loop.sim.on_tip_wrench(wrench(0, [1.0, 0.5, 0.0]))
    loop.controller.on_target(target(0))
    stamp = loop.run(MS, 4.0)
    return loop, stamp


@pytest.fixture(scope='module')
def settled():
    return settle()


def test_the_loop_brings_the_robots_tip_to_the_target(settled):
    loop, _ = settled
    assert loop.sim.params['modulus_scale'] == 1.15
    assert np.linalg.norm(loop.sim.state.tip - TARGET) < 5e-4
    assert loop.controller.counts['held'] == 0 and loop.controller.counts['failed'] == 0
    # Open loop (no load fed forward, no correction to speak of) the same target is missed.
    open_loop, _ = settle({'use_load_feedback': False, 'correction_gain': 1e-3})
    assert np.linalg.norm(open_loop.sim.state.tip - TARGET) > 3e-3


def test_stale_feedback_holds_the_last_command_and_says_so(settled):
    loop, stamp = settled
    loop.feedback = False
    before = len(loop.commands)
    loop.run(stamp, 0.5)
    sent = [msgs.values_by_name(m, loop.controller.rod_names) for m in loop.commands[before:]]
    assert len(sent) == 50 and np.array_equal(sent[-1], sent[-20])
    assert loop.controller.counts['held'] >= 35
    assert 'feedback stale' in loop.controller.last_error


def test_nothing_is_sent_before_a_target():
    out = []
    core = ControllerCore(FACTORY, lambda t, m: out.append(t),
                          {**UNTIMED, 'diagnostics_period': 0.0})
    assert not core.tick(10 * MS)
    assert out == ['/diagnostics']


def test_a_trajectory_is_followed_between_its_stamps():
    core = ControllerCore(FACTORY, lambda t, m: None, UNTIMED)
    assert core.on_trajectory(path([0, 100 * MS], [TARGET, TARGET + [0, 0.01, 0]]))
    assert np.allclose(core.reference.at(50 * MS), TARGET + [0, 0.005, 0])
    assert np.allclose(core.reference.at(10**9), TARGET + [0, 0.01, 0])


@pytest.mark.parametrize('msg, named', [
    (path([0, 0], [TARGET, TARGET]), 'poses[1].header.stamp'),
    (path([0, 1], [TARGET, [np.nan, 0, 0]]), 'poses[1].pose.position'),
    (path([], []), 'poses: 0'),
    (path([0], [TARGET], frame='world'), "header.frame_id 'world'"),
])
def test_a_bad_trajectory_is_one_line_and_keeps_the_reference(msg, named):
    core = ControllerCore(FACTORY, lambda t, m: None, UNTIMED)
    core.on_target(target(0))
    assert not core.on_trajectory(msg)
    assert named in core.last_error and '\n' not in core.last_error, core.last_error
    assert core.reference.stamps.size == 1


def measured(core, stamp, lengths, names=None):
    return msgs.joint_state(FACTORY, stamp, names or core.rod_names, position=lengths)


def test_the_rods_start_where_the_actuators_say_they_are():
    """Restarted while bent: the first commands are speed-limited from the rods' lengths."""
    sent = []
    core = ControllerCore(FACTORY, lambda t, m: t == 'rod_lengths' and sent.append(m), UNTIMED)
    rest = core.inverse.problem.rest_lengths
    bent = rest * (1.0 + np.array([0.05, -0.05, 0.0, 0.04, -0.04, 0.0]))
    assert core.on_measured_lengths(measured(core, 0, bent))
    core.on_target(target(0))
    for k in range(1, 4):
        assert core.tick(k * 10 * MS)
        assert core.on_feedback(feedback(k * 10 * MS + 5 * MS, core.last_step.model_tip))
    assert not core.last_step.held
    lengths = [msgs.values_by_name(m, core.rod_names) for m in sent]
    assert np.array_equal(lengths[0], bent)            # the first tick: no time to move
    reach = core.options.max_rod_speed * 10e-3
    assert all(np.all(np.abs(b - a) <= reach + 1e-12) for a, b in zip(lengths, lengths[1:]))
    assert np.max(np.abs(lengths[1] - bent)) > 0.5 * reach      # moving, from the bent rods
    # Once commands go out, they say where the rods go: a report changes nothing.
    assert core.on_measured_lengths(measured(core, 40 * MS, rest))
    assert np.array_equal(core.controller.command, lengths[-1])


@pytest.mark.parametrize('change, named', [
    (lambda rest, names: (rest * [1.5, 1, 1, 1, 1, 1], names), 'rod_1: '),
    (lambda rest, names: (rest * [1, np.nan, 1, 1, 1, 1], names), 'rod_2'),
    (lambda rest, names: (rest[:5], names[:5]), 'rod_6'),
])
def test_a_bad_measured_length_is_one_line_and_keeps_the_start(change, named):
    core = ControllerCore(FACTORY, lambda t, m: None, UNTIMED)
    rest = core.inverse.problem.rest_lengths
    lengths, names = change(rest, list(core.rod_names))
    assert not core.on_measured_lengths(measured(core, 0, lengths, names))
    assert named in core.last_error and '\n' not in core.last_error, core.last_error
    assert np.array_equal(core.controller.command, rest) and np.array_equal(core.start, rest)


def _good(rng, stamp, tip):
    kind = rng.integers(3)
    if kind == 0:
        offset = rng.uniform(-0.15, 0.15, 3) if rng.random() < 0.3 else rng.normal(0, 0.01, 3)
        return 'on_target', target(stamp, TARGET + offset)
    if kind == 1:
        if rng.random() < 0.3:
            return 'on_modulus', modulus(stamp, rng.uniform(0.8, 1.25, 2))
        return 'on_tip_wrench', wrench(stamp, rng.uniform(-1.5, 1.5, 3))
    return 'on_feedback', feedback(stamp, tip + rng.normal(0, 2e-3, 3))


def _bad(rng, stamp, tip):
    return [
        ('on_target', target(stamp, [np.nan, 0.0, 0.0])),
        ('on_target', target(stamp, TARGET, frame='rdsr_tip')),
        ('on_trajectory', path([stamp, stamp - 1], [TARGET, TARGET])),
        ('on_tip_wrench', wrench(stamp, [1e6, 0.0, 0.0])),
        ('on_tip_wrench', wrench(stamp, [np.inf, 0.0, 0.0])),
        ('on_tip_wrench', wrench(stamp, [1.0, 0.0, 0.0], frame='rdsr_tip')),
        ('on_feedback', feedback(stamp, [np.nan, 0.0, 0.0])),
        ('on_feedback', feedback(stamp, tip + [0.3, 0.0, 0.0])),     # implausibly far
        ('on_feedback', feedback(stamp - 10**9, tip)),                # older than the last
        ('on_measured_lengths', msgs.joint_state(FACTORY, stamp, RODS, position=[np.inf] * 6)),
        ('on_measured_lengths', msgs.joint_state(FACTORY, stamp, RODS[:5], position=[0.2] * 5)),
        ('on_modulus', modulus(stamp, [0.01, 1.0])),
    ][rng.integers(12)]


@pytest.mark.slow
@pytest.mark.parametrize('budget', [UNTIMED, ONE_STEP], ids=['untimed', 'one step a tick'])
def test_fuzzed_no_command_leaves_the_limits_and_bad_input_changes_nothing(budget):
    rng = np.random.default_rng(7)
    fuzzed, twin = [], []
    core = ControllerCore(FACTORY, lambda t, m: t == 'rod_lengths' and fuzzed.append(m), budget)
    clean = ControllerCore(FACTORY, lambda t, m: t == 'rod_lengths' and twin.append(m), budget)
    speed, low, high = core.options.max_rod_speed, core.inverse.low, core.inverse.high
    tip, paused = TARGET, 0
    for k in range(1, 301):
        stamp = k * 10 * MS
        for _ in range(rng.integers(3)):
            method, msg = _good(rng, stamp, tip)
            for c in (core, clean):
                getattr(c, method)(msg)
        method, msg = _bad(rng, stamp, tip)
        assert not getattr(core, method)(msg)
        core.tick(stamp)
        clean.tick(stamp)
        if core.last_step is not None and core.last_step.model_tip is not None:
            tip = core.last_step.model_tip
        paused += core.last_step is not None and 'inverse under way' in core.last_step.reason
    assert len(fuzzed) == len(twin) > 100
    assert (paused > 0) == (budget is ONE_STEP)
    previous = None
    for a, b in zip(fuzzed, twin):
        lengths = msgs.values_by_name(a, core.rod_names)
        assert np.array_equal(lengths, msgs.values_by_name(b, core.rod_names))
        assert np.all((low <= lengths) & (lengths <= high))
        if previous is not None:
            dt = (msgs.stamp_ns(a) - previous[0]) * 1e-9
            assert np.all(np.abs(lengths - previous[1]) <= speed * dt + 1e-12)
        previous = (msgs.stamp_ns(a), lengths)


def modulus(stamp, scales, names=('module_1', 'module_2')):
    return msgs.joint_state(FACTORY, stamp, list(names), position=scales)


def test_the_model_solves_with_the_estimated_moduli_filtered():
    """The first estimate taken as it is, the next ones followed at modulus_gain (log scale)."""
    core = ControllerCore(FACTORY, lambda t, m: None, {**UNTIMED, 'modulus_gain': 2.0})
    assert core.on_modulus(modulus(0, [1.2, 0.9]))
    assert np.allclose(core.inverse.modulus_scale, [1.2, 0.9])
    assert core.on_modulus(modulus(100 * MS, [1.5, 0.9]))
    weight = 1.0 - np.exp(-2.0 * 0.1)
    assert np.allclose(core.inverse.modulus_scale,
                       [np.exp(np.log(1.2) + weight * np.log(1.5 / 1.2)), 0.9])
    expected = core.inverse.modulus_scale
    # A solve sees them: its command is not the nominal model's for the same target, and the
    # scales survive the rods' switch to springs and a change of the inverse's parameters.
    nominal = ControllerCore(FACTORY, lambda t, m: None, UNTIMED)
    answers = [c.inverse.solve(TARGET).lengths for c in (core, nominal)]
    assert np.max(np.abs(answers[0] - answers[1])) > 2e-5     # 0.1 mm, unloaded
    assert core.set_parameters({'max_iterations': 150})[0]
    assert np.allclose(core.inverse.problem.modulus_scale, expected, rtol=0, atol=0)
    core.inverse._make_springs()
    assert np.array_equal(core.inverse.problem.modulus_scale, expected)
    # Switched off live: the description's moduli, and the next estimate taken as it comes.
    assert core.set_parameters({'use_modulus_feedback': False})[0]
    assert np.array_equal(core.inverse.modulus_scale, [1.0, 1.0])
    assert core.on_modulus(modulus(300 * MS, [1.2, 0.9]))
    assert np.array_equal(core.inverse.modulus_scale, [1.0, 1.0])
    assert core.set_parameters({'use_modulus_feedback': True})[0]
    assert core.on_modulus(modulus(400 * MS, [1.3, 0.8]))
    assert np.allclose(core.inverse.modulus_scale, [1.3, 0.8])


@pytest.mark.parametrize('msg, named', [
    (modulus(0, [20.0, 1.0]), 'module_1: 20'),
    (modulus(0, [1.0, np.nan]), 'module_2'),
    (modulus(0, [1.0], names=('module_1',)), 'module_2'),
])
def test_a_bad_modulus_is_one_line_and_changes_nothing(msg, named):
    core = ControllerCore(FACTORY, lambda t, m: None, UNTIMED)
    assert not core.on_modulus(msg)
    assert named in core.last_error and '\n' not in core.last_error, core.last_error
    assert np.array_equal(core.inverse.modulus_scale, [1.0, 1.0])
