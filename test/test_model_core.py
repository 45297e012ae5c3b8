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

"""The model node core with rosbags message classes (no ROS needed)."""

import dataclasses

import numpy as np
import pytest
from support import (bending_walk, kernels_loaded_by, message_numbers, NON_FINITE_WORD,
                     Recorder)
from rosbags.typesys import Stores, get_typestore

from rdsr_model.cores import messages as msgs
from rdsr_model.cores import model_core
from rdsr_model.cores.model_core import ModelCore
from rdsr_model.cores.parameters import MODEL_PARAMETERS
from rdsr_model.gvs import checks
from rdsr_model.gvs.checks import stable_on as checks_stable_on
from rdsr_model.gvs.configurations import arc_rod_lengths
from rdsr_model.gvs.sampling import ShapeSampler
from rdsr_model.gvs.solver import OUT_OF_TIME
from rdsr_model.maths.rotations import quaternion_to_matrix
from rdsr_model.maths.units import GRAM_FORCE

F = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
RODS = [f'rod_{i}' for i in range(1, 7)]
S = [0.150, 0.160, 0.180, 0.310, 0.310, 0.340]
UNREACHABLE = [0.32, 0.09, 0.09, 0.66, 0.17, 0.17]  # no branch from rest reaches it


@pytest.fixture
def core():
    out = Recorder()
    # No time budget (the tests of it set one): a loaded machine must not fail a good solve.
    every = {'marker_period': 0.0, 'diagnostics_period': 0.0, 'solve_time_budget': 0.0}
    return ModelCore(F, out, dict(every, gravity_enabled=True)), out


def command(stamp, lengths=S, names=RODS):
    return msgs.joint_state(F, stamp, names, position=np.array(lengths, dtype=float))


def test_outputs_per_command(core):
    core, out = core
    assert core.on_rod_lengths(command(10**9))
    assert out.topics() == [
        'backbone',
        'tip_pose',
        '/tf',
        'rod_forces',
        'backbone_markers',
        'pss_lengths/predicted',
        '/diagnostics',
    ]
    for topic in ('backbone', 'tip_pose', 'rod_forces', 'pss_lengths/predicted', '/diagnostics'):
        assert msgs.stamp_ns(out.last(topic)) == 10**9
    assert all(msgs.stamp_ns(m) == 10**9 for m in out.last('backbone_markers').markers)
    result = core.last_good
    poses, tip = ShapeSampler(core.estimator.model, 34).poses(result.q)
    assert np.allclose(msgs.read_pose(out.last('tip_pose').pose), tip)
    assert np.allclose(msgs.read_pose(out.last('backbone').poses[10]), poses[10], atol=1e-12)
    assert np.allclose(out.last('rod_forces').effort, result.rod_forces)
    assert list(out.last('pss_lengths/predicted').name) == [f'S{i}' for i in range(1, 19)]
    assert out.status()[0] == msgs.OK


def transforms(msg):
    """Return {child frame: (parent frame, 4x4 pose)} of a TFMessage."""
    out = {}
    for t in msg.transforms:
        g = np.eye(4)
        r, p = t.transform.rotation, t.transform.translation
        g[:3, :3] = quaternion_to_matrix(np.array([r.x, r.y, r.z, r.w]))
        g[:3, 3] = p.x, p.y, p.z
        out[t.child_frame_id] = (t.header.frame_id, g)
    return out


