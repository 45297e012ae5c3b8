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
Reading and writing rosbag2 (mcap or sqlite3, Humble or Jazzy) with rosbags; no ROS needed.

Topic names are fully qualified on both sides (:func:`topics.resolve`): a bag written with
relative names reads as ``ros2 bag record`` would have stored them. Writers go to a temporary
directory beside the target and are moved into place only when complete, so a failure never
leaves a partial bag behind; each topic's metadata carries the QoS its publisher offers.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import yaml
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from ..cores.topics import QosProfile, by_name, resolve
from .bag_checks import (
    add_mcap_chunk_crcs,
    blank_damaged_chunks,
    mcap_records_without_crc,
    sqlite_quick_check,
)

DISTROS = {'jazzy': (Stores.ROS2_JAZZY, 9), 'humble': (Stores.ROS2_HUMBLE, 8)}
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


INFINITE = QosTime(9223372036, 854775807)   # RMW_DURATION_INFINITE


class BagError(RuntimeError):
    """A bag cannot be read or written; the message says which and why."""


def one_line(err: BaseException) -> str:
    """Return an exception's message on one line."""
    return ' '.join(str(err).split())


def qualified(name: str) -> str:
    """Return a bag topic name fully qualified; a name that breaks the rules stays as it is."""
    try:
        return resolve(name)
    except ValueError:
        return name


def rosbag2_qos(profile: QosProfile) -> Qos:
    """Return the offered-QoS entry rosbag2 stores for a publisher with ``profile``."""
    return Qos(
        history=QosHistory[profile.history.upper()],
        depth=profile.depth,
        reliability=QosReliability[profile.reliability.upper()],
        durability=QosDurability[profile.durability.upper()],
        deadline=INFINITE,
        lifespan=INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=INFINITE,
        avoid_ros_namespace_conventions=False,
    )


def typestore_for(distro: str):
    """Return the pinned typestore of a ROS distribution ('jazzy' or 'humble')."""
    if distro not in DISTROS:
        raise BagError(f'distro: {distro!r}; accepted: {", ".join(DISTROS)}')
    return get_typestore(DISTROS[distro][0])


@dataclass
class BagMessage:
    """One stored message; ``topic`` is fully qualified."""

    topic: str
    msgtype: str
    timestamp: int        # log time, ns
    rawdata: bytes
    connection: Any


