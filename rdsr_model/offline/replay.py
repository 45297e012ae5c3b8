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

Topic names are resolved as ROS resolves them (``rod_lengths`` and ``/rod_lengths`` are one
topic); the input names are the nodes' topic parameters. Outputs of an earlier run found in
the input (a replayed bag replayed again) are dropped and counted, so every command gets
exactly one output set: this run's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..cores import messages as msgs
from ..cores.diagnostics import STATUS_NAMES
from ..cores.estimator_core import EstimatorCore
from ..cores.model_core import ModelCore
from ..cores.parameters import (ESTIMATOR_PARAMETERS, MODEL_PARAMETERS, SENSOR_PARAMETERS,
                                with_defaults)
from ..cores.sensor_core import SensorCore
from ..cores.topics import DIAGNOSTICS, NODES, TOPICS, TRANSFORMS, outputs, resolve
from ..gvs.yaml_config import ConfigError
from .bag_io import BagError, BagReader, DISTROS, bag_writer, one_line
from .progress import Progress

OUR_STATUSES = set(STATUS_NAMES.values())
ABSENT = {
    'tip_wrench': 'replayed without tip loads',
    'daq/voltages': 'no measured sensor lengths and no sensor errors',
    'tip/ground_truth': 'the report will have no tip errors',
}
OPTIONAL = {'rod_forces/measured': 'tip loads estimated from the sensors alone',
            'session/phase': 'the report counts every command, the calibration phase included'}
ESTIMATOR_INPUTS = {'rod_forces_topic': 'rod_forces/measured', 'tare_topic': 'tip_wrench/tare'}


@dataclass
class ReplayReport:
    """What a replay did: counts, rejected inputs with reasons, dropped old outputs, notes."""

    messages: int = 0
    commands: int = 0
    solved: int = 0
    estimated: int = 0                                       # tip-load estimates
    implausible: int = 0                                     # of them, flagged implausible
    rejected: dict[str, int] = field(default_factory=dict)   # input topic -> count
    reasons: list[str] = field(default_factory=list)
    outputs: dict[str, int] = field(default_factory=dict)
    dropped: dict[str, int] = field(default_factory=dict)    # earlier outputs in the input
    skipped: dict[str, int] = field(default_factory=dict)    # undecodable, with --skip-corrupt
    unread: dict[str, int] = field(default_factory=dict)     # announced but not readable
    damaged_chunks: int = 0                                  # skipped, with --skip-corrupt
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        """Return the report as plain data (the first 20 reasons)."""
        return {'messages': self.messages, 'commands': self.commands, 'solved': self.solved,
                'estimated': self.estimated, 'implausible': self.implausible,
                'rejected': self.rejected, 'reasons': self.reasons[:20], 'outputs': self.outputs,
                'dropped': self.dropped, 'skipped': self.skipped, 'unread': self.unread,
                'damaged_chunks': self.damaged_chunks, 'notes': self.notes}


@dataclass
class _Plan:
    """Bag topic -> live name, the live input names by role, and the outputs to drop."""

    live: dict[str, str]
    inputs: dict[str, str]            # live name -> role ('rod_lengths', 'tip_wrench', ...)
    ours: set[str]
    notes: list[str]


def offline(model_parameters: dict | None) -> dict:
    """
    Return a node's parameters for an offline run: every solve gets the time it needs.

    Live, ``solve_time_budget`` keeps a slow solve from starving the commands behind it;
    offline that would make the answers depend on the machine's speed.
    """
    return {**(model_parameters or {}), 'solve_time_budget': 0.0}


def _name(text: str, what: str) -> str:
    """Return a topic name resolved in the root namespace; BagError naming ``what``."""
    try:
        return resolve(text)
    except ValueError as err:
        raise BagError(f'{what}: {err}') from err


def live_names(bag: str, topics, remap: dict[str, str]) -> dict[str, str]:
    """
    Return each of the bag's topics (fully qualified) -> its live name under ``remap``.

    ``remap`` renames bag topics to live names, as ``ros2 bag play --remap``; BagError for a
    bad name, a remapped topic the bag lacks, or two topics that would share one name.
    """
    remap = {_name(old, '--remap'): _name(new, '--remap') for old, new in remap.items()}
    listing = ', '.join(sorted(topics)) or 'no topics'
    for old in remap:
        if old not in topics:
            raise BagError(f'{bag}: --remap {old}: the bag has no such topic; it has {listing}')
    live = {t: remap.get(t, t) for t in topics}
    seen: dict[str, str] = {}
    for topic, target in live.items():
        if target in seen:
            raise BagError(f'{bag}: {seen[target]} and {topic} would both be {target}; remap '
                           'one of them elsewhere')
        seen[target] = topic
    return live


