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

"""Offline replay, simulated sessions, calibration and the report, on rosbag2 files."""

import shutil

import numpy as np
import pytest

from support import CONFIG
from rdsr_model.cores import messages as msgs
from rdsr_model.offline.bag_io import BagError, BagReader, bag_writer
from rdsr_model.cores.model_core import ModelCore
from rdsr_model.cores.parameters import MODEL_PARAMETERS, SENSOR_PARAMETERS, load_ros_parameters
from rdsr_model.cores.topics import resolve
from rdsr_model.offline.replay import replay
from rdsr_model.cores.sensor_core import SensorCore
from rdsr_model.offline.session import SessionOptions, simulate_session

MODEL = load_ros_parameters(CONFIG / 'params.yaml', 'model_node', MODEL_PARAMETERS)
SENSOR = load_ros_parameters(CONFIG / 'params.yaml', 'sensor_node', SENSOR_PARAMETERS)
SMALL = SessionOptions(configurations=1, calibration_steps_mm=(0.0, -2.0, 2.0), seed=3)
INPUTS = ('/rod_lengths', '/daq/voltages', '/tip_wrench')


@pytest.fixture(scope='module')
def session(tmp_path_factory):
    path = tmp_path_factory.mktemp('bags') / 'session'
    return path, simulate_session(path, SMALL)


def read_all(path, distro='jazzy'):
    with BagReader(path, distro) as reader:
        return [(m.topic, m.timestamp, reader.deserialize(m)) for m in reader.messages()]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_round_trip_and_one_output_set_per_command(tmp_path, storage):
    recorded = tmp_path / 'in'
    simulate_session(recorded, SMALL, storage=storage)
    out = tmp_path / 'out'
    report = replay(recorded, out, storage=storage, model_parameters=MODEL,
                    sensor_parameters=SENSOR)
    commands = len(SMALL.calibration_steps_mm) + 4
    assert report.commands == report.solved == commands and not report.rejected
    for topic in ('/backbone', '/tip_pose', '/rod_forces', '/pss_lengths/predicted'):
        assert report.outputs[topic] == commands
    messages = read_all(out)
    inputs = [m for m in messages if m[0] in INPUTS]
    assert len(inputs) == len([m for m in read_all(recorded) if m[0] in INPUTS])
    stamps = [msgs.stamp_ns(m) for t, _, m in messages if t == '/tip_pose']
    assert stamps == [msgs.stamp_ns(m) for t, _, m in messages if t == '/rod_lengths']


def test_replayed_outputs_equal_the_cores_driven_directly(session, tmp_path):
    recorded, _ = session
    out = tmp_path / 'out'
    replay(recorded, out, model_parameters=MODEL, sensor_parameters=SENSOR)
    replayed = [(t, m) for t, _, m in read_all(out) if t not in
                INPUTS + ('/tip/ground_truth', '/session/phase')]
    direct = []
    with BagReader(recorded) as reader:
        factory = msgs.MessageFactory.for_typestore(reader.typestore)

        def publish(topic, msg):
            direct.append((resolve(topic), msg))
            if topic == 'pss_lengths/predicted':
                sensor.on_predicted(msg)
        model = ModelCore(factory, publish, MODEL)
        sensor = SensorCore(factory, publish, SENSOR)
        for message in reader.messages():
            msg = reader.deserialize(message)
            if message.topic == '/rod_lengths':
                model.on_rod_lengths(msg)
            elif message.topic == '/tip_wrench':
                model.on_tip_wrench(msg)
            elif message.topic == '/daq/voltages':
                sensor.on_voltages(msg, message.timestamp)
        sensor.flush()
    assert [t for t, _ in replayed] == [t for t, _ in direct]
    store = reader.typestore
    for (topic, a), (_, b) in zip(replayed, direct):
        if topic != '/diagnostics':     # those carry wall-clock solve times
            assert (store.serialize_cdr(a, a.__msgtype__)
                    == store.serialize_cdr(b, b.__msgtype__)), topic


