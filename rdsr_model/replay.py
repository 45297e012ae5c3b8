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
Offline replay: the live nodes' cores driven by a recorded bag.

Messages are taken in log-time order, the order the live nodes would have received them;
every output goes to the output bag with the log time of the input that produced it, and
the model's predicted sensor lengths go on to the sensor core, as they do live.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

from . import messages as msgs
from .bag_io import BagError, BagReader, bag_writer
from .description import DescriptionError
from .model_core import ModelCore
from .sensor_core import SensorCore

INPUTS = {
    'rod_lengths': 'sensor_msgs/msg/JointState',
    'tip_wrench': 'geometry_msgs/msg/WrenchStamped',
    'daq/voltages': 'std_msgs/msg/Float64MultiArray',
}


@dataclass
class ReplayReport:
    messages: int = 0
    commands: int = 0
    solved: int = 0
    rejected: dict[str, int] = field(default_factory=dict)   # input topic -> count
    reasons: list[str] = field(default_factory=list)
    outputs: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {'messages': self.messages, 'commands': self.commands, 'solved': self.solved,
                'rejected': self.rejected, 'reasons': self.reasons[:20], 'outputs': self.outputs}


class Progress:
    """A one-line progress bar on stderr: messages done / total."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.shown = max(total, 1), -1
        self.enabled = enabled and sys.stderr.isatty()

    def update(self, done: int) -> None:
        percent = int(100 * done / self.total)
        if self.enabled and percent != self.shown:
            self.shown = percent
            bar = '#' * (percent // 4)
            sys.stderr.write(f'\rreplay [{bar:<25}] {done}/{self.total} messages')
            if done >= self.total:
                sys.stderr.write('\n')
            sys.stderr.flush()


def replay(in_bag: str | Path, out_bag: str | Path, *, distro: str = 'jazzy',
           storage: str = 'mcap', remap: dict[str, str] | None = None,
           model_parameters: dict | None = None, sensor_parameters: dict | None = None,
           progress: bool = False, overwrite: bool = False) -> ReplayReport:
    """
    Replay IN_BAG through the model and sensor cores into OUT_BAG.

    ``remap`` maps the bag's topic names to the live names (e.g. {'/robot/rods': 'rod_lengths'}).
    Raises BagError for an unreadable bag or a missing input topic; no output is left then.
    """
    remap = remap or {}
    report = ReplayReport()
    with BagReader(in_bag, distro) as reader:
        live_names = {topic: remap.get(topic, topic) for topic in reader.topics}
        present = {live_names[t]: m for t, m in reader.topics.items()}
        if 'rod_lengths' not in present:
            raise BagError(f"{in_bag}: no 'rod_lengths' topic (sensor_msgs/msg/JointState; "
                           f"remap another with OLD:=rod_lengths); the bag has "
                           f"{', '.join(sorted(reader.topics)) or 'no topics'}")
        for live, msgtype in INPUTS.items():
            if live in present and present[live] != msgtype:
                raise BagError(f'{in_bag}: topic {live!r} has type {present[live]}, '
                               f'expected {msgtype}')
        bar = Progress(reader.message_count, progress)
        with bag_writer(out_bag, distro, storage, overwrite) as writer:
            factory = msgs.MessageFactory.for_typestore(writer.typestore)
            clock = {'t': 0}

            def publish(topic, msg):
                name = '/diagnostics' if topic == 'diagnostics' else topic
                writer.write(name, clock['t'], msg)
                report.outputs[name] = report.outputs.get(name, 0) + 1
                if topic == 'pss_lengths/predicted' and sensor is not None:
                    sensor.on_predicted(msg)

            try:
                model = ModelCore(factory, publish, model_parameters)
                sensor = (SensorCore(factory, publish, sensor_parameters)
                          if 'daq/voltages' in present else None)
            except (DescriptionError, ValueError) as err:
                raise BagError(f'cannot set up the cores: {err}') from err
            for done, message in enumerate(reader.messages(), start=1):
                report.messages += 1
                clock['t'] = message.timestamp
                topic = live_names[message.topic]
                writer.write_raw(topic, message.msgtype, message.timestamp, message.rawdata,
                                 message.connection)
                if topic in INPUTS:
                    _dispatch(reader, message, topic, model, sensor, report)
                bar.update(done)
            if sensor is not None:
                sensor.flush()
    report.solved = model.solved
    return report


def _dispatch(reader, message, topic, model, sensor, report) -> None:
    try:
        msg = reader.deserialize(message)
    except Exception as err:  # noqa: B902 - any decoding failure is counted, not fatal
        _reject(report, topic, f'{topic}: cannot deserialize ({err})')
        return
    if topic == 'rod_lengths':
        report.commands += 1
        ok = model.on_rod_lengths(msg)
        reason = model.last_error
    elif topic == 'tip_wrench':
        ok = model.on_tip_wrench(msg)
        reason = model.last_error
    else:
        ok = sensor.on_voltages(msg, message.timestamp)
        reason = sensor.last_error
    if not ok:
        _reject(report, topic, f'{message.timestamp}: {reason}')


def _reject(report: ReplayReport, topic: str, reason: str) -> None:
    report.rejected[topic] = report.rejected.get(topic, 0) + 1
    report.reasons.append(reason)