class BagReader:
    """
    Messages of a rosbag2 in log-time order, deserialized with the pinned typestore.

    Damage is an error (BagError): an MCAP chunk whose CRC does not match, an SQLite file that
    fails its quick check, or fewer or more messages than metadata.yaml announces. With
    ``skip_corrupt`` the damaged uncompressed chunks are read as empty (from a scratch copy;
    ``blanked`` counts them) and a count mismatch is recorded in ``shortfall`` (topic ->
    messages missing) instead. ``unchecked`` counts the MCAP records no CRC covers.
    """

    def __init__(self, path: str | Path, distro: str = 'jazzy', skip_corrupt: bool = False):
        from rosbags.highlevel import AnyReader
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f'{self.path}: no such bag')
        if self.path.is_dir() and not (self.path / 'metadata.yaml').exists():
            raise BagError(f'{self.path}: not a rosbag2 folder (it has no metadata.yaml)')
        self.typestore = typestore_for(distro)
        self.skip_corrupt = skip_corrupt
        self.shortfall: dict[str, int] = {}
        self.unchecked = self.blanked = 0
        self._scratch = None
        source = self._blank_damaged_chunks() if skip_corrupt else self.path
        try:
            self._reader = AnyReader([source], default_typestore=self.typestore)
            self._reader.open()
        except Exception as err:  # noqa: B902 - rosbags raises many kinds for a bad bag
            if self._scratch is not None:
                self._scratch.cleanup()
            raise BagError(f'{self.path}: cannot open as rosbag2 ({one_line(err)})') from err
        try:
            self._check_storage()
        except BagError:
            self.close()
            raise
        self._topics: dict[str, str] = {}
        for connection in self._reader.connections:
            name = qualified(connection.topic)
            known = self._topics.setdefault(name, connection.msgtype)
            if known != connection.msgtype:
                self.close()
                raise BagError(f'{self.path}: topic {name} is stored with two types, {known} '
                               f'and {connection.msgtype}')

    def _blank_damaged_chunks(self) -> Path:
        """Return a scratch copy of the bag with its damaged chunks emptied, or the bag itself."""
        if not self.path.is_dir() or not list(self.path.glob('*.mcap')):
            return self.path
        self._scratch = tempfile.TemporaryDirectory(prefix='rdsr_model_skip_')
        copy = Path(self._scratch.name) / self.path.name
        shutil.copytree(self.path, copy)
        try:
            self.blanked = sum(blank_damaged_chunks(f) for f in copy.glob('*.mcap'))
        except (OSError, ValueError) as err:
            self._scratch.cleanup()
            raise BagError(f'{self.path}: cannot read ({one_line(err)})') from err
        return copy

    def _check_storage(self) -> None:
        files = sorted(self.path.glob('*')) if self.path.is_dir() else [self.path]
        for file in files:
            try:
                if file.suffix == '.mcap':
                    self.unchecked += mcap_records_without_crc(file)
                elif file.suffix == '.db3' and (verdict := sqlite_quick_check(file)) != 'ok':
                    raise BagError(f'{file}: damaged SQLite file ({one_line(verdict)})')
            except (OSError, ValueError) as err:
                raise BagError(f'{file}: cannot read ({one_line(err)})') from err

    @property
    def version(self) -> int | None:
        """Return the rosbag2 version in metadata.yaml (8: Humble, 9: Jazzy); None if unknown."""
        try:
            info = yaml.safe_load((self.path / 'metadata.yaml').read_text())
            return int(info['rosbag2_bagfile_information']['version'])
        except (OSError, ValueError, TypeError, KeyError, yaml.YAMLError):
            return None

    def close(self) -> None:
        """Close the bag."""
        self._reader.close()
        if self._scratch is not None:
            self._scratch.cleanup()

    def __enter__(self) -> 'BagReader':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def topics(self) -> dict[str, str]:
        """Fully-qualified topic name -> message type."""
        return dict(self._topics)

    @property
    def message_count(self) -> int:
        """Return the number of messages the bag's metadata announces."""
        return sum(c.msgcount for c in self._reader.connections)

    def offered_qos(self, topic: str) -> list[Qos]:
        """Return the QoS profiles recorded for a topic's publishers (empty if none)."""
        profiles = []
        for connection in self._reader.connections:
            if qualified(connection.topic) == topic:
                profiles += getattr(connection.ext, 'offered_qos_profiles', None) or []
        return profiles

    def require(self, expected: dict[str, str]) -> None:
        """Check that each expected topic is present with its type; BagError otherwise."""
        topics = self.topics
        for name, msgtype in expected.items():
            topic = resolve(name)
            if topic not in topics:
                raise BagError(f'{self.path}: topic {topic!r} ({msgtype}) missing; the bag has '
                               f'{", ".join(sorted(topics)) or "no topics"}')
            if topics[topic] != msgtype:
                raise BagError(f'{self.path}: topic {topic!r} has type {topics[topic]}, '
                               f'expected {msgtype}')

    def messages(self) -> Iterator[BagMessage]:
        """Yield every message in log-time order, then check the counts against the metadata."""
        read = {(c.id, c.topic): 0 for c in self._reader.connections}
        try:
            for connection, timestamp, rawdata in self._reader.messages():
                read[connection.id, connection.topic] += 1
                yield BagMessage(qualified(connection.topic), connection.msgtype, timestamp,
                                 rawdata, connection)
        except Exception as err:  # noqa: B902 - truncated or corrupt storage
            raise BagError(f'{self.path}: cannot read messages ({one_line(err)})') from err
        for connection in self._reader.connections:
            count = read[connection.id, connection.topic]
            if count != connection.msgcount:
                topic = qualified(connection.topic)
                if not self.skip_corrupt:
                    raise BagError(f'{self.path}: read {count} messages of {topic}, but '
                                   f'metadata.yaml announces {connection.msgcount}; the bag is '
                                   'damaged (--skip-corrupt replays what can be read)')
                self.shortfall[topic] = self.shortfall.get(topic, 0) + connection.msgcount - count

    def knows(self, msgtype: str) -> bool:
        """Whether messages of this type can be decoded (the typestore or the bag defines it)."""
        return msgtype in self._reader.typestore.fielddefs

    def deserialize(self, message: BagMessage) -> Any:
        """Decode a message with the pinned typestore (or the bag's own definitions)."""
        try:
            return self._reader.deserialize(message.rawdata, message.msgtype)
        except Exception as err:  # noqa: B902 - rosbags raises many kinds for a damaged message
            raise BagError(f'{self.path}: the {message.msgtype} message on {message.topic} at log '
                           f'time {message.timestamp} ns cannot be decoded ({one_line(err)})'
                           ) from err