def test_humble_version_8_bag_reads_back(tmp_path):
    recorded = tmp_path / 'humble'
    simulate_session(recorded, SMALL, distro='humble', storage='sqlite3')
    assert 'version: 8' in (recorded / 'metadata.yaml').read_text()
    out = tmp_path / 'out'
    report = replay(recorded, out, distro='humble', storage='sqlite3',
                    model_parameters=MODEL, sensor_parameters=SENSOR)
    assert report.solved == report.commands > 0
    assert 'version: 8' in (out / 'metadata.yaml').read_text()
    assert any(t == '/backbone' for t, _, _ in read_all(out, 'humble'))
    assert not any('version-8' in note for note in report.notes)
    as_jazzy = replay(recorded, tmp_path / 'jazzy', model_parameters=MODEL,
                      sensor_parameters=SENSOR)
    assert 'version: 9' in (tmp_path / 'jazzy' / 'metadata.yaml').read_text()
    assert ('the input is a version-8 bag, as Humble writes; the output is version 9 (jazzy): '
            '--distro humble writes version 8') in as_jazzy.notes


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_command_topic_without_messages_is_an_error_and_leaves_nothing(tmp_path, storage):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    empty = tmp_path / 'empty'
    plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage]
    with Writer(empty, version=8, storage_plugin=plugin) as writer:
        writer.add_connection('/rod_lengths', 'sensor_msgs/msg/JointState',
                              typestore=get_typestore(Stores.ROS2_HUMBLE))
    with pytest.raises(BagError, match='no command on /rod_lengths to replay'):
        replay(empty, tmp_path / 'out', distro='humble', model_parameters=MODEL)
    assert not (tmp_path / 'out').exists()


def test_truncated_bag_is_a_clear_error_and_leaves_nothing(session, tmp_path):
    recorded, _ = session
    broken = tmp_path / 'broken'
    shutil.copytree(recorded, broken)
    data = next(broken.glob('*.mcap'))
    data.write_bytes(data.read_bytes()[: data.stat().st_size // 3])
    out = tmp_path / 'out'
    with pytest.raises(BagError, match='broken'):
        replay(broken, out, model_parameters=MODEL, sensor_parameters=SENSOR)
    assert not out.exists() and not list(tmp_path.glob('.out*'))


def test_corrupt_and_missing_bags(tmp_path):
    junk = tmp_path / 'junk'
    junk.mkdir()
    (junk / 'metadata.yaml').write_text('not: a bag')
    with pytest.raises(BagError, match='cannot open'):
        replay(junk, tmp_path / 'out')
    with pytest.raises(BagError, match='no such bag'):
        replay(tmp_path / 'nothing', tmp_path / 'out')
    (tmp_path / 'folder').mkdir()
    with pytest.raises(BagError, match=r'folder: not a rosbag2 folder \(it has no metadata.yaml'):
        replay(tmp_path / 'folder', tmp_path / 'out')
    assert not (tmp_path / 'out').exists()


def test_missing_topics_and_unknown_types(tmp_path):
    no_commands = tmp_path / 'no_commands'
    with bag_writer(no_commands) as bag:
        f = msgs.MessageFactory.for_typestore(bag.typestore)
        bag.write('tip_wrench', 1, msgs.wrench_stamped(f, 1, 'base_link', [0] * 6))
    with pytest.raises(BagError, match='no /rod_lengths topic'):
        replay(no_commands, tmp_path / 'out')
    wrong = tmp_path / 'wrong'
    with bag_writer(wrong) as bag:
        f = msgs.MessageFactory.for_typestore(bag.typestore)
        bag.write('rod_lengths', 1, f.new('std_msgs/msg/String', data='0.16'))
    with pytest.raises(BagError, match='has type std_msgs/msg/String, expected'):
        replay(wrong, tmp_path / 'out')
    assert not (tmp_path / 'out').exists()


def test_remapped_topics_and_bad_messages_are_counted(tmp_path):
    recorded = tmp_path / 'remapped'
    with bag_writer(recorded) as bag:
        f = msgs.MessageFactory.for_typestore(bag.typestore)
        names = [f'rod_{i}' for i in range(1, 7)]
        good = msgs.joint_state(f, 10, names, position=np.array([0.16] * 3 + [0.33] * 3))
        bad = msgs.joint_state(f, 20, names[:5], position=np.array([0.16] * 5))
        bag.write('/robot/rods', 10, good)
        bag.write('/robot/rods', 20, bad)
    report = replay(recorded, tmp_path / 'out', remap={'/robot/rods': 'rod_lengths'},
                    model_parameters=MODEL)
    assert report.commands == 2 and report.solved == 1
    assert report.rejected == {'rod_lengths': 1} and 'missing' in report.reasons[0]
    assert ('no /session/phase in the bag: the report counts every command, the calibration '
            'phase included') in report.notes