def test_the_tip_and_the_module_ends_are_broadcast_on_tf(core):
    core, out = core
    assert core.on_rod_lengths(command(10**9))
    frames = transforms(out.last('/tf'))
    assert sorted(frames) == ['rdsr_module_1', 'rdsr_module_2', 'rdsr_tip']
    assert {parent for parent, _ in frames.values()} == {'base_link'}
    assert msgs.stamp_ns(out.last('/tf').transforms[0]) == 10**9
    model, q = core.estimator.model, core.last_good.q
    assert np.allclose(frames['rdsr_tip'][1], msgs.read_pose(out.last('tip_pose').pose))
    assert np.allclose(frames['rdsr_module_2'][1], frames['rdsr_tip'][1])
    # Module 1's end: the backbone pose at its arc length, from a sampler of the model's own.
    end = ShapeSampler(model, np.array([0.0, model.links[0].length])).poses(q)[0][1]
    assert np.allclose(frames['rdsr_module_1'][1], end, atol=1e-12)
    assert not np.allclose(end, frames['rdsr_tip'][1], atol=1e-3)


def test_tf_is_left_out_when_switched_off_or_when_tf2_msgs_is_missing():
    out = Recorder()
    core = ModelCore(F, out, {'publish_tf': False, 'tf_prefix': 'arm_'})
    assert core.on_rod_lengths(command(1))
    assert '/tf' not in out.topics() and 'tip_pose' in out.topics()
    typestore = get_typestore(Stores.ROS2_JAZZY)
    types = {k: v for k, v in typestore.types.items() if not k.startswith('tf2_msgs/')}

    class NoTf:       # a typestore as rclpy without tf2_msgs installed
        fielddefs = typestore.fielddefs

    NoTf.types = types
    out = Recorder()
    core = ModelCore(msgs.MessageFactory.for_typestore(NoTf), out, {'tf_prefix': 'arm_'})
    assert core.on_rod_lengths(command(1))
    assert '/tf' not in out.topics() and out.status()[0] == msgs.OK
    assert core.set_parameters({'tf_prefix': 'arm2_'}) == (True, '')


def test_a_z_up_base_frame_turns_every_output_and_takes_gravity_along_minus_z():
    """REP 103: the robot hanging along -z of base_link; the same physics, turned."""
    turn = [0.0, np.sqrt(0.5), 0.0, np.sqrt(0.5)]       # +x of the robot to -z
    plain, z_up = Recorder(), Recorder()
    ModelCore(F, plain, {'gravity': [9.81, 0.0, 0.0]}).on_rod_lengths(command(1))
    ModelCore(F, z_up, {'gravity': [0.0, 0.0, -9.81], 'base_orientation': turn}).on_rod_lengths(
        command(1))
    rotation = quaternion_to_matrix(np.array(turn))
    tip_plain = msgs.read_pose(plain.last('tip_pose').pose)
    tip_z_up = msgs.read_pose(z_up.last('tip_pose').pose)
    assert np.allclose(tip_z_up[:3, 3], rotation @ tip_plain[:3, 3], atol=1e-9)
    assert np.allclose(tip_z_up[:3, :3], rotation @ tip_plain[:3, :3], atol=1e-9)
    assert tip_z_up[2, 3] < -0.2        # it hangs down
    assert np.allclose(z_up.last('rod_forces').effort, plain.last('rod_forces').effort,
                       atol=1e-7)
    assert np.allclose(z_up.last('pss_lengths/predicted').position,
                       plain.last('pss_lengths/predicted').position, atol=1e-12)


def test_a_base_orientation_that_is_no_unit_quaternion_is_refused():
    with pytest.raises(ValueError, match=r'base_orientation: .* has norm 2; accepted: a unit '
                                         r'quaternion'):
        ModelCore(F, Recorder(), {'base_orientation': [0.0, 0.0, 0.0, 2.0]})


def test_names_are_matched_by_name(core):
    core, out = core
    core.on_rod_lengths(command(1, S[::-1], RODS[::-1]))
    reversed_forces = np.array(out.last('rod_forces').effort)
    core.last_good = None
    core.on_rod_lengths(command(2))
    assert np.allclose(out.last('rod_forces').effort, reversed_forces, atol=1e-9)


