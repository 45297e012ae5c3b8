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

"""Bag I/O: fully-qualified names, offered QoS, chunk CRCs, atomic writes, passed-through types."""

import struct
import zlib

import numpy as np
import pytest
from rosbags.interfaces import QosReliability
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from rdsr_model.cores import messages as msgs
from rdsr_model.cores.parameters import MODEL_PARAMETERS, load_ros_parameters
from rdsr_model.offline.bag_checks import _chunks, mcap_records_without_crc
from rdsr_model.offline.bag_io import BagError, BagReader, bag_writer
from rdsr_model.offline.replay import replay
from support import CONFIG

MODEL = load_ros_parameters(CONFIG / 'params.yaml', 'model_node', MODEL_PARAMETERS)
ROD_NAMES = [f'rod_{i}' for i in range(1, 7)]


def command(factory, stamp):
    return msgs.joint_state(factory, stamp, ROD_NAMES, position=np.array([0.16] * 3 + [0.33] * 3))


def read_all(path):
    with BagReader(path) as reader:
        return [(m.topic, m.timestamp, reader.deserialize(m)) for m in reader.messages()]


def test_written_names_are_fully_qualified_with_the_table_qos_and_chunk_crcs(tmp_path):
    with bag_writer(tmp_path / 'bag') as bag:
        f = msgs.MessageFactory.for_typestore(bag.typestore)
        bag.write('rod_lengths', 1, command(f, 1))
        bag.write('daq/voltages', 2, msgs.float_array(f, np.ones(3)))
        bag.write('my/other', 3, f.new('std_msgs/msg/String', data='x'))
    with Reader(tmp_path / 'bag') as reader:
        connections = {c.topic: c for c in reader.connections}
    assert set(connections) == {'/rod_lengths', '/daq/voltages', '/my/other'}
    qos = {t: c.ext.offered_qos_profiles for t, c in connections.items()}
    assert qos['/rod_lengths'][0].reliability == QosReliability.RELIABLE
    assert qos['/daq/voltages'][0].reliability == QosReliability.BEST_EFFORT
    assert qos['/my/other'] == []          # not in the table: no profile is made up
    mcap = next((tmp_path / 'bag').glob('*.mcap'))
    data = mcap.read_bytes()
    assert mcap_records_without_crc(mcap) == 0
    for crc_at, _, records in _chunks(data):
        assert struct.unpack_from('<I', data, crc_at)[0] == zlib.crc32(records)


def test_relative_and_qualified_names_are_one_topic(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    f = msgs.MessageFactory.for_typestore(store)
    with Writer(tmp_path / 'mixed', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for k, name in enumerate(('rod_lengths', '/rod_lengths')):
            connection = writer.add_connection(name, 'sensor_msgs/msg/JointState', typestore=store)
            writer.write(connection, 10 + k, store.serialize_cdr(command(f, 10 + k),
                                                                 'sensor_msgs/msg/JointState'))
    with BagReader(tmp_path / 'mixed') as reader:
        assert reader.topics == {'/rod_lengths': 'sensor_msgs/msg/JointState'}
        assert [m.topic for m in reader.messages()] == ['/rod_lengths'] * 2
    report = replay(tmp_path / 'mixed', tmp_path / 'out', model_parameters=MODEL)
    assert report.commands == report.solved == 2


def test_one_name_with_two_types_is_an_error(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(tmp_path / 'clash', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection('rod_lengths', 'sensor_msgs/msg/JointState', typestore=store)
        writer.add_connection('/rod_lengths', 'std_msgs/msg/String', typestore=store)
    with pytest.raises(BagError, match='/rod_lengths is stored with two types'):
        BagReader(tmp_path / 'clash')


def test_a_failed_write_leaves_nothing_and_an_existing_bag_is_kept(tmp_path):
    target = tmp_path / 'bag'
    with pytest.raises(RuntimeError, match='boom'):
        with bag_writer(target) as bag:
            factory = msgs.MessageFactory.for_typestore(bag.typestore)
            bag.write('rod_lengths', 1, command(factory, 1))
            raise RuntimeError('boom')
    assert not target.exists() and not list(tmp_path.iterdir())
    with bag_writer(target) as bag:
        bag.write('rod_lengths', 1, command(msgs.MessageFactory.for_typestore(bag.typestore), 1))
    with pytest.raises(BagError, match='exists; refusing to overwrite'):
        with bag_writer(target):
            pass
    with BagReader(target) as reader:
        assert reader.message_count == 1


def test_unknown_message_types_pass_through_with_their_definition(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg('float64 a\nstring b', 'my_pkg/msg/Thing'))
    factory = msgs.MessageFactory.for_typestore(store)
    recorded = tmp_path / 'custom'
    with Writer(recorded, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        rods = writer.add_connection('rod_lengths', 'sensor_msgs/msg/JointState', typestore=store)
        thing = writer.add_connection('thing', 'my_pkg/msg/Thing', typestore=store)
        command = msgs.joint_state(factory, 5, [f'rod_{i}' for i in range(1, 7)],
                                   position=np.array([0.16] * 3 + [0.33] * 3))
        writer.write(rods, 5, store.serialize_cdr(command, command.__msgtype__))
        value = store.types['my_pkg/msg/Thing'](a=1.5, b='x')
        writer.write(thing, 6, store.serialize_cdr(value, 'my_pkg/msg/Thing'))
    report = replay(recorded, tmp_path / 'out', model_parameters=MODEL)
    assert report.solved == 1
    copied = [m for t, _, m in read_all(tmp_path / 'out') if t == '/thing']
    assert len(copied) == 1 and copied[0].a == 1.5 and copied[0].b == 'x'


def test_messages_outside_chunks_count_as_unchecked(tmp_path):
    """An unchunked MCAP (rosbag2's fastwrite preset) has nothing a CRC covers."""
    from rdsr_model.offline.bag_checks import MAGIC, MESSAGE, DATA_END

    def record(opcode, body):
        return bytes([opcode]) + struct.pack('<Q', len(body)) + body
    message = struct.pack('<HIQQ', 1, 0, 5, 5) + b'payload'
    loose = tmp_path / 'loose.mcap'
    loose.write_bytes(MAGIC + record(MESSAGE, message) * 3 + record(DATA_END, bytes(4)) + MAGIC)
    assert mcap_records_without_crc(loose) == 3
