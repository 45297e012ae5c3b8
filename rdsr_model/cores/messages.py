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
Message conversion, by field name, for rclpy messages and rosbags message classes.

A ``MessageFactory`` builds messages by type name ('sensor_msgs/msg/JointState')
for one backend and always gives every field: fields the caller leaves out get
their defaults. Readers only use field access, so they take either backend's
messages.

Every builder returns new message objects, none shared with an earlier message: a
``publish`` callback may keep what it is given (the offline replay writes it to a bag later,
recorders keep it), so a message reused after publish would change under its keeper. The
builders are cheap instead: rclpy Poses, Points, Headers and the per-command messages are
built by writing their slots (see ``MessageFactory._plain``), rosbags ones by calling their
classes with every field.
"""

from __future__ import annotations

import array
import importlib
import math
import time
from typing import Any, Callable

import numpy as np

from ..maths.rotations import matrix_to_quaternion, quaternion_to_matrix

OK, WARN, ERROR, STALE = 0, 1, 2, 3


class MessageFactory:
    """Builds messages of one backend by type name."""

    def __init__(
        self,
        lookup: Callable[[str], type],
        defaults: Callable[[str, dict], dict],
        sequence: Callable[[np.ndarray], Any],
        byte: Callable[[int], Any],
    ):
        self._lookup = lookup
        self._defaults = defaults
        self._sequence = sequence
        self._byte = byte
        self._classes: dict[str, type] = {}
        self._available: dict[str, bool] = {}
        # rclpy messages construct every field by default, so filling them in place is the
        # cheap way to build many small ones; rosbags dataclasses need every field up front.
        self._fill_in_place = False
        self._raw_slots: dict[type, bool] = {}
        self._slots: dict[str, tuple] = {}

    @classmethod
    def for_rclpy(cls) -> 'MessageFactory':
        """Message classes of the installed ROS 2 Python packages."""

        def lookup(name: str) -> type:
            package, _, message = name.split('/')
            return getattr(importlib.import_module(f'{package}.msg'), message)

        factory = cls(
            lookup,
            lambda name, given: {},
            lambda a: np.asarray(a, dtype=float).tolist(),
            lambda v: bytes([v]),
        )
        factory._fill_in_place = True
        return factory

    @classmethod
    def for_typestore(cls, typestore) -> 'MessageFactory':
        """Message classes of a rosbags typestore (e.g. Stores.ROS2_JAZZY)."""

        def defaults(name: str, given: dict) -> dict:
            return {
                field: _default(typestore, detail)
                for field, detail in typestore.fielddefs[name][1]
                if field not in given
            }

        return cls(
            lambda name: typestore.types[name],
            defaults,
            lambda a: np.asarray(a, dtype=np.float64),
            int,
        )

    def message_class(self, msgtype: str) -> type:
        """Return the class of a message type, e.g. 'sensor_msgs/msg/JointState'."""
        if msgtype not in self._classes:
            self._classes[msgtype] = self._lookup(msgtype)
        return self._classes[msgtype]

    def available(self, msgtype: str) -> bool:
        """Return whether this backend has the message type (tf2_msgs, say, is optional)."""
        if msgtype not in self._available:
            try:
                self.message_class(msgtype)
                self._available[msgtype] = True
            except (ImportError, KeyError, AttributeError):
                self._available[msgtype] = False
        return self._available[msgtype]

    def new(self, msgtype: str, /, **fields) -> Any:
        """Build a message of type ``msgtype`` with every field set (defaults for the rest)."""
        values = self._defaults(msgtype, fields)
        values.update(fields)
        return self.message_class(msgtype)(**values)

    def points(self, xyz: np.ndarray) -> list:
        """Build geometry_msgs/Point messages from rows x, y, z."""
        rows = np.asarray(xyz, dtype=float).tolist()
        point = self.message_class('geometry_msgs/msg/Point')
        if not self._fill_in_place:
            return [point(x=x, y=y, z=z) for x, y, z in rows]
        if self._plain(point):
            return [_raw_point(point, x, y, z) for x, y, z in rows]
        out = []
        for x, y, z in rows:
            p = point()
            p.x, p.y, p.z = x, y, z
            out.append(p)
        return out

    def poses(self, xyz: np.ndarray, quaternions: np.ndarray) -> list:
        """Build geometry_msgs/Pose messages from positions and quaternions (x, y, z, w)."""
        rows = zip(np.asarray(xyz, dtype=float).tolist(),
                   np.asarray(quaternions, dtype=float).tolist())
        pose = self.message_class('geometry_msgs/msg/Pose')
        point = self.message_class('geometry_msgs/msg/Point')
        quaternion = self.message_class('geometry_msgs/msg/Quaternion')
        if not self._fill_in_place:
            return [pose(position=point(x=x, y=y, z=z),
                         orientation=quaternion(x=qx, y=qy, z=qz, w=qw))
                    for (x, y, z), (qx, qy, qz, qw) in rows]
        if self._plain(pose) and self._plain(point) and self._plain(quaternion):
            new, out = object.__new__, []
            for (x, y, z), (qx, qy, qz, qw) in rows:
                o = new(quaternion)
                o._check_fields, o._x, o._y, o._z, o._w = False, qx, qy, qz, qw
                m = new(pose)
                m._check_fields, m._position, m._orientation = (
                    False, _raw_point(point, x, y, z), o)
                out.append(m)
            return out
        out = []
        for (x, y, z), (qx, qy, qz, qw) in rows:
            m = pose()
            position, orientation = m.position, m.orientation
            position.x, position.y, position.z = x, y, z
            orientation.x, orientation.y, orientation.z, orientation.w = qx, qy, qz, qw
            out.append(m)
        return out

    def slotted(self, msgtype: str) -> bool:
        """Tell whether ``by_slots`` builds messages of ``msgtype`` (rclpy's slot layout)."""
        return self._slot_names(msgtype)[0] is not None

    def by_slots(self, msgtype: str, /, **fields) -> Any:
        """
        Build an rclpy message by writing its slots (see ``_plain``); None if it cannot be.

        Every field must be given, as the type the message keeps it in (array.array('d') for
        a float64[], a message for a message field).
        """
        cls, slots = self._slot_names(msgtype)
        if cls is None:
            return None
        m = object.__new__(cls)
        m._check_fields = False
        for name, value in fields.items():
            setattr(m, slots[name], value)
        return m

    def _slot_names(self, msgtype: str) -> tuple[type | None, dict[str, str]]:
        """Return the class of ``msgtype`` and its slot by field, (None, {}) if not slotted."""
        if msgtype not in self._slots:
            cls = self.message_class(msgtype)
            if self._fill_in_place and self._plain(cls):
                self._slots[msgtype] = cls, {f: '_' + f for f in cls._fields_and_field_types}
            else:
                self._slots[msgtype] = None, {}
        return self._slots[msgtype]

    def _plain(self, cls: type) -> bool:
        """
        Tell whether an rclpy class keeps each field f in a slot '_f' (rosidl_generator_py's).

        Then its messages can be built by writing the slots, which skips the constructor and
        the setters' checks (the values written are of the field types already); a class laid
        out otherwise is built through its public fields.
        """
        if cls not in self._raw_slots:
            fields = getattr(cls, '_fields_and_field_types', None)
            slots = set(getattr(cls, '__slots__', ()))
            self._raw_slots[cls] = (
                fields is not None and {'_check_fields'} | {'_' + f for f in fields} == slots
                and getattr(cls(), '_check_fields', True) is False)
        return self._raw_slots[cls]

    def floats(self, values) -> Any:
        """Convert values to this backend's float64[] field type."""
        return self._sequence(values)

    def byte(self, value: int) -> Any:
        """Convert an int to this backend's byte field type (diagnostic levels)."""
        return self._byte(value)


def _raw_point(cls: type, x: float, y: float, z: float) -> Any:
    """Return an rclpy Point (or Vector3) built by writing its slots (see ``_plain``)."""
    p = object.__new__(cls)
    p._check_fields, p._x, p._y, p._z = False, x, y, z
    return p


def _default(typestore, detail):
    from rosbags.typesys.base import Nodetype

    kind, spec = detail
    if kind == Nodetype.BASE:
        base = spec[0]
        if base == 'string':
            return ''
        if base == 'bool':
            return False
        return 0.0 if base.startswith('float') else 0
    if kind == Nodetype.NAME:
        return typestore.types[spec](
            **{f: _default(typestore, d) for f, d in typestore.fielddefs[spec][1]}
        )
    inner, size = spec
    if inner[0] == Nodetype.BASE and inner[1][0] not in ('string', 'bool'):
        dtype = {'float32': np.float32, 'float64': np.float64}.get(
            inner[1][0], np.uint8 if inner[1][0] in ('byte', 'uint8', 'char') else np.int64
        )
        return np.zeros(size if kind == Nodetype.ARRAY else 0, dtype=dtype)
    if kind == Nodetype.ARRAY:
        return [_default(typestore, inner) for _ in range(size)]
    return []


# -- stamps -------------------------------------------------------------------


# builtin_interfaces/Time: sec is an int32, nanosec a uint32 (normalised: below 1e9).
SEC_RANGE = (-(2**31), 2**31 - 1)
NANOSEC_RANGE = (0, 2**32 - 1)
STAMP_RANGE = (SEC_RANGE[0] * 1_000_000_000, SEC_RANGE[1] * 1_000_000_000 + 999_999_999)


def stamp_ns(msg) -> int:
    """
    Header stamp of a stamped message in ns; ValueError for a stamp Time cannot hold.

    A nanosec of 1e9 or more carries into the seconds; the sum must still fit.
    """
    stamp = msg.header.stamp
    for field, value, (low, high), kind in (
        ('sec', stamp.sec, SEC_RANGE, 'int32'),
        ('nanosec', stamp.nanosec, NANOSEC_RANGE, 'uint32'),
    ):
        if (
            isinstance(value, (bool, np.bool_))
            or not isinstance(value, (int, np.integer))
            or not low <= value <= high
        ):
            shown = repr(value) if not isinstance(value, float) or np.isfinite(value) else (
                'not a finite number')
            raise ValueError(f'header.stamp.{field}: {shown}; accepted: an integer in '
                             f'[{low}, {high}] ({kind})')
    return check_stamp(int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec), 'header.stamp')