class BagWriter:
    """
    Writes serialized or message-object data to a rosbag2 through a temporary directory.

    Topic names are written fully qualified. A topic's offered QoS is the one given with its
    first message, else the topic table's profile, else none.
    """

    def __init__(self, writer: Writer, typestore):
        self._writer = writer
        self.typestore = typestore
        self._connections: dict[str, Any] = {}

    def write_raw(self, topic: str, msgtype: str, timestamp: int, rawdata: bytes,
                  source: Any = None, qos: list[Qos] | None = None) -> None:
        """
        Write serialized data.

        ``source`` (a reader connection) lends its definition to a type the pinned typestore
        does not know; ``qos`` overrides the topic table's offered QoS.
        """
        topic = qualified(topic)
        connection = self._connections.get(topic)
        if connection is None:
            if qos is None:
                known = by_name(topic)
                qos = [rosbag2_qos(known.qos)] if known else []
            connection = self._add_connection(topic, msgtype, source, qos)
            self._connections[topic] = connection
        elif connection.msgtype != msgtype:
            raise BagError(f'topic {topic!r}: type {msgtype} after {connection.msgtype}')
        self._writer.write(connection, timestamp, rawdata)

    def _add_connection(self, topic: str, msgtype: str, source: Any, qos: list[Qos]):
        if msgtype in self.typestore.types:
            return self._writer.add_connection(topic, msgtype, typestore=self.typestore,
                                               offered_qos_profiles=qos)
        definition = getattr(getattr(source, 'msgdef', None), 'data', '')
        if not definition:
            raise BagError(f'topic {topic!r}: type {msgtype} is unknown and the bag carries no '
                           'definition of it')
        return self._writer.add_connection(topic, msgtype, msgdef=definition,
                                           rihs01=getattr(source, 'digest', None) or None,
                                           offered_qos_profiles=qos)

    def write(self, topic: str, timestamp: int, msg: Any) -> None:
        """Serialize and write a message object of the pinned typestore."""
        msgtype = msg.__msgtype__
        self.write_raw(topic, msgtype, timestamp, self.typestore.serialize_cdr(msg, msgtype))


@contextmanager
def bag_writer(path: str | Path, distro: str = 'jazzy', storage: str = 'mcap',
               overwrite: bool = False) -> Iterator[BagWriter]:
    """Open a writer whose bag appears at ``path`` only if the block completes."""
    path = Path(path)
    if storage not in STORAGES:
        raise BagError(f'storage: {storage!r}; accepted: {", ".join(STORAGES)}')
    if path.exists() and not overwrite:
        raise BagError(f'{path}: exists; refusing to overwrite')
    typestore = typestore_for(distro)
    scratch = path.with_name(f'.{path.name}.partial-{os.getpid()}')
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir(parents=True)
    writer = Writer(scratch / path.name, version=DISTROS[distro][1],
                    storage_plugin=STORAGES[storage])
    try:
        writer.open()
        yield BagWriter(writer, typestore)
        writer.close()
        for file in (scratch / path.name).glob('*.mcap'):
            add_mcap_chunk_crcs(file)
        if path.exists():
            shutil.rmtree(path)
        os.replace(scratch / path.name, path)
    except BaseException:
        try:
            writer.close()
        except Exception:  # noqa: B902 - already failing; the scratch copy goes anyway
            pass
        raise
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