@pytest.mark.parametrize(
    'lengths, names, fragment',
    [
        (S[:5], RODS[:5], "missing ['rod_6']"),
        (S, RODS[:5] + ['rod_7'], "unknown ['rod_7']"),
        (S[:2] + [float('inf')] + S[3:], RODS, 'position[rod_3]'),
        ([-0.1] + S[1:], RODS, 'rod_lengths[rod_1]'),
        (S[:4] + [4.0] + S[5:], RODS, 'accepted range'),
        ([5e-324] + S[1:], RODS, 'rod_lengths[rod_1]: 5e-324 m outside the accepted range [0.08,'),
        (S[:3] + [0.01] + S[4:], RODS, 'rod_lengths[rod_4]'),
        (S, RODS[:5] + ['rod_1'], 'duplicate'),
    ],
)
def test_bad_commands_keep_the_last_estimate(core, lengths, names, fragment):
    core, out = core
    assert core.on_rod_lengths(command(1))
    good = core.last_good
    out.items.clear()
    assert not core.on_rod_lengths(command(2, lengths, names))
    assert out.topics() == ['/diagnostics']
    level, message, values = out.status()
    assert level == msgs.ERROR and fragment in message
    assert core.last_good is good and values['last_error'] == message
    assert core.on_rod_lengths(command(3))


def test_solver_failure_publishes_no_shape(core):
    core, out = core
    assert core.set_parameters({'max_iterations': 1, 'warm_start': False}) == (True, '')
    out.items.clear()
    assert not core.on_rod_lengths(command(1, UNREACHABLE))
    assert out.topics() == ['/diagnostics']
    assert 'solver failed' in out.status()[1]


def test_a_snap_through_is_answered_and_flagged():
    """
    A command step across a fold of the last answer's branch is answered, with a warning.

    ``auto`` without gravity, 200 gf along the base axis, a bending walk whose 56th command
    crosses a fold (test_load_path checks where the robot lands).
    """
    out = Recorder()
    core = ModelCore(F, out, {'diagnostics_period': 0.0, 'solve_time_budget': 0.0,
                              'gravity_enabled': False})
    start = arc_rod_lengths(core.estimator.model, [(0.160, np.deg2rad(25.0), 0.4),
                                                   (0.160, np.deg2rad(15.0), -0.3)])
    assert core.on_tip_wrench(msgs.wrench_stamped(F, 10**9, 'base_link',
                                                  [200 * GRAM_FORCE, 0, 0, 0, 0, 0]))
    for k, lengths in enumerate(bending_walk(start, 56)):
        assert core.on_rod_lengths(command(10**9 + 2_000_000 * k, lengths))
        level, message, _ = out.status()
        assert ('snap-through' in message) == (k == 55), (k, message)
    assert level == msgs.WARN and 'followed past 0.734 of this command step' in message


def test_loads_frames_and_staleness(core):
    core, out = core
    base = msgs.wrench_stamped(F, 10**9, 'base_link', [2.0, 0, 0, 0, 0, 0])
    assert core.on_tip_wrench(base)
    core.on_rod_lengths(command(10**9 + 10**8))
    loaded = msgs.read_pose(out.last('tip_pose').pose)
    assert out.status()[2]['load'] == 'base'
    core.on_rod_lengths(command(3 * 10**9))  # 2 s later: the load is stale
    level, _, values = out.status()
    assert level == msgs.WARN and values['load'] == 'stale'
    stale = msgs.read_pose(out.last('tip_pose').pose)
    assert np.linalg.norm(stale[:3, 3] - loaded[:3, 3]) > 1e-4
    assert core.on_tip_wrench(msgs.wrench_stamped(F, 3 * 10**9, 'rdsr_tip', [0, 0, -1.0, 0, 0, 0]))
    core.on_rod_lengths(command(3 * 10**9))
    assert out.status()[2]['load'] == 'tip'
    assert not core.on_tip_wrench(msgs.wrench_stamped(F, 3 * 10**9, 'world', [1, 0, 0, 0, 0, 0]))
    level, message, _ = out.status()
    assert level == msgs.WARN and "'world'" in message
    assert not core.on_tip_wrench(
        msgs.wrench_stamped(F, 3 * 10**9, 'base_link', [np.nan, 0, 0, 0, 0, 0])
    )
    assert core.load[1] == 'tip'  # the last good load stays