def plan_topics(bag: str, topics: dict[str, str], remap: dict[str, str], ignore: list[str],
                model: dict, sensor: dict, estimator: dict | None = None) -> _Plan:
    """
    Match the bag's topics to the live names; BagError for anything that would replay partly.

    ``topics`` maps the bag's fully-qualified names to types; ``remap`` renames bag topics to
    live names (as ``ros2 bag play --remap``); ``ignore`` names topics that are not inputs
    although their type says they could be. With ``estimator`` (its parameters), its own
    inputs (measured rod forces, tare requests) are inputs too.
    """
    live = live_names(bag, topics, remap)
    ignored = {_name(t, '--ignore') for t in ignore}
    listing = ', '.join(sorted(topics)) or 'no topics'
    present = {live[t]: m for t, m in topics.items()}
    inputs = {_name(model['rod_lengths_topic'], 'rod_lengths_topic'): 'rod_lengths',
              _name(model['tip_wrench_topic'], 'tip_wrench_topic'): 'tip_wrench',
              _name(sensor['voltages_topic'], 'voltages_topic'): 'daq/voltages',
              TOPICS['tip/ground_truth'].fully_qualified: 'tip/ground_truth',
              TOPICS['session/phase'].fully_qualified: 'session/phase'}
    for parameter, role in ESTIMATOR_INPUTS.items() if estimator is not None else ():
        inputs[_name(estimator[parameter], parameter)] = role
    ours = {t.fully_qualified: t for node in NODES for t in outputs(node).values()}
    clash = sorted(ignored & set(inputs))
    if clash:
        raise BagError(f'--ignore {clash[0]}: that is the {inputs[clash[0]]} input')
    notes = []
    for topic, role in inputs.items():
        msgtype = TOPICS[role].msgtype
        if topic in present:
            if present[topic] != msgtype:
                raise BagError(f'{bag}: topic {topic} has type {present[topic]}, expected '
                               f'{msgtype}')
            continue
        candidates = sorted(t for t, m in present.items() if m == msgtype
                            and t not in inputs and t not in ours and t not in ignored)
        hint = (f'; the bag has {", ".join(candidates)} of that type: replay it as this input '
                f'with --remap {candidates[0]}:={topic}, or pass --ignore '
                f'{candidates[0]} if it is not' if candidates else '')
        if role == 'rod_lengths' or (candidates and role in ABSENT):
            raise BagError(f'{bag}: no {topic} topic ({msgtype})'
                           f'{hint or "; the bag has " + listing}')
        if role in ABSENT or role in OPTIONAL:
            notes.append(f'no {topic} in the bag: {ABSENT.get(role) or OPTIONAL[role]}')
    for topic, msgtype in present.items():
        if topic in ours and ours[topic].msgtype != msgtype:
            raise BagError(f'{bag}: topic {topic} ({msgtype}) collides with the output '
                           f'{topic} ({ours[topic].msgtype}); remap it elsewhere')
    return _Plan(live, {t: r for t, r in inputs.items() if t in present}, set(ours) & set(present),
                 notes)


