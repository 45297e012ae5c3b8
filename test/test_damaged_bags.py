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
Damaged bags: a replay either fails with one line and writes nothing, or is exactly right.

Truncations and bit flips in message data and in MCAP chunk headers, in both storages;
``--skip-corrupt`` replays what can be read and counts the rest.
"""

import random
import shutil
import sqlite3
import struct
import subprocess
import sys

import pytest

from support import CONFIG
from rdsr_model.cores import messages as msgs
from rdsr_model.offline.bag_checks import _chunks
from rdsr_model.offline.bag_io import BagError, BagReader, bag_writer
from rdsr_model.cores.parameters import MODEL_PARAMETERS, SENSOR_PARAMETERS, load_ros_parameters
from rdsr_model.offline.replay import replay
from rdsr_model.offline.session import SessionOptions, simulate_session

MODEL = load_ros_parameters(CONFIG / 'params.yaml', 'model_node', MODEL_PARAMETERS)
SENSOR = load_ros_parameters(CONFIG / 'params.yaml', 'sensor_node', SENSOR_PARAMETERS)
SMALL = SessionOptions(configurations=1, calibration_steps_mm=(0.0, 2.0), seed=11)
OURS = ('/backbone', '/tip_pose', '/rod_forces', '/pss_lengths/predicted',
        '/pss_lengths/measured', '/pss_lengths/error')


STORAGES = ('mcap', 'sqlite3')


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """Make a clean session bag per storage, with the outputs of its replay."""
    made = {}
    for storage in STORAGES:
        root = tmp_path_factory.mktemp(storage)
        simulate_session(root / 'bag', SMALL, storage=storage)
        replay(root / 'bag', root / 'out', storage=storage, model_parameters=MODEL,
               sensor_parameters=SENSOR)
        made[storage] = (storage, root / 'bag', outputs(root / 'out'))
    return made


def outputs(path):
    with BagReader(path) as reader:
        return [(m.topic, bytes(m.rawdata)) for m in reader.messages() if m.topic in OURS]


def data_file(bag):
    return next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))


def damaged(clean_bag, tmp_path, name, change):
    bag = tmp_path / name
    shutil.copytree(clean_bag, bag)
    path = data_file(bag)
    data = bytearray(path.read_bytes())
    change(data)
    path.write_bytes(bytes(data))
    return bag


def outcome(bag, tmp_path, storage, **kwargs):
    """Replay a damaged bag: 'error' (nothing left behind) or its outputs."""
    out = tmp_path / f'out_{bag.name}'
    try:
        replay(bag, out, storage=storage, model_parameters=MODEL, sensor_parameters=SENSOR,
               **kwargs)
    except BagError as err:
        assert '\n' not in str(err)
        assert not out.exists() and not list(tmp_path.glob(f'.{out.name}*'))
        return 'error'
    return outputs(out)


def truncate(at):
    def change(data):
        del data[at:]
    return change


def flip(at, bit=0):
    def change(data):
        data[at] ^= 1 << bit
    return change


@pytest.mark.parametrize('storage', STORAGES)
def test_truncations_are_errors(bags, storage, tmp_path):
    clean = bags[storage]
    storage, bag, reference = clean
    size = data_file(bag).stat().st_size
    for cut in (size // 10, size // 2, size - 100, size - 1):
        broken = damaged(bag, tmp_path, f'cut{cut}', truncate(cut))
        result = outcome(broken, tmp_path, storage)
        # Losing only the tail may cost nothing that is read (SQLite's free pages, say).
        assert result == 'error' if cut <= size // 2 else result in ('error', reference), cut


@pytest.mark.slow
@pytest.mark.parametrize('storage', STORAGES)
def test_random_bit_flips_fail_cleanly_or_changed_nothing(bags, storage, tmp_path):
    """
    Every flip is one line of error with nothing written, or (MCAP) the clean replay exactly.

    SQLite has no checksums: a flip inside a message that still decodes goes unseen there, so
    for it the test holds the replays to failing cleanly, never with a traceback.
    """
    clean = bags[storage]
    storage, bag, reference = clean
    size = data_file(bag).stat().st_size
    rng = random.Random(2026)
    errors = 0
    for k in range(30):
        broken = damaged(bag, tmp_path, f'flip{k}', flip(rng.randrange(size), rng.randrange(8)))
        result = outcome(broken, tmp_path, storage)
        errors += result == 'error'
        if storage == 'mcap':
            # Every chunk carries a CRC: a replay that runs is the clean replay.
            assert result in ('error', reference), k
    assert errors >= 1


def test_mcap_chunk_header_and_payload_flips_are_errors(bags, tmp_path):
    storage, bag, reference = bags['mcap']
    data = data_file(bag).read_bytes()
    crc_at, _, records = next(_chunks(data))
    body = crc_at - 24
    # rosbags takes times and sizes from the summary's chunk index, not from the chunk header.
    for name, at in {'message_start_time': body, 'message_end_time': body + 8,
                     'uncompressed_size': body + 16}.items():
        assert outcome(damaged(bag, tmp_path, name, flip(at + 2)), tmp_path,
                       storage) in ('error', reference)
    assert outcome(damaged(bag, tmp_path, 'crc', flip(crc_at + 2)), tmp_path, storage) == 'error'
    payload = crc_at + 4 + 4 + 8 + len(records) // 2      # inside the first chunk's records
    assert outcome(damaged(bag, tmp_path, 'payload', flip(payload, 3)), tmp_path,
                   storage) == 'error'


def test_undecodable_message_is_an_error_or_skipped_and_counted(bags, tmp_path):
    # SQLite: in MCAP the chunk CRC would catch this first.
    storage, bag, _ = bags['sqlite3']
    broken = tmp_path / 'undecodable'
    shutil.copytree(bag, broken)
    with sqlite3.connect(data_file(broken)) as db:
        topic_id = db.execute("SELECT id FROM topics WHERE name = '/rod_lengths'").fetchone()[0]
        row, blob = db.execute('SELECT id, data FROM messages WHERE topic_id = ? ORDER BY id '
                               'LIMIT 1 OFFSET 1', (topic_id,)).fetchone()
        names = struct.pack('<I', 10 ** 6)      # the name sequence now claims a million names
        at = blob.index(b'rod_1') - 8            # length of the names sequence
        db.execute('UPDATE messages SET data = ? WHERE id = ?',
                   (blob[:at] + names + blob[at + 4:], row))
    assert outcome(broken, tmp_path, storage) == 'error'
    report = replay(broken, tmp_path / 'skipped', storage=storage, model_parameters=MODEL,
                    sensor_parameters=SENSOR, skip_corrupt=True)
    assert report.skipped == {'/rod_lengths': 1}
    assert report.commands == report.solved == len(SMALL.calibration_steps_mm) + 4 - 1


@pytest.mark.parametrize('storage', STORAGES)
def test_shortfall_against_the_metadata_is_an_error_or_counted(bags, storage, tmp_path):
    clean = bags[storage]
    storage, bag, reference = clean
    broken = tmp_path / 'announced'
    shutil.copytree(bag, broken)
    meta = broken / 'metadata.yaml'
    text = meta.read_text()
    daq = text.index('name: /daq/voltages')
    count_at = text.rindex('message_count:', 0, daq)
    line_end = text.index('\n', count_at)
    announced = int(text[count_at + len('message_count:'):line_end]) + 3
    meta.write_text(f'{text[:count_at]}message_count: {announced}{text[line_end:]}')
    assert outcome(broken, tmp_path, storage) == 'error'
    report = replay(broken, tmp_path / 'counted', storage=storage, model_parameters=MODEL,
                    sensor_parameters=SENSOR, skip_corrupt=True)
    assert report.unread == {'/daq/voltages': 3}
    assert outputs(tmp_path / 'counted') == reference


def run(*args):
    return subprocess.run([sys.executable, '-m', 'rdsr_model', *args], capture_output=True,
                          text=True, timeout=300)


@pytest.mark.slow
@pytest.mark.parametrize('storage', STORAGES)
def test_cli_damage_is_one_line_exit_2_and_nothing_written(bags, storage, tmp_path):
    clean = bags[storage]
    storage, bag, _ = clean
    size = data_file(bag).stat().st_size
    broken = damaged(bag, tmp_path, 'cut', truncate(size // 2))
    unclosed = tmp_path / 'unclosed'
    shutil.copytree(bag, unclosed)
    meta = unclosed / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('topics_with_message_count:',
                                             'topics_with_message_count: [', 1))
    for bad in (broken, unclosed):
        out = tmp_path / f'out_{bad.name}'
        done = run('replay', str(bad), '--out', str(out), '--storage', storage, '--quiet')
        assert done.returncode == 2, done.stdout
        assert len(done.stderr.strip().splitlines()) == 1, done.stderr
        assert not out.exists()
        for command in (('report', str(bad), '--out', str(tmp_path / 'r')),
                        ('calibrate', str(bad), '--out', str(tmp_path / 'c.yaml'))):
            done = run(*command)
            assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1


def test_corrupt_message_definition_is_one_line(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    recorded = tmp_path / 'definition'
    with Writer(recorded, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection('/thing', 'my_pkg/msg/Thing', msgdef='float64 a\nstrin[g b',
                              rihs01='RIHS01_' + '0' * 64)
    done = run('replay', str(recorded), '--out', str(tmp_path / 'out'), '--quiet')
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_skip_corrupt_reads_around_a_damaged_mcap_chunk(bags, tmp_path):
    _, bag, reference = bags['mcap']
    # The session plus two large images: the writer starts a new chunk after each.
    padded = tmp_path / 'padded'
    with BagReader(bag) as reader, bag_writer(padded) as writer:
        factory = msgs.MessageFactory.for_typestore(writer.typestore)
        for k, message in enumerate(reader.messages()):
            writer.write_raw(message.topic, message.msgtype, message.timestamp, message.rawdata)
            if k in (0, 1):
                writer.write('/camera/note', message.timestamp,
                             factory.new('std_msgs/msg/String', data='x' * 2 ** 20))
    data = data_file(padded).read_bytes()
    chunks = list(_chunks(data))
    assert len(chunks) >= 2
    second_crc_at, _, records = chunks[1]
    broken = damaged(padded, tmp_path, 'broken', flip(second_crc_at + 20 + len(records) // 2))
    assert outcome(broken, tmp_path, 'mcap') == 'error'
    report = replay(broken, tmp_path / 'skipped', model_parameters=MODEL,
                    sensor_parameters=SENSOR, skip_corrupt=True)
    assert report.damaged_chunks == 1 and report.unread['/camera/note'] == 1
    assert report.solved == report.commands >= len(SMALL.calibration_steps_mm) + 4 - 1
    unread = sum(report.unread.values())
    with BagReader(padded) as reader:
        assert reader.message_count - unread == report.messages