def test_tip_load_matches_a_direct_solve(core):
    from rdsr_model.gvs.scene import Scene
    from rdsr_model.gvs.solver import StaticsSolver
    from rdsr_model.gvs.statics import StaticsProblem

    core, out = core
    core.on_tip_wrench(msgs.wrench_stamped(F, 0, 'base_link', [1.0, 0.5, -0.5, 0, 0, 0]))
    core.on_rod_lengths(command(0))
    model = core.estimator.model
    assert core.last_good.problem.rod_compliance        # the rods' stretch matters here
    scene = Scene(gravity=[9.81, 0, 0], tip_wrench=[1.0, 0.5, -0.5, 0, 0, 0],
                  rod_compliance=True)
    direct = StaticsSolver(StaticsProblem(model, scene)).solve(S).require()
    assert np.allclose(core.last_good.x, direct.x, atol=1e-9)


def test_parameters_are_validated_and_rebuild_the_model(core):
    core, out = core
    ok, reason = core.set_parameters({'bending_order': 9})
    assert not ok and 'bending_order: 9 outside the accepted range [0, 8]' in reason
    ok, reason = core.set_parameters({'zanna_order': 3})
    assert not ok and 'steps of 2' in reason
    ok, reason = core.set_parameters({'robot_description': '/nonexistent.yaml'})
    assert not ok and 'cannot read' in reason
    ok, reason = core.set_parameters({'no_such': 1})
    assert not ok and 'unknown parameter' in reason
    ok, reason = core.set_parameters({'strains': 'fast'})
    assert not ok and ("strains: 'fast'; accepted: auto, paper, shear, medium, full, custom"
                       in reason)
    assert core.set_parameters({'strains': 'paper'}) == (True, '')
    assert core.estimator.model.dof == 18
    assert core.set_parameters({'bending_order': 1, 'torsion_order': 0}) == (True, '')
    assert core.estimator.model.dof == 18       # the orders are the custom preset's
    assert core.set_parameters({'strains': 'custom'}) == (True, '')
    assert core.estimator.model.dof == 2 * (2 * 2 + 1 + 1)
    assert core.on_rod_lengths(command(1))


def test_params_yaml_matches_the_parameter_tables():
    import yaml
    from support import CONFIG

    from rdsr_model.cores.parameters import ESTIMATOR_PARAMETERS, SENSOR_PARAMETERS

    data = yaml.safe_load((CONFIG / 'params.yaml').read_text())
    for node, specs in (('/**/model_node', MODEL_PARAMETERS),
                        ('/**/sensor_node', SENSOR_PARAMETERS),
                        ('/**/estimator_node', ESTIMATOR_PARAMETERS)):
        values = data[node]['ros__parameters']
        assert set(values) == {spec.name for spec in specs}
        for spec in specs:
            spec.check(values[spec.name])


@pytest.mark.parametrize('key', ['/**/model_node', '/model_node', 'model_node', '/**'])
def test_a_node_s_parameters_are_read_from_each_form_of_its_section(tmp_path, key):
    from rdsr_model.cores.parameters import load_ros_parameters
    path = tmp_path / 'params.yaml'
    path.write_text(f"'{key}':\n  ros__parameters:\n    queue_depth: 7\n"
                    "'/**/sensor_node':\n  ros__parameters:\n    queue_depth: 9\n")
    assert load_ros_parameters(path, 'model_node', MODEL_PARAMETERS) == {'queue_depth': 7}


