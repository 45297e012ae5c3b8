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
Replay of bags as ``ros2 bag record`` writes them, built with rosbags directly.

Fully-qualified names, topics in the order the recorder subscribes them (sorted, with
/parameter_events and /rosout), each with the QoS its publisher offered.
"""

import subprocess
import sys

import numpy as np
import pytest
import yaml
from rosbags.interfaces import QosReliability
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from support import CONFIG
from rdsr_model.cores import messages as msgs
from rdsr_model.offline.bag_io import BagError, BagReader, rosbag2_qos
from rdsr_model.cores.parameters import MODEL_PARAMETERS, SENSOR_PARAMETERS, load_ros_parameters
from rdsr_model.offline.replay import replay
from rdsr_model.offline.report import collect
from rdsr_model.offline.session import SessionOptions, simulate_session
from rdsr_model.cores.topics import RELIABLE, SENSOR_DATA, QosProfile

MODEL = load_ros_parameters(CONFIG / 'params.yaml', 'model_node', MODEL_PARAMETERS)
SENSOR = load_ros_parameters(CONFIG / 'params.yaml', 'sensor_node', SENSOR_PARAMETERS)
SMALL = SessionOptions(configurations=1, calibration_steps_mm=(0.0, 2.0), seed=7)
DISTROS = {'jazzy': (Stores.ROS2_JAZZY, 9), 'humble': (Stores.ROS2_HUMBLE, 8)}
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
OFFERED = {'/daq/voltages': SENSOR_DATA,
           '/rosout': QosProfile('reliable', 1000, durability='transient_local')}
OUTPUTS = ('/backbone', '/tip_pose', '/rod_forces', '/pss_lengths/predicted',
           '/pss_lengths/measured', '/pss_lengths/error')


@pytest.fixture(scope='module')
def session(tmp_path_factory):
    path = tmp_path_factory.mktemp('session') / 'simulated'
    simulate_session(path, SMALL)
    with BagReader(path) as reader:
        content = [(m.topic, m.msgtype, m.timestamp, reader.deserialize(m))
                   for m in reader.messages()]
    return content


def record(path, content, distro='jazzy', storage='mcap', rename=None, extra=True):
    """Write ``content`` with rosbags alone, as the recorder would (names sorted, QoS offered)."""
    store = get_typestore(DISTROS[distro][0])
    rename = rename or {}
    rows = [(rename.get(t, t), m, ts, msg) for t, m, ts, msg in content]
    if extra:
        log = store.types['rcl_interfaces/msg/Log']
        stamp = store.types['builtin_interfaces/msg/Time'](sec=1, nanosec=0)
        rows.append(('/rosout', 'rcl_interfaces/msg/Log', rows[0][2], log(
            stamp=stamp, level=20, name='actuation', msg='started', file='a.py',
            function='main', line=1)))
        rows.append(('/parameter_events', 'rcl_interfaces/msg/ParameterEvent', rows[0][2],
                     store.types['rcl_interfaces/msg/ParameterEvent'](
                         stamp=stamp, node='/actuation', new_parameters=[],
                         changed_parameters=[], deleted_parameters=[])))
    with Writer(path, version=DISTROS[distro][1], storage_plugin=STORAGES[storage]) as writer:
        connections = {}
        for topic in sorted({row[0] for row in rows}):
            msgtype = next(m for t, m, _, _ in rows if t == topic)
            connections[topic] = writer.add_connection(
                topic, msgtype, typestore=store,
                offered_qos_profiles=[rosbag2_qos(OFFERED.get(topic, RELIABLE))])
        for topic, msgtype, timestamp, msg in sorted(rows, key=lambda row: row[2]):
            writer.write(connections[topic], timestamp, store.serialize_cdr(_ours(msg, store),
                                                                            msgtype))


def _ours(msg, store):
    """Rebuild a message of the session's typestore with ``store``'s classes, field by field."""
    if not hasattr(msg, '__msgtype__'):
        return msg
    cls = store.types[msg.__msgtype__]
    fields = {}
    for name in cls.__dataclass_fields__:
        value = getattr(msg, name)
        if isinstance(value, list):
            value = [_ours(v, store) for v in value]
        fields[name] = value if isinstance(value, (list, np.ndarray)) else _ours(value, store)
    return cls(**fields)


def outputs_of(path, distro='jazzy'):
    """Our outputs in a bag, serialized, by topic, in order (diagnostics carry wall times)."""
    out = {}
    with BagReader(path, distro) as reader:
        for message in reader.messages():
            if message.topic in OUTPUTS:
                out.setdefault(message.topic, []).append(bytes(message.rawdata))
    return out


@pytest.mark.parametrize('distro,storage', [('jazzy', 'mcap')] + [
    pytest.param(*case, marks=pytest.mark.slow)
    for case in (('jazzy', 'sqlite3'), ('humble', 'mcap'), ('humble', 'sqlite3'))])
def test_recorded_bag_replays_in_full(session, tmp_path, distro, storage):
    recorded = tmp_path / 'recorded'
    record(recorded, session, distro, storage)
    relative = tmp_path / 'relative'
    record(relative, session, distro, storage,
           rename={t: t.lstrip('/') for t, _, _, _ in session}, extra=False)
    kwargs = dict(distro=distro, storage=storage, model_parameters=MODEL,
                  sensor_parameters=SENSOR)
    report = replay(recorded, tmp_path / 'out', **kwargs)
    commands = len(SMALL.calibration_steps_mm) + len(SMALL.loads_gf)
    assert report.commands == report.solved == commands and not report.rejected
    unchecked = ['MCAP record(s) of the input carry no CRC' in note for note in report.notes]
    assert unchecked == ([True] if storage == 'mcap' else []) and report.dropped == {}
    assert report.outputs['/pss_lengths/error'] > 0
    replay(relative, tmp_path / 'out_relative', **kwargs)
    assert outputs_of(tmp_path / 'out', distro) == outputs_of(tmp_path / 'out_relative', distro)
    # The loads were applied: without them the 300 gf tips are far from the loaded truth.
    unloaded = tmp_path / 'unloaded'
    record(unloaded, [row for row in session if row[0] != '/tip_wrench'], distro, storage)
    replay(unloaded, tmp_path / 'out_unloaded', **kwargs)
    loaded, bare = collect(tmp_path / 'out', distro), collect(tmp_path / 'out_unloaded', distro)
    heavy = [s for s, grams in loaded['loads'].items() if grams == 300]
    assert heavy
    for stamp in heavy:
        truth = loaded['truths'][stamp]
        assert np.linalg.norm(loaded['tips'][stamp] - truth) < 0.01
        assert np.linalg.norm(bare['tips'][stamp] - truth) > 0.01


def test_output_bag_offers_the_live_qos(session, tmp_path):
    for distro in ('jazzy', 'humble'):
        recorded = tmp_path / f'recorded_{distro}'
        record(recorded, session, distro)
        out = tmp_path / f'out_{distro}'
        replay(recorded, out, distro=distro, model_parameters=MODEL, sensor_parameters=SENSOR)
        metadata = yaml.safe_load((out / 'metadata.yaml').read_text())
        names = [t['topic_metadata']['name']
                 for t in metadata['rosbag2_bagfile_information']['topics_with_message_count']]
        assert all(name.startswith('/') for name in names), names
        with Reader(out) as reader:
            qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        assert qos['/backbone'][0].reliability == QosReliability.RELIABLE
        assert qos['/backbone'][0].depth == RELIABLE.depth
        assert qos['/daq/voltages'][0].reliability == QosReliability.BEST_EFFORT  # as recorded
        assert qos['/rosout'][0].depth == 1000
        assert set(qos) >= set(OUTPUTS) | {'/diagnostics', '/rod_lengths', '/tip_wrench'}


def test_remap_in_either_form_and_names_under_another_namespace(session, tmp_path):
    robot = {t: '/robot' + t for t in ('/rod_lengths', '/tip_wrench', '/daq/voltages')}
    recorded = tmp_path / 'namespaced'
    record(recorded, session, rename=robot)
    with pytest.raises(BagError, match=r'no /rod_lengths topic.*--remap /robot/rod_lengths:='):
        replay(recorded, tmp_path / 'x', model_parameters=MODEL, sensor_parameters=SENSOR)
    # Only the commands remapped: the loads and the DAQ would be lost, so it is refused.
    with pytest.raises(BagError, match=r'no /tip_wrench topic.*/robot/tip_wrench'):
        replay(recorded, tmp_path / 'x', remap={'/robot/rod_lengths': 'rod_lengths'},
               model_parameters=MODEL, sensor_parameters=SENSOR)
    assert not (tmp_path / 'x').exists()
    results = []
    for form in ({old: new.removeprefix('/robot/') for new, old in robot.items()},
                 {old.lstrip('/'): new for new, old in robot.items()}):
        out = tmp_path / f'out_{len(results)}'
        report = replay(recorded, out, remap=form, model_parameters=MODEL,
                        sensor_parameters=SENSOR)
        assert report.solved == report.commands and report.outputs['/pss_lengths/error'] > 0
        results.append(outputs_of(out))
    plain = tmp_path / 'plain'
    record(plain, session)
    replay(plain, tmp_path / 'out_plain', model_parameters=MODEL, sensor_parameters=SENSOR)
    assert results[0] == results[1] == outputs_of(tmp_path / 'out_plain')


def test_a_topic_that_is_not_the_input_can_be_ignored(session, tmp_path):
    without_loads = [row for row in session if row[0] != '/tip_wrench']
    wrench = next(row for row in session if row[0] == '/tip_wrench')
    recorded = tmp_path / 'ft'
    record(recorded, without_loads + [('/ft_sensor/wrench',) + wrench[1:]])
    with pytest.raises(BagError, match='--ignore /ft_sensor/wrench'):
        replay(recorded, tmp_path / 'x', model_parameters=MODEL, sensor_parameters=SENSOR)
    report = replay(recorded, tmp_path / 'out', ignore=['/ft_sensor/wrench'],
                    model_parameters=MODEL, sensor_parameters=SENSOR)
    assert report.notes[0] == 'no /tip_wrench in the bag: replayed without tip loads'

    assert report.solved == report.commands
    with pytest.raises(BagError, match='--ignore /rod_lengths: that is the rod_lengths input'):
        replay(recorded, tmp_path / 'y', ignore=['rod_lengths'], model_parameters=MODEL)


@pytest.mark.slow
def test_missing_report_topic_is_said_once(session, tmp_path):
    recorded = tmp_path / 'no_truth'
    record(recorded, [row for row in session if row[0] != '/tip/ground_truth'])
    report = replay(recorded, tmp_path / 'out', model_parameters=MODEL, sensor_parameters=SENSOR)
    assert report.notes[0] == 'no /tip/ground_truth in the bag: the report will have no tip errors'

    assert collect(tmp_path / 'out')['missing'] == [
        'no /tip/ground_truth: no tip errors',
        'no /tip_pose/estimated: no sensed-shape tip errors (no tip-load estimates)']
    done = subprocess.run([sys.executable, '-m', 'rdsr_model', 'replay', str(recorded), '--out',
                           str(tmp_path / 'cli'), '--report', str(tmp_path / 'report'),
                           '--quiet'], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count('/tip/ground_truth') == 1
    assert 'no /tip/ground_truth' in (tmp_path / 'report' / 'summary.md').read_text()


def test_wrong_type_on_a_report_topic_is_a_clear_error(session, tmp_path):
    truth = next(row for row in session if row[0] == '/tip/ground_truth')
    wrench = next(row for row in session if row[0] == '/tip_wrench')
    recorded = tmp_path / 'mistyped'
    record(recorded, [row for row in session if row[0] != '/tip/ground_truth']
           + [('/tip/ground_truth',) + wrench[1:2] + truth[2:3] + wrench[3:]])
    with pytest.raises(BagError, match='/tip/ground_truth has type geometry_msgs/msg/Wrench'):
        replay(recorded, tmp_path / 'out', model_parameters=MODEL, sensor_parameters=SENSOR)


def test_replayed_bag_replayed_again_has_one_output_set_per_command(session, tmp_path):
    recorded = tmp_path / 'recorded'
    record(recorded, session)
    first = replay(recorded, tmp_path / 'once', model_parameters=MODEL, sensor_parameters=SENSOR)
    again = replay(tmp_path / 'once', tmp_path / 'twice', model_parameters=MODEL,
                   sensor_parameters=SENSOR)
    assert again.dropped == first.outputs       # every earlier output, /diagnostics included
    assert again.outputs == first.outputs
    assert outputs_of(tmp_path / 'twice') == outputs_of(tmp_path / 'once')
    with BagReader(tmp_path / 'twice') as reader:
        poses = [m for m in reader.messages() if m.topic == '/tip_pose']
        commands = [m for m in reader.messages() if m.topic == '/rod_lengths']
        rosout = [m for m in reader.messages() if m.topic == '/rosout']
    assert len(poses) == len(commands) == first.commands and len(rosout) == 1


def test_diagnostics_of_other_nodes_pass_through(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    factory = msgs.MessageFactory.for_typestore(store)
    recorded = tmp_path / 'others'
    with Writer(recorded, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        rods = writer.add_connection('/rod_lengths', 'sensor_msgs/msg/JointState', typestore=store)
        diag = writer.add_connection('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray',
                                     typestore=store)
        command = msgs.joint_state(factory, 5, [f'rod_{i}' for i in range(1, 7)],
                                   position=np.array([0.16] * 3 + [0.33] * 3))
        writer.write(rods, 5, store.serialize_cdr(command, command.__msgtype__))
        other = msgs.diagnostic_array(factory, 5, [dict(
            level=0, name='actuation: motors', message='OK', hardware_id='motors', values={})])
        writer.write(diag, 6, store.serialize_cdr(other, other.__msgtype__))
    report = replay(recorded, tmp_path / 'out', model_parameters=MODEL)
    assert report.dropped == {}
    with BagReader(tmp_path / 'out') as reader:
        names = [s.name for m in reader.messages() if m.topic == '/diagnostics'
                 for s in reader.deserialize(m).status]
    assert 'actuation: motors' in names and 'rdsr_model: statics' in names


def test_transforms_of_other_nodes_pass_through_and_ours_are_replaced(tmp_path):
    """A recording's /tf holds the robot's other frames too: only our own are replayed anew."""
    store = get_typestore(Stores.ROS2_JAZZY)
    factory = msgs.MessageFactory.for_typestore(store)
    recorded = tmp_path / 'tf'
    at_rest = np.array([np.eye(4)])
    with Writer(recorded, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        rods = writer.add_connection('/rod_lengths', 'sensor_msgs/msg/JointState', typestore=store)
        tf = writer.add_connection('/tf', 'tf2_msgs/msg/TFMessage', typestore=store)
        command = msgs.joint_state(factory, 5, [f'rod_{i}' for i in range(1, 7)],
                                   position=np.array([0.16] * 3 + [0.33] * 3))
        writer.write(rods, 5, store.serialize_cdr(command, command.__msgtype__))
        for child in ('camera', 'rdsr_tip'):      # the camera's, then an earlier one of ours
            message = msgs.transforms(factory, 5, 'base_link', [child], at_rest)
            writer.write(tf, 6, store.serialize_cdr(message, message.__msgtype__))
    report = replay(recorded, tmp_path / 'out', model_parameters=MODEL)
    assert report.dropped == {'/tf': 1}
    with BagReader(tmp_path / 'out') as reader:
        children = [[t.child_frame_id for t in reader.deserialize(m).transforms]
                    for m in reader.messages() if m.topic == '/tf']
    assert children == [['rdsr_module_1', 'rdsr_module_2', 'rdsr_tip'], ['camera']]