def check_stamp(stamp: int, field: str = 'stamp') -> int:
    """Return the stamp (ns) if builtin_interfaces/Time can hold it; ValueError names the field."""
    if isinstance(stamp, (bool, np.bool_)) or not isinstance(stamp, (int, np.integer)):
        raise ValueError(f'{field}: expected an integer count of ns, got a {type(stamp).__name__}')
    stamp = int(stamp)
    low, high = STAMP_RANGE
    if not low <= stamp <= high:
        sec, nanosec = divmod(stamp, 1_000_000_000)
        raise ValueError(
            f'{field}: {sec} s + {nanosec} ns does not fit builtin_interfaces/Time; '
            f'accepted sec range [{SEC_RANGE[0]}, {SEC_RANGE[1]}]'
        )
    return stamp


def number(value: float, spec: str = '.3e') -> str:
    """Format a number for a diagnostic: 'none' for inf and nan, never the words themselves."""
    return format(value, spec) if np.isfinite(value) else 'none'


def due(stamp: int, last: int | None, period: float) -> bool:
    """
    Tell whether ``period`` (s, by message stamps) has passed since the stamp ``last``.

    A stamp that goes back in time (a new recording) always counts as due.
    """
    return last is None or not 0 <= stamp - last < period * 1e9


def header(factory: MessageFactory, stamp: int, frame_id: str):
    """Return a std_msgs/Header; ValueError if the stamp (ns) does not fit a Time."""
    sec, nanosec = divmod(check_stamp(stamp), 1_000_000_000)
    time = factory.by_slots('builtin_interfaces/msg/Time', sec=sec, nanosec=nanosec)
    if time is not None:
        head = factory.by_slots('std_msgs/msg/Header', stamp=time, frame_id=frame_id)
        if head is not None:
            return head
    return factory.new(
        'std_msgs/msg/Header',
        stamp=factory.new('builtin_interfaces/msg/Time', sec=sec, nanosec=nanosec),
        frame_id=frame_id,
    )


