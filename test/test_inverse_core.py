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

"""The inverse-statics core with rosbags message classes (no ROS needed)."""

import warnings

import numpy as np
import pytest
from support import kernels_loaded_by, Recorder
from rosbags.typesys import Stores, get_typestore

from rdsr_model.cores import messages as msgs
from rdsr_model.cores.inverse_core import InverseCore
from rdsr_model.gvs.sampling import ShapeSampler
from rdsr_model.gvs.scene import Scene
from rdsr_model.gvs.solver import StaticsSolver
from rdsr_model.gvs.statics import StaticsProblem

F = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
RODS = [f'rod_{i}' for i in range(1, 7)]
MADE = np.array([0.158, 0.163, 0.161, 0.325, 0.336, 0.331])
LOAD = np.array([0.4, 1.1, -0.7, 0.0, 0.0, 0.0])
GRAVITY = [9.81, 0.0, 0.0]
PARAMS = {'gravity_enabled': True, 'diagnostics_period': 0.0, 'strains': 'paper',   # fast
          'rod_compliance': 'off'}     # the rods inextensible, as the truths here


@pytest.fixture
def core():
    out = Recorder()
    return InverseCore(F, out, PARAMS), out


def forward(core, lengths, wrench=None, frame='base'):
    """Return the tip pose of a command, solved cold on a problem of its own."""
    model = core.inverses['base'].model
    scene = Scene(gravity=GRAVITY, tip_wrench=wrench, tip_frame=frame)
    result = StaticsSolver(StaticsProblem(model, scene)).solve(lengths).require()
    return ShapeSampler(model, 2).poses(result.q)[1]


def target(stamp, g, frame='base_link'):
    return msgs.pose_stamped(F, stamp, frame, g)


def wrench(stamp, values, frame='base_link'):
    return msgs.wrench_stamped(F, stamp, frame, values)


def published_lengths(item):
    topic, msg = item
    assert topic == 'rod_lengths/target'
    return msgs.values_by_name(msg, RODS)


def test_a_target_gives_a_command_that_reaches_it(core):
    core, out = core
    goal = forward(core, MADE, LOAD)
    assert core.on_rod_lengths(msgs.joint_state(F, 1, RODS, position=MADE + 0.002))
    assert core.on_tip_wrench(wrench(2, LOAD))
    assert core.on_target(target(3, goal))
    items = out.take()
    assert [t for t, _ in items] == ['rod_lengths/target', '/diagnostics']
    assert msgs.stamp_ns(items[0][1]) == 3
    lengths = published_lengths(items[0])
    assert np.linalg.norm(forward(core, lengths, LOAD)[:3, 3] - goal[:3, 3]) <= 1e-5
    level, message, values = out.status(items)
    assert level == msgs.OK and message == 'reached' and values['reachable'] == 'True'
    assert values['load'] == 'base' and values['reference'] == 'rod_lengths'
    assert float(values['position_error_mm']) <= 1e-3


def test_the_orientation_is_used_when_the_parameter_says_so(core):
    core, out = core
    goal = forward(core, MADE)
    assert core.set_parameters({'use_orientation': True}) == (True, '')
    assert core.on_target(target(1, goal))
    reached = forward(core, published_lengths(out.take()[0]))
    assert np.linalg.norm(reached[:3, 3] - goal[:3, 3]) <= 1e-5
    assert np.allclose(reached[:3, :3], goal[:3, :3], atol=1e-5)
    position_only = InverseCore(F, Recorder(), PARAMS)      # not vacuous: it turns elsewhere
    assert position_only.on_target(target(1, goal))
    lengths = position_only.inverses['base'].last.lengths
    assert not np.allclose(forward(core, lengths)[:3, :3], goal[:3, :3], atol=1e-3)


def test_a_follower_load_and_a_stale_one(core):
    core, out = core
    goal = forward(core, MADE, LOAD, 'tip')
    assert core.on_tip_wrench(wrench(1, LOAD, 'rdsr_tip'))
    assert core.on_target(target(2, goal))
    lengths = published_lengths(out.take()[0])
    assert np.linalg.norm(forward(core, lengths, LOAD, 'tip')[:3, 3] - goal[:3, 3]) <= 1e-5
    unloaded = forward(core, MADE)
    assert core.on_target(target(2 + 10**9, unloaded))      # 1 s later: the load is stale
    items = out.take()
    lengths = published_lengths(items[0])
    assert np.linalg.norm(forward(core, lengths)[:3, 3] - unloaded[:3, 3]) <= 1e-5
    assert out.status(items)[2]['load'] == 'stale'


def test_an_unreachable_target_publishes_nothing_and_names_the_nearest_point(core):
    core, out = core
    far = np.eye(4)
    far[:3, 3] = [1.0, 0.0, 0.0]
    assert not core.on_target(target(1, far))
    items = out.take()
    assert [t for t, _ in items] == ['/diagnostics']
    level, message, values = out.status(items)
    assert level == msgs.WARN and 'nearest reachable tip' in message
    assert values['reachable'] == 'False' and float(values['distance_mm']) > 500.0
    nearest = np.array([float(v) for v in values['nearest_m'].split()])
    assert np.linalg.norm(nearest - far[:3, 3]) == pytest.approx(
        1e-3 * float(values['distance_mm']), rel=1e-3)