def test_markers_and_ok_statuses_are_rate_limited_by_stamp():
    out = Recorder()
    core = ModelCore(F, out, {'marker_period': 0.033, 'diagnostics_period': 0.1})
    ms = 1_000_000
    start = 10**10
    for k in range(100):                               # 100 commands, 1 ms apart
        assert core.on_rod_lengths(command(start + k * ms, [v + 1e-5 * k for v in S]))
    topics = out.topics()
    assert topics.count('backbone') == topics.count('pss_lengths/predicted') == 100
    assert topics.count('backbone_markers') == 4       # at 0, 33, 66 and 99 ms
    assert topics.count('/diagnostics') == 1            # OK statuses: at most one per 0.1 s
    assert not core.on_rod_lengths(command(start + 100 * ms, S[:5], RODS[:5]))
    assert out.topics()[-1] == '/diagnostics'           # an error goes at once
    assert core.on_rod_lengths(command(0, S))          # stamps back in time: a new recording
    assert out.topics()[-3:] == ['backbone_markers', 'pss_lengths/predicted', '/diagnostics']


ANSWERS = ('backbone', 'tip_pose', 'rod_forces', 'pss_lengths/predicted')


def answer(out):
    """Return the numbers of the last published estimate, topic by topic."""
    return {topic: message_numbers(out.last(topic)) for topic in ANSWERS}


def wrench(stamp, frame, values):
    return msgs.wrench_stamped(F, stamp, frame, values)


@pytest.mark.parametrize('frame', ['base_link', 'rdsr_tip'])
def test_huge_opposite_and_nan_wrenches_leave_no_trace(frame):
    """After any wrenches, a sane load gives bitwise the answer of a fresh core."""
    params = {'gravity_enabled': True, 'warm_start': False, 'diagnostics_period': 0.0,
              'solve_time_budget': 0.0}     # a loaded machine must not cut a solve short
    out = Recorder()
    core = ModelCore(F, out, params)
    sane = [1.96, 0, 0, 0, 0, 0]
    for accepted in ([70.0, -50.0, 30.1, 7.0, -5.0, 3.1], [-99.9, 0, 0, 0, 0, -9.9]):
        assert core.on_tip_wrench(wrench(1, frame, accepted))
        core.on_rod_lengths(command(1))  # builds the loaded solver (the load may be too big)
    for bad, fragment in (
        ([1e20, 0, 0, 0, 0, 0], 'max_tip_force'),
        ([1e308, 0, 0, 0, 0, 1e308], 'max_tip_force'),
        ([-1e308, 0, 0, 0, 0, -1e308], 'max_tip_force'),
        ([0, 0, 0, 0, 0, 10.5], 'wrench.torque: [0.0, 0.0, 10.5] N m; accepted a magnitude'),
        ([np.nan, 0, 0, 0, 0, 0], 'finite'),
    ):
        assert not core.on_tip_wrench(wrench(2, frame, bad))
        level, message, values = out.status()
        assert level == msgs.WARN and fragment in message, message
        assert not NON_FINITE_WORD.search(' '.join(values.values()))
    assert core.on_tip_wrench(wrench(3, frame, sane))
    assert core.on_rod_lengths(command(3))
    fresh_out = Recorder()
    fresh = ModelCore(F, fresh_out, params)
    assert fresh.on_tip_wrench(wrench(3, frame, sane))
    assert fresh.on_rod_lengths(command(3))
    kind = 'base' if frame == 'base_link' else 'tip'
    assert out.status()[2]['load'] == fresh_out.status()[2]['load'] == kind
    assert answer(out) == answer(fresh_out)