def replay(in_bag: str | Path, out_bag: str | Path, *, distro: str = 'jazzy',
           storage: str = 'mcap', remap: dict[str, str] | None = None,
           ignore: list[str] | None = None, model_parameters: dict | None = None,
           sensor_parameters: dict | None = None, estimator_parameters: dict | None = None,
           progress: bool = False, overwrite: bool = False,
           skip_corrupt: bool = False) -> ReplayReport:
    """
    Replay IN_BAG through the model and sensor cores into OUT_BAG.

    With ``estimator_parameters`` (None: not run), the tip-load estimator core runs on the
    sensor core's measured lengths too, as the live estimator node does; it starts from the
    tare its ``calibration`` file records and records none.

    ``remap`` maps the bag's topic names to the live names (e.g. {'/robot/rods': 'rod_lengths'}).
    Raises BagError for an unreadable or damaged bag (a CRC mismatch, fewer messages than the
    metadata announces, a message that cannot be decoded) or a missing, mistyped or ambiguous
    input topic; no output is left then. With ``skip_corrupt`` undecodable messages are
    skipped and counted, and so are the messages that could not be read.
    """
    report = ReplayReport()
    try:
        model_params = with_defaults(MODEL_PARAMETERS, offline(model_parameters))
        sensor_params = with_defaults(SENSOR_PARAMETERS, sensor_parameters)
        estimator_params = (None if estimator_parameters is None else with_defaults(
            ESTIMATOR_PARAMETERS, {**offline(estimator_parameters), 'record_tare': False}))
    except ValueError as err:
        raise BagError(f'cannot set up the cores: {err}') from err
    with BagReader(in_bag, distro, skip_corrupt) as reader:
        plan = plan_topics(str(in_bag), reader.topics, remap or {}, ignore or [], model_params,
                           sensor_params, estimator_params)
        report.notes = plan.notes
        humble = DISTROS['humble'][1]
        if reader.version == humble and distro != 'humble':
            report.notes.append(f'the input is a version-{humble} bag, as Humble writes; the '
                                f'output is version {DISTROS[distro][1]} ({distro}): '
                                f'--distro humble writes version {humble}')
        if reader.unchecked:
            report.notes.append(f'{reader.unchecked} MCAP record(s) of the input carry no CRC: '
                                'damage to their messages cannot be detected')
        bar = Progress('replay', reader.message_count, 'messages', progress)
        with bag_writer(out_bag, distro, storage, overwrite) as writer:
            factory = msgs.MessageFactory.for_typestore(writer.typestore)
            clock = {'t': 0}
            offered: dict[str, list | None] = {}     # the input's QoS, by bag topic

            def publish(topic, msg):
                name = resolve(topic)
                writer.write(name, clock['t'], msg)
                report.outputs[name] = report.outputs.get(name, 0) + 1
                if topic == 'pss_lengths/predicted' and sensor is not None:
                    sensor.on_predicted(msg)
                elif topic == 'pss_lengths/measured' and estimator is not None:
                    report.estimated += estimator.on_measured(msg)

            try:
                model = ModelCore(factory, publish, model_params)
                sensor = (SensorCore(factory, publish, sensor_params)
                          if 'daq/voltages' in plan.inputs.values() else None)
                estimator = (EstimatorCore(factory, publish, estimator_params)
                             if estimator_params is not None and sensor is not None else None)
            except (ConfigError, ValueError) as err:
                raise BagError(f'cannot set up the cores: {err}') from err
            frames = {*model.frames, *(estimator.frames if estimator is not None else ())}
            for done, message in enumerate(reader.messages(), start=1):
                report.messages += 1
                clock['t'] = message.timestamp
                topic = plan.live[message.topic]
                bar.update(done)
                try:
                    msg = reader.deserialize(message) if reader.knows(message.msgtype) else None
                except Exception as err:  # noqa: B902 - rosbags raises many kinds
                    if not skip_corrupt:
                        raise BagError(
                            f'{in_bag}: the message on {message.topic} at log time '
                            f'{message.timestamp} ns cannot be decoded ({one_line(err)}); the bag '
                            'is damaged (--skip-corrupt skips such messages)') from err
                    report.skipped[topic] = report.skipped.get(topic, 0) + 1
                    continue
                if topic in plan.ours and _earlier_output(msg, topic, frames):
                    report.dropped[topic] = report.dropped.get(topic, 0) + 1
                    continue
                if message.topic not in offered:
                    offered[message.topic] = reader.offered_qos(message.topic) or None
                writer.write_raw(topic, message.msgtype, message.timestamp, message.rawdata,
                                 message.connection, offered[message.topic])
                role = plan.inputs.get(topic)
                if role in ('rod_lengths', 'tip_wrench', 'daq/voltages'):
                    _dispatch(msg, message.timestamp, role, model, sensor, report)
                if estimator is not None and role in ('rod_lengths', 'rod_forces/measured',
                                                      'tip_wrench/tare'):
                    _estimator_input(msg, message.timestamp, role, estimator, report)
            if sensor is not None:
                sensor.flush()
            if not report.commands:
                command_topic = next(t for t, r in plan.inputs.items() if r == 'rod_lengths')
                raise BagError(f'{in_bag}: no command on {command_topic} to replay')
        report.unread = {plan.live[t]: n for t, n in reader.shortfall.items()}
        report.damaged_chunks = reader.blanked
    report.solved = model.solved
    report.implausible = estimator.implausible if estimator is not None else 0
    return report


def _earlier_output(msg, topic: str, frames: set[str]) -> bool:
    """Whether a message on one of our output topics came from our cores (broadcasting frames)."""
    if topic == DIAGNOSTICS.fully_qualified:
        return any(status.name in OUR_STATUSES for status in msg.status)
    if topic == TRANSFORMS.fully_qualified:     # the robot's other frames stay
        return bool(msg.transforms) and all(t.child_frame_id in frames for t in msg.transforms)
    return True


def _dispatch(msg, timestamp, role, model, sensor, report) -> None:
    if role == 'rod_lengths':
        report.commands += 1
        ok = model.on_rod_lengths(msg)
        reason = model.last_error
    elif role == 'tip_wrench':
        ok = model.on_tip_wrench(msg)
        reason = model.last_error
    else:
        ok = sensor.on_voltages(msg, timestamp)
        reason = sensor.last_error
    if not ok:
        _reject(report, role, f'{timestamp}: {reason}')


def _estimator_input(msg, timestamp, role, estimator: EstimatorCore, report) -> None:
    if role == 'rod_lengths':
        estimator.on_rod_lengths(msg)       # a bad command is the model's rejection already
    elif role == 'tip_wrench/tare':
        estimator.on_tare(msg)
    elif not estimator.on_rod_forces(msg):
        _reject(report, role, f'{timestamp}: {estimator.last_error}')


def _reject(report: ReplayReport, topic: str, reason: str) -> None:
    report.rejected[topic] = report.rejected.get(topic, 0) + 1
    report.reasons.append(reason)