# -- readers ------------------------------------------------------------------


def read_joint_positions(msg) -> tuple[list[str], np.ndarray]:
    """Names and positions of a JointState; raises ValueError naming the field."""
    names = [str(n) for n in msg.name]
    positions = np.asarray(msg.position, dtype=float)
    if positions.size != len(names):
        raise ValueError(f'position: {positions.size} values for {len(names)} names')
    return names, positions


def values_by_name(msg, names: list[str], field: str = 'position',
                   partial: bool = False) -> np.ndarray:
    """
    Return a JointState's ``field`` values in the order of ``names``; ValueError names the field.

    Every name once, none unknown, every value finite. ``partial``: names may be missing (NaN
    then), but not all of them.
    """
    given = [str(n) for n in msg.name]
    values = np.array(getattr(msg, field), dtype=float).reshape(-1)
    if values.size != len(given):
        raise ValueError(f'{field}: {values.size} values for {len(given)} names')
    listed = values.tolist()
    if given == names and given and len(set(given)) == len(given):     # the usual command
        for n, value in zip(names, listed):
            if not math.isfinite(value):
                raise ValueError(f'{field}[{n}]: not a finite number')
        return values
    by_name = dict(zip(given, listed))
    if len(by_name) != len(given):
        raise ValueError(f'name: duplicate names in {given}')
    if given != names or not given:
        unknown = sorted(set(given) - set(names))
        missing = [n for n in names if n not in by_name]
        if unknown or (missing and not partial) or not given:
            raise ValueError(f'name: unknown {unknown}, missing {missing}; expected {names}')
    for n in names:
        if n in by_name and not math.isfinite(by_name[n]):
            raise ValueError(f'{field}[{n}]: not a finite number')
    return np.array([by_name.get(n, np.nan) for n in names])