def test_stamps_that_time_cannot_hold_are_rejected(core):
    core, out = core
    assert core.set_parameters({'warm_start': False}) == (True, '')  # answers depend on input only
    assert core.on_rod_lengths(command(10**9))
    before = answer(out)
    msg = command(0)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 2**31 - 1, 2**32 - 1
    out.items.clear()
    assert not core.on_rod_lengths(msg)
    assert out.topics() == ['/diagnostics']
    level, message, _ = out.status()
    assert level == msgs.ERROR and 'header.stamp' in message
    assert 'does not fit builtin_interfaces/Time' in message
    load = wrench(0, 'base_link', [1.0, 0, 0, 0, 0, 0])
    load.header.stamp.nanosec = 2**32
    assert not core.on_tip_wrench(load) and core.load is None
    assert 'header.stamp.nanosec' in out.status()[1]
    assert core.on_rod_lengths(command(10**9))
    assert answer(out) == before
    late = command(0)
    late.header.stamp.sec, late.header.stamp.nanosec = 1, 1_500_000_000  # normalised: 2.5 s
    assert core.on_rod_lengths(late)
    assert msgs.stamp_ns(out.last('tip_pose')) == 2_500_000_000
    assert out.last('tip_pose').header.stamp.nanosec == 500_000_000


def test_a_failing_solve_gives_up_within_its_time_budget(core):
    core, out = core
    slow = [0.08, 0.32, 0.32, 0.165, 0.66, 0.66]  # [0.5, 2, 2, 0.5, 2, 2] x rest: ~80 iterations
    assert core.set_parameters({'solve_time_budget': 0.0}) == (True, '')
    for stamp in (1, 2):        # the second as the budgeted one will be: no first call's costs
        assert not core.on_rod_lengths(command(stamp, slow))
    unlimited = core.estimator.selector
    steps = int(out.status()[2]['iterations'])
    budget = round(float(out.status()[2]['solve_time_ms']) / 4e3, 6)
    assert core.set_parameters({'solve_time_budget': budget}) == (True, '')
    assert core.estimator.selector is not unlimited
    assert not core.on_rod_lengths(command(3, slow))
    level, message, values = out.status()
    assert level == msgs.ERROR and f'time budget of {1e3 * budget:g} ms' in message
    assert int(values['iterations']) < steps
    assert core.set_parameters({'solve_time_budget': 0.0}) == (True, '')
    assert core.on_rod_lengths(command(4))          # a good command after it is answered


def test_frames_and_gravity_are_bounded(core):
    core, out = core
    for changes, fragment in (
        ({'gravity': [1e308, 0.0, 0.0]}, 'gravity: [1e+308, 0.0, 0.0]; accepted: a Euclidean'),
        ({'gravity': [60.0, 60.0, 60.0]}, 'at most 100.0'),
        ({'base_frame': ''}, 'base_frame: must not be empty'),
        ({'tip_frame': ''}, 'tip_frame: must not be empty'),
        ({'tip_frame': 'base_link'}, "tip_frame: 'base_link' is also the base_frame"),
        ({'base_frame': 'x', 'tip_frame': 'x'}, 'the two must differ'),
    ):
        ok, reason = core.set_parameters(changes)
        assert not ok and fragment in reason, reason
    assert core.params['base_frame'] == 'base_link' and core.params['tip_frame'] == 'rdsr_tip'
    assert core.set_parameters({'gravity': [0.0, 9.81, 0.0]}) == (True, '')
    with pytest.raises(ValueError, match='the two must differ'):
        ModelCore(F, Recorder(), {'tip_frame': 'base_link'})


def test_diagnostic_values_never_read_inf_or_nan(core):
    core, out = core
    assert core.set_parameters({'max_iterations': 1, 'warm_start': False}) == (True, '')
    inputs = [
        command(1, UNREACHABLE),
        command(2, S[:2] + [np.nan] + S[3:]),
        command(3, S[:2] + [-np.inf] + S[3:]),
        command(4, [0.08, 0.32, 0.32, 0.165, 0.66, 0.66]),
    ]
    for msg in inputs:
        assert not core.on_rod_lengths(msg)
        _, message, values = out.status()
        assert not NON_FINITE_WORD.search(' '.join([message, *values.values()])), values


