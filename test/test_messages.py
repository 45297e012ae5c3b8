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

"""Message conversion works with rosbags classes (Jazzy and Humble) and with rclpy classes."""

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from rdsr_model.cores import messages as msgs


def factories():
    out = [
        pytest.param(msgs.MessageFactory.for_typestore(get_typestore(store)), id=store.name)
        for store in (Stores.ROS2_JAZZY, Stores.ROS2_HUMBLE)
    ]
    try:
        out.append(pytest.param(msgs.MessageFactory.for_rclpy(), id='rclpy'))
        msgs.MessageFactory.for_rclpy().new('std_msgs/msg/Header')
    except ImportError:
        out.pop()
    return out


@pytest.mark.parametrize('factory', factories())
def test_round_trips(factory):
    js = msgs.joint_state(factory, 1_500_000_123, ['a', 'b'], position=np.array([1.0, 2.0]))
    assert msgs.stamp_ns(js) == 1_500_000_123
    names, positions = msgs.read_joint_positions(js)
    assert names == ['a', 'b'] and np.array_equal(positions, [1.0, 2.0])
    frame, wrench = msgs.read_wrench(
        msgs.wrench_stamped(factory, 5, 'base_link', [1, 2, 3, 4, 5, 6])
    )
    assert frame == 'base_link' and np.array_equal(wrench, [1, 2, 3, 4, 5, 6])
    g = np.eye(4)
    g[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    g[:3, 3] = [0.1, 0.2, 0.3]
    assert np.allclose(msgs.read_pose(msgs.pose_stamped(factory, 1, 'base_link', g).pose), g)
    poses = msgs.pose_array(factory, 1, 'base_link', np.stack([g, np.eye(4)]))
    assert len(poses.poses) == 2 and np.allclose(msgs.read_pose(poses.poses[0]), g)
    assert np.array_equal(msgs.read_floats(msgs.float_array(factory, [1.0, 2.5])), [1.0, 2.5])
    diag = msgs.diagnostic_array(
        factory,
        7,
        [dict(level=msgs.ERROR, name='n', message='m', hardware_id='h', values={'k': 1.5})],
    )
    status = diag.status[0]
    assert msgs.diagnostic_level(status) == msgs.ERROR and status.values[0].value == '1.5'
    marker = factory.new(
        'visualization_msgs/msg/Marker', type=4, points=[msgs.point(factory, (1, 2, 3))]
    )
    assert marker.type == 4 and marker.points[0].z == 3.0


def test_mismatched_joint_state_is_rejected():
    factory = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
    js = msgs.joint_state(factory, 0, ['a', 'b'], position=np.array([1.0]))
    with pytest.raises(ValueError, match='position: 1 values for 2 names'):
        msgs.read_joint_positions(js)


@pytest.mark.parametrize('factory', factories())
def test_stamps_are_normalised_or_rejected(factory):
    def stamped(sec, nanosec):
        msg = msgs.joint_state(factory, 0, [])
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        return msg

    assert msgs.stamp_ns(stamped(1, 1_500_000_000)) == 2_500_000_000
    last = (2**31 - 1) * 10**9 + 999_999_999
    assert msgs.stamp_ns(stamped(2**31 - 1, 999_999_999)) == last
    assert msgs.stamp_ns(stamped(-(2**31), 0)) == -(2**31) * 10**9
    head = msgs.header(factory, last, 'f')
    assert (head.stamp.sec, head.stamp.nanosec) == (2**31 - 1, 999_999_999)
    with pytest.raises(ValueError, match=r'header.stamp: 2147483651 s \+ 294967295 ns does not '
                                         r'fit builtin_interfaces/Time'):
        msgs.stamp_ns(stamped(2**31 - 1, 2**32 - 1))
    with pytest.raises(ValueError, match='does not fit'):
        msgs.header(factory, last + 1, 'f')


def test_stamp_fields_outside_their_types_are_rejected():
    factory = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
    msg = msgs.joint_state(factory, 0, [])
    for sec, nanosec, fragment in (
        (2**31, 0, r'header.stamp.sec: 2147483648; accepted: an integer in '
                   r'\[-2147483648, 2147483647\] \(int32\)'),
        (0, 2**32, r'header.stamp.nanosec: 4294967296; .*\(uint32\)'),
        (0, -1, r'header.stamp.nanosec: -1'),
        (1.5, 0, r'header.stamp.sec: 1.5'),
        (True, 0, r'header.stamp.sec: True'),
        (0, float('nan'), r'header.stamp.nanosec: not a finite number; accepted'),
    ):
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        with pytest.raises(ValueError, match=fragment):
            msgs.stamp_ns(msg)
    with pytest.raises(ValueError, match='stamp: expected an integer count of ns, got a float'):
        msgs.check_stamp(1e9)


def test_numbers_for_diagnostics_never_read_inf_or_nan():
    assert msgs.number(1.5) == '1.500e+00'
    assert msgs.number(float('inf')) == msgs.number(float('nan')) == 'none'


def rclpy_class(msgtype: str):
    """Return rclpy.serialization, an rclpy factory and its class of msgtype; skip without."""
    serialization = pytest.importorskip('rclpy.serialization', reason='rclpy not installed')
    factory = msgs.MessageFactory.for_rclpy()
    try:
        return serialization, factory, factory.message_class(msgtype)
    except ImportError:
        pytest.skip(f'{msgtype.split("/")[0]} not importable')


def test_rclpy_poses_built_by_slots_equal_those_built_by_fields():
    serialization, factory, pose_class = rclpy_class('geometry_msgs/msg/PoseArray')
    rng = np.random.default_rng(4)
    xyz, quaternions = rng.normal(size=(7, 3)), rng.normal(size=(7, 4))
    fast = factory.poses(xyz, quaternions)
    by_fields = msgs.MessageFactory.for_rclpy()
    by_fields._raw_slots = _AlwaysFalse()     # the public-field path, as for other layouts
    slow = by_fields.poses(xyz, quaternions)
    assert factory._plain(factory.message_class('geometry_msgs/msg/Pose'))
    assert fast == slow and [type(p) for p in fast] == [type(p) for p in slow]
    assert fast[3].orientation.w == quaternions[3, 3] and fast[6].position.y == xyz[6, 1]
    assert factory.points(xyz) == by_fields.points(xyz)
    # The C conversion rclpy publishes with reads them as it reads the others.
    header = msgs.header(factory, 5, 'base_link')
    assert (_round_trip(serialization, pose_class(header=header, poses=fast))
            == _round_trip(serialization, pose_class(header=header, poses=slow)))


def _round_trip(serialization, message):
    """
    Return the message as rclpy's C conversion serialises and reads it back.

    Not the bytes themselves: CDR's alignment padding may be left uninitialised.
    """
    return serialization.deserialize_message(serialization.serialize_message(message),
                                             type(message))


def test_rclpy_messages_built_by_slots_equal_those_built_by_fields():
    """Headers, JointStates, PoseArrays and PoseStampeds: equal, and serialised the same."""
    serialization = pytest.importorskip('rclpy.serialization', reason='rclpy not installed')
    factory = msgs.MessageFactory.for_rclpy()
    try:
        factory.message_class('sensor_msgs/msg/JointState')
    except ImportError:
        pytest.skip('sensor_msgs not importable')
    by_fields = msgs.MessageFactory.for_rclpy()
    by_fields._raw_slots = _AlwaysFalse()
    rng = np.random.default_rng(8)
    poses = np.tile(np.eye(4), (5, 1, 1))
    poses[:, :3, 3] = rng.normal(size=(5, 3))
    stamp = 7 * 10**9 + 123
    for build in (lambda f: msgs.header(f, stamp, 'base_link'),
                  lambda f: msgs.joint_state(f, stamp, ['a', 'b'], position=[0.1, -2.0]),
                  lambda f: msgs.joint_state(f, stamp, ['a'], effort=np.array([3.5])),
                  lambda f: msgs.pose_array(f, stamp, 'base_link', poses),
                  lambda f: msgs.pose_stamped(f, stamp, 'tip', poses[2])):
        fast, slow = build(factory), build(by_fields)
        assert type(fast) is type(slow) and fast == slow
        assert _round_trip(serialization, fast) == _round_trip(serialization, slow) == slow
    assert factory.slotted('sensor_msgs/msg/JointState')
    assert not by_fields.slotted('sensor_msgs/msg/JointState')
    state = msgs.joint_state(factory, stamp, ['a', 'b'], position=[0.1, -2.0])
    assert list(state.position) == [0.1, -2.0] and list(state.effort) == []
    assert state.header.stamp.sec == 7 and state.header.stamp.nanosec == 123


class _AlwaysFalse(dict):
    def __contains__(self, key):
        return True

    def __getitem__(self, key):
        return False


@pytest.mark.parametrize('factory', factories())
def test_a_pose_with_covariance_round_trips(factory):
    g = np.eye(4)
    g[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]
    g[:3, 3] = [0.1, -0.2, 0.3]
    covariance = np.arange(36.0).reshape(6, 6) * 1e-6
    msg = msgs.pose_with_covariance_stamped(factory, 3 * 10**9 + 4, 'base_link', g, covariance)
    assert msgs.stamp_ns(msg) == 3 * 10**9 + 4 and msg.header.frame_id == 'base_link'
    assert np.allclose(msgs.read_pose(msg.pose.pose), g)
    assert np.array_equal(np.array(msg.pose.covariance).reshape(6, 6), covariance)


def test_a_pose_with_covariance_is_the_same_message_from_rosbags_and_rclpy():
    """Serialised by rosbags, read by rclpy: the message rclpy's classes build."""
    serialization, rclpy_factory, cls = rclpy_class('geometry_msgs/msg/PoseWithCovarianceStamped')
    typestore = get_typestore(Stores.ROS2_JAZZY)
    rng = np.random.default_rng(2)
    g = np.eye(4)
    g[:3, 3] = rng.normal(size=3)
    covariance = rng.normal(size=(6, 6))
    build = (lambda f: msgs.pose_with_covariance_stamped(f, 5 * 10**9 + 6, 'tip', g,
                                                         covariance))
    raw = typestore.serialize_cdr(build(msgs.MessageFactory.for_typestore(typestore)),
                                  'geometry_msgs/msg/PoseWithCovarianceStamped')
    assert serialization.deserialize_message(bytes(raw), cls) == build(rclpy_factory)