def stamp_or_now(msg) -> int:
    """Return a message's stamp (ns), or the wall clock's when it has none that fits."""
    try:
        return stamp_ns(msg)
    except (AttributeError, TypeError, ValueError):
        return time.time_ns()


def read_wrench(msg) -> tuple[str, np.ndarray]:
    """Frame id and (fx, fy, fz, mx, my, mz) of a WrenchStamped."""
    f, t = msg.wrench.force, msg.wrench.torque
    return str(msg.header.frame_id), np.array([f.x, f.y, f.z, t.x, t.y, t.z], dtype=float)


def read_floats(msg) -> np.ndarray:
    """Return the data of a Float64MultiArray."""
    return np.asarray(msg.data, dtype=float)


def read_pose(msg) -> np.ndarray:
    """SE(3) matrix of a geometry_msgs/Pose."""
    g = np.eye(4)
    o = msg.orientation
    g[:3, :3] = quaternion_to_matrix(np.array([o.x, o.y, o.z, o.w]))
    g[:3, 3] = [msg.position.x, msg.position.y, msg.position.z]
    return g


# -- builders -----------------------------------------------------------------


def joint_state(factory: MessageFactory, stamp: int, names: list[str], position=(), effort=()):
    """Return a sensor_msgs/JointState with positions (m) or efforts (N) by name."""
    if factory.slotted('sensor_msgs/msg/JointState'):
        return factory.by_slots(
            'sensor_msgs/msg/JointState', header=header(factory, stamp, ''), name=list(names),
            position=array.array('d', factory.floats(position)), velocity=array.array('d'),
            effort=array.array('d', factory.floats(effort)))
    return factory.new(
        'sensor_msgs/msg/JointState',
        header=header(factory, stamp, ''),
        name=list(names),
        position=factory.floats(position),
        velocity=factory.floats(()),
        effort=factory.floats(effort),
    )


def pose(factory: MessageFactory, g: np.ndarray, quaternion: np.ndarray | None = None):
    """Return the geometry_msgs/Pose of a 4x4 matrix (a known quaternion saves the work)."""
    quaternion = matrix_to_quaternion(g[:3, :3]) if quaternion is None else quaternion
    return factory.poses(g[None, :3, 3], np.asarray(quaternion)[None])[0]


def pose_array(factory: MessageFactory, stamp: int, frame_id: str, poses: np.ndarray):
    """Return a geometry_msgs/PoseArray of (N, 4, 4) poses."""
    fields = dict(header=header(factory, stamp, frame_id),
                  poses=factory.poses(poses[:, :3, 3], matrix_to_quaternion(poses[:, :3, :3])))
    return (factory.by_slots('geometry_msgs/msg/PoseArray', **fields)
            or factory.new('geometry_msgs/msg/PoseArray', **fields))


def transforms(factory: MessageFactory, stamp: int, parent: str, children: list[str],
               poses: np.ndarray):
    """Return a tf2_msgs/TFMessage: each child frame's (N, 4, 4) pose in ``parent``."""
    quaternions = matrix_to_quaternion(poses[:, :3, :3])
    out = []
    for child, g, (qx, qy, qz, qw) in zip(children, poses, quaternions.tolist()):
        x, y, z = g[:3, 3].tolist()
        transform = factory.new(
            'geometry_msgs/msg/Transform',
            translation=factory.new('geometry_msgs/msg/Vector3', x=x, y=y, z=z),
            rotation=factory.new('geometry_msgs/msg/Quaternion', x=qx, y=qy, z=qz, w=qw))
        out.append(factory.new('geometry_msgs/msg/TransformStamped',
                               header=header(factory, stamp, parent), child_frame_id=child,
                               transform=transform))
    return factory.new('tf2_msgs/msg/TFMessage', transforms=out)