def test_the_solvers_jacobian_decides_stability_only_above_the_margin(core, monkeypatch):
    """Warm commands check stability on the solver's last Jacobian, with the stale margin."""
    core, out = core
    calls = []

    def recorded(problem, jacobian, margin):
        calls.append((jacobian, margin))
        return checks_stable_on(problem, jacobian, margin)

    monkeypatch.setattr(checks, 'stable_on', recorded)
    for k in range(3):
        assert core.on_rod_lengths(command(10**9 + k, np.add(S, 1e-3 * k)))
        assert calls[-1][0] is core.last_good.jacobian
    assert [margin for _, margin in calls] == [model_core.STALE_JACOBIAN_MARGIN] * len(calls)
    assert len({id(jacobian) for jacobian, _ in calls}) == len(calls), 'one verdict per J'
    assert out.status()[2]['stable'] == 'True'


def test_the_stiffness_eigenvalue_is_computed_only_for_published_diagnostics(core, monkeypatch):
    """The stability verdict is a factorisation; the eigenvalue, when a status carries it."""
    core, out = core
    assert core.set_parameters({'diagnostics_period': 1.0}) == (True, '')
    computed = []
    smallest = checks.smallest_eigenvalue
    monkeypatch.setattr(checks, 'smallest_eigenvalue',
                        lambda *args: computed.append(args) or smallest(*args))
    out.items.clear()
    for k in range(5):          # 10 ms apart: the first OK status is published, then none
        assert core.on_rod_lengths(command(10**9 + k * 10**7, np.add(S, 1e-3 * k)))
    assert out.topics().count('/diagnostics') == 1 and len(computed) == 1
    assert out.status()[2]['stable'] == 'True'
    assert float(out.status()[2]['min_stiffness_eigenvalue']) > 0.0


def test_the_warm_up_loads_every_kernel_a_command_needs():
    """A new core has loaded every compiled kernel its commands call, a failed solve's too."""
    pytest.importorskip('numba', reason='numba not installed: nothing compiled to load')
    build = ('from rdsr_model.cores.model_core import ModelCore\n'
             "core = ModelCore(F, lambda topic, msg: None, {'gravity_enabled': True})")
    drive = (f'for k, lengths in enumerate(({S}, {UNREACHABLE}, np.add({S}, 1e-3))):\n'
             '    core.on_rod_lengths(msgs.joint_state(F, (k + 1) * 10**7, '
             f'{RODS}, position=np.array(lengths, dtype=float)))\n'
             'assert core.solved == 2 and core.failed == 1, (core.solved, core.failed)')
    assert kernels_loaded_by(build, drive) == []


def test_after_a_solve_out_of_time_the_next_command_starts_cold(core):
    """Out of time from the last answer, the next command starts cold; other failures do not."""
    core, out = core
    selector = core.estimator.selector
    solve, starts, fail = selector.solve, [], {}

    def solved(lengths, frame, wrench, previous):
        starts.append(previous)
        selection = solve(lengths, frame, wrench, previous)
        if 'reason' not in fail:
            return selection
        failed = dataclasses.replace(selection.result, converged=False, x=None,
                                     reason=fail.pop('reason'))
        return dataclasses.replace(selection, result=failed)

    selector.solve = solved
    assert core.on_rod_lengths(command(1))
    stamps = iter(range(2, 100))
    for reason, cold in ((f'{OUT_OF_TIME} of 20 ms', True),
                         ('no convergence in 40 iterations', False)):
        before = core.last_good
        fail['reason'] = reason
        assert not core.on_rod_lengths(command(next(stamps), np.add(S, 1e-3)))
        assert starts[-1] is before
        assert core.on_rod_lengths(command(next(stamps), np.add(S, 2e-3)))
        assert starts[-1] is (None if cold else before), reason
        after = core.last_good
        assert core.on_rod_lengths(command(next(stamps), np.add(S, 3e-3)))
        assert starts[-1] is after