def pose_with(position):
    g = np.eye(4)
    g[:3, 3] = position
    return g


@pytest.mark.parametrize('handler, msg, fragment', [
    ('on_target', target(2, pose_with([0.3, 0.0, 0.0]), 'world'),
     "tip_pose/target rejected: header.frame_id 'world'"),
    ('on_target', target(2, pose_with([0.3, np.nan, 0.0])),
     'tip_pose/target rejected: pose.position: values must be finite'),
    ('on_target', target(2, pose_with([1e300, 0.0, 0.0])),
     "tip_pose/target rejected: pose.position: 1e+300 m from the robot's base, more than 100 "
     'times its length'),
    ('on_rod_lengths', msgs.joint_state(F, 2, RODS + ['rod_7'], position=np.full(7, 0.2)),
     "rod_lengths rejected: name: unknown ['rod_7']"),
    ('on_rod_lengths', msgs.joint_state(F, 2, RODS, position=np.full(6, 5.0)),
     'rod_lengths rejected: rod_lengths[rod_1]: 5.0 m outside the accepted range'),
    ('on_tip_wrench', wrench(2, [500.0, 0, 0, 0, 0, 0]),
     'tip_wrench rejected: wrench.force: [500.0, 0.0, 0.0] N; accepted a magnitude of at most'),
    ('on_tip_wrench', wrench(2, LOAD, 'world'),
     "tip_wrench rejected: header.frame_id 'world' is neither"),
])
def test_bad_input_is_reported_and_changes_no_later_answer(core, handler, msg, fragment):
    core, out = core
    goals = [forward(core, MADE, LOAD), forward(core, MADE + 0.001, LOAD)]
    twin_out = Recorder()
    twin = InverseCore(F, twin_out, PARAMS)
    for c in (core, twin):
        c.on_rod_lengths(msgs.joint_state(F, 1, RODS, position=MADE))
        c.on_tip_wrench(wrench(1, LOAD))
        assert c.on_target(target(2, goals[0]))
    assert not getattr(core, handler)(msg)
    messages = [s.message for t, m in out.take() if t == '/diagnostics' for s in m.status]
    assert any(fragment in m for m in messages), messages
    assert sum(m.count('\n') for m in messages) == 0
    twin_out.take()
    for c in (core, twin):
        assert c.on_target(target(3, goals[1]))
    assert np.array_equal(published_lengths(out.take()[0]),
                          published_lengths(twin_out.take()[0]))


@pytest.mark.parametrize('use_orientation', [False, True])
def test_a_huge_orientation_prints_no_warning(core, use_orientation):
    """Refused with the unit-quaternion rule when used, ignored when not: numpy says nothing."""
    core, out = core
    assert core.set_parameters({'use_orientation': use_orientation})[0]
    goal = forward(core, MADE)
    msg = target(2, goal)
    msg.pose.orientation.x = 1e300
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        assert core.on_target(msg) is not use_orientation
    messages = [s.message for t, m in out.take() if t == '/diagnostics' for s in m.status]
    refused = any('orientation: expected a unit quaternion' in m for m in messages)
    assert refused is use_orientation, messages


def test_parameters_rebuild_and_are_checked(core):
    core, out = core
    ok, reason = core.set_parameters({'strains': 'auto'})
    assert not ok and "strains: 'auto'; accepted: paper, shear, medium, full" in reason
    ok, reason = core.set_parameters({'max_rod_force': -1.0})
    assert not ok and 'max_rod_force' in reason
    assert core.set_parameters({'max_rod_force': 1.0}) == (True, '')
    assert not core.on_target(target(1, forward(core, MADE, LOAD)))     # 1 N cannot hold it
    level, message, values = out.status(out.take())
    assert level == msgs.WARN and 'max force' in values['active_limits']


def test_a_new_core_has_loaded_every_kernel_a_target_needs(core):
    """The first target pays no kernel loads (5-20 ms each), by position and by pose."""
    pytest.importorskip('numba', reason='numba not installed: nothing compiled to load')
    core, _ = core
    goal = forward(core, MADE, LOAD)
    pose = (f'msgs.pose_stamped(F, 3, "base_link", np.array({goal.tolist()}))')
    build = ('from rdsr_model.cores.inverse_core import InverseCore\n'
             f'core = InverseCore(F, lambda topic, msg: None, {PARAMS})')
    drive = (f'core.on_rod_lengths(msgs.joint_state(F, 1, {RODS}, '
             f'position=np.array({(MADE + 0.002).tolist()})))\n'
             f'core.on_tip_wrench(msgs.wrench_stamped(F, 2, "base_link", {LOAD.tolist()}))\n'
             f'core.on_target({pose})\n'
             "core.set_parameters({'use_orientation': True})\n"
             f'core.on_target({pose})\n'
             'assert core.published == 2, (core.unreachable, core.failed)')
    assert kernels_loaded_by(build, drive) == []