def pose_stamped(factory: MessageFactory, stamp: int, frame_id: str, g: np.ndarray):
    """Return a geometry_msgs/PoseStamped of a 4x4 pose."""
    fields = dict(header=header(factory, stamp, frame_id), pose=pose(factory, g))
    return (factory.by_slots('geometry_msgs/msg/PoseStamped', **fields)
            or factory.new('geometry_msgs/msg/PoseStamped', **fields))


def pose_with_covariance_stamped(factory: MessageFactory, stamp: int, frame_id: str,
                                 g: np.ndarray, covariance: np.ndarray):
    """
    Return a geometry_msgs/PoseWithCovarianceStamped of a 4x4 pose and its 6x6 covariance.

    The covariance's order is the message's: x, y, z, then rotations about the fixed X, Y, Z
    axes (m, rad), row-major.
    """
    flat = np.asarray(covariance, dtype=float).reshape(36)
    return factory.new(
        'geometry_msgs/msg/PoseWithCovarianceStamped',
        header=header(factory, stamp, frame_id),
        pose=factory.new('geometry_msgs/msg/PoseWithCovariance', pose=pose(factory, g),
                         covariance=factory.floats(flat)),
    )


def wrench_stamped(factory: MessageFactory, stamp: int, frame_id: str, wrench) -> Any:
    """Return a geometry_msgs/WrenchStamped of fx, fy, fz, mx, my, mz (N, N m)."""
    f = [float(v) for v in wrench]
    vec = 'geometry_msgs/msg/Vector3'
    return factory.new(
        'geometry_msgs/msg/WrenchStamped',
        header=header(factory, stamp, frame_id),
        wrench=factory.new(
            'geometry_msgs/msg/Wrench',
            force=factory.new(vec, x=f[0], y=f[1], z=f[2]),
            torque=factory.new(vec, x=f[3], y=f[4], z=f[5]),
        ),
    )


def float_array(factory: MessageFactory, data) -> Any:
    """Return a std_msgs/Float64MultiArray of the values (no layout)."""
    return factory.new('std_msgs/msg/Float64MultiArray', data=factory.floats(data))


def matrix_array(factory: MessageFactory, matrix: np.ndarray, labels=('row', 'column')) -> Any:
    """Return a std_msgs/Float64MultiArray of a matrix, row-major, its layout's dims labelled."""
    rows, columns = matrix.shape
    dims = [factory.new('std_msgs/msg/MultiArrayDimension', label=labels[0], size=rows,
                        stride=rows * columns),
            factory.new('std_msgs/msg/MultiArrayDimension', label=labels[1], size=columns,
                        stride=columns)]
    layout = factory.new('std_msgs/msg/MultiArrayLayout', dim=dims, data_offset=0)
    return factory.new('std_msgs/msg/Float64MultiArray', layout=layout,
                       data=factory.floats(np.asarray(matrix, dtype=float).reshape(-1)))


def point(factory: MessageFactory, p) -> Any:
    """Return a geometry_msgs/Point at x, y, z (m)."""
    return factory.new('geometry_msgs/msg/Point', x=float(p[0]), y=float(p[1]), z=float(p[2]))


def color(factory: MessageFactory, rgba) -> Any:
    """Return a std_msgs/ColorRGBA."""
    r, g, b, a = (float(v) for v in rgba)
    return factory.new('std_msgs/msg/ColorRGBA', r=r, g=g, b=b, a=a)


def diagnostic_array(factory: MessageFactory, stamp: int, statuses: list[dict]):
    """statuses: dicts with level, name, message, hardware_id and values (a str -> str mapping)."""
    out = []
    for status in statuses:
        values = [
            factory.new('diagnostic_msgs/msg/KeyValue', key=str(k), value=str(v))
            for k, v in status['values'].items()
        ]
        out.append(
            factory.new(
                'diagnostic_msgs/msg/DiagnosticStatus',
                level=factory.byte(status['level']),
                name=status['name'],
                message=status['message'],
                hardware_id=status['hardware_id'],
                values=values,
            )
        )
    return factory.new(
        'diagnostic_msgs/msg/DiagnosticArray', header=header(factory, stamp, ''), status=out
    )


def diagnostic_level(status) -> int:
    """Level of a DiagnosticStatus as an int, whichever backend."""
    level = status.level
    return level[0] if isinstance(level, (bytes, bytearray)) else int(level)
