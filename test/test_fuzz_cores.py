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
Seeded fuzzing of the transport-free cores with hostile messages (issue 9).

Bursts of generated inputs, every bad class mixed with good ones, go to a
ModelCore and a SensorCore, with rosbags message classes and, when installed,
rclpy ones. Checked on every input: no exception escapes, every published number
is finite and every stamp fits builtin_interfaces/Time, no diagnostic value reads
inf or nan, and every bad input is diagnosed (a False return with an ERROR or
WARN status, or a WARN for inputs that are used but flagged). Checked after every
burst: a good sensor pair is answered bitwise as a fresh core answers it. Each fuzzed
model core, warm-started or cold, has a twin that only sees the good inputs and
must answer every good command bitwise alike: bad inputs leave no trace. The
estimator core's fuzz adds inputs that make estimates fail or come out implausible,
and a core that only sees what was answered well: failed and implausible estimates
leave no trace either, also under a time budget (on a deterministic clock). The simulated
robot's core gets the same bursts of commands, loads, parameter changes and clock ticks,
and must publish, tick by tick, bitwise what a twin fed only the good inputs publishes.
"""

import math
from collections import Counter

import numpy as np
import pytest
from support import message_numbers, NON_FINITE_WORD
from rosbags.typesys import Stores, get_typestore

from rdsr_model.cores import messages as msgs
from rdsr_model.cores.model_core import ModelCore
from rdsr_model.cores.sensor_core import SensorCore
from rdsr_model.cores.sim_core import SimCore
from rdsr_model.cores.topics import DIAGNOSTICS, outputs

SEED = 9
MS = 1_000_000
S = 10**9
FAR = (2**31 - 1) * S
RODS = [f'rod_{i}' for i in range(1, 7)]
SENSORS = [f'S{i}' for i in range(1, 19)]
ANSWERS = ('backbone', 'tip_pose', 'rod_forces', 'pss_lengths/predicted')
BAD_STAMPS = [(2**31 - 1, 2**32 - 1), (2**31, 0), (-(2**31) - 1, 0), (0, 2**32), (0, -1),
              (1.5, 0), (0, float('nan')), (True, 0)]
# In the rod-length range, but no equilibrium is found from any state: factors of the rest
# lengths. ([1, 1, 1, 2, 0.5, 0.5] is not one: from some warm starts it converges.)
INFEASIBLE = [[0.5, 2.0, 2.0, 0.5, 2.0, 2.0], [0.6, 1.5, 1.5, 1.5, 0.6, 0.6],
              [2.0, 2.0, 2.0, 0.5, 0.5, 0.5], [2.0, 0.5, 2.0, 0.5, 2.0, 0.5]]


def factories():
    out = [pytest.param(msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY)),
                        id='rosbags')]
    try:
        msgs.MessageFactory.for_rclpy().new('std_msgs/msg/Header')
    except ImportError:
        return out
    return out + [pytest.param(msgs.MessageFactory.for_rclpy(), id='rclpy')]


class Outputs:
    """Records what a core publishes and checks it as it comes."""

    def __init__(self):
        self.items = []

    def __call__(self, topic, msg):
        numbers = message_numbers(msg)
        assert all(math.isfinite(v) for v in numbers), f'{topic}: non-finite output'
        headers = [msg.header] if hasattr(msg, 'header') else []
        headers += [m.header for m in getattr(msg, 'markers', [])]
        for header in headers:
            sec, nanosec = header.stamp.sec, header.stamp.nanosec
            assert isinstance(sec, int) and msgs.SEC_RANGE[0] <= sec <= msgs.SEC_RANGE[1]
            assert isinstance(nanosec, int) and 0 <= nanosec < S, f'{topic}: bad stamp'
        if topic == '/diagnostics':
            for status in msg.status:
                text = ' '.join(kv.value for kv in status.values)
                assert not NON_FINITE_WORD.search(text), text
        self.items.append((topic, msg, numbers))

    def take(self):
        items, self.items = self.items, []
        return items


def answers(items):
    return {topic: numbers for topic, _, numbers in items if topic in ANSWERS}


def statuses(items):
    """Return (level, message) of every status published."""
    return [(msgs.diagnostic_level(s), s.message)
            for topic, m, _ in items if topic == '/diagnostics' for s in m.status]


def diagnosed(items, fragment, levels=(msgs.WARN, msgs.ERROR)):
    """Tell whether a status of one of the levels, its message holding fragment, went out."""
    return any(level in levels and fragment in message for level, message in statuses(items))


def set_stamp(msg, sec, nanosec):
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    return msg


# -- the model core -------------------------------------------------------------


class ModelInputs:
    """
    Generates model-core inputs: (class, handler, message, expectation).

    The handler is a ModelCore method name; the expectation 'answer' (a shape),
    'load' (kept), 'fail' (a solver failure), ('reject', fragment) or ('refuse',
    fragment) for a parameter change.
    """

    def __init__(self, factory, rng, rest):
        self.f, self.rng, self.rest = factory, rng, rest
        self.clock = 10 * S

    def command(self, stamp, lengths, names=RODS):
        return msgs.joint_state(self.f, stamp, names, position=np.asarray(lengths, dtype=float))

    def good_lengths(self):
        return self.rest * (1.0 + self.rng.uniform(-0.04, 0.04, 6))

    def wrench(self, stamp, frame, values):
        return msgs.wrench_stamped(self.f, stamp, frame, values)

    def next(self):
        rng, f = self.rng, self.f
        self.clock += int(rng.integers(1, 20)) * MS
        t = self.clock
        kind = CLASSES_MODEL[rng.choice(len(CLASSES_MODEL), p=WEIGHTS_MODEL)]
        lengths = self.good_lengths()
        if kind == 'good_command':
            order = rng.permutation(6)
            return kind, ROD, self.command(t, lengths[order], [RODS[i] for i in order]), 'answer'
        if kind == 'far_future_command':
            return kind, ROD, self.command(FAR + int(rng.integers(0, S)), lengths), 'answer'
        if kind == 'good_wrench':
            frame = str(rng.choice(['base_link', 'rdsr_tip']))
            values = rng.uniform(-1.0, 1.0, 6) * [2.0, 2.0, 2.0, 0.05, 0.05, 0.05]
            return kind, LOAD, self.wrench(t, frame, values), 'load'
        if kind == 'infeasible_command':
            factors = INFEASIBLE[rng.integers(len(INFEASIBLE))]
            return kind, ROD, self.command(t, self.rest * factors), 'fail'
        if kind == 'bad_value':
            i = rng.integers(6)
            lengths[i] = rng.choice([np.nan, np.inf, -np.inf, 1e308, -1e308, 1e20, 5e-324, 0.0,
                                     -0.1, 0.3 * self.rest[i], 0.49 * self.rest[i],
                                     2.01 * self.rest[i]])
            return kind, ROD, self.command(t, lengths), ('reject', 'rod_lengths rejected')
        if kind == 'wrong_size':
            msg = self.command(t, lengths)
            msg.position = f.floats(rng.uniform(0.1, 0.3, int(rng.choice([0, 1, 5, 7, 100]))))
            return kind, ROD, msg, ('reject', 'position:')
        if kind == 'bad_names':
            names = list(RODS)
            case = rng.integers(4)
            if case == 0:
                names[rng.integers(6)] = str(rng.choice(['rod_7', '', 'ROD_1', 'rod_1 ', 'ü']))
            elif case == 1:
                i, j = rng.choice(6, 2, replace=False)
                names[i] = names[j]
            elif case == 2:
                names, lengths = names[1:], lengths[1:]
            else:
                names, lengths = names + ['rod_1'], np.r_[lengths, lengths[0]]
            return kind, ROD, self.command(t, lengths, names), ('reject', 'name:')
        if kind == 'bad_stamp_command':
            sec, nanosec = BAD_STAMPS[rng.integers(len(BAD_STAMPS))]
            msg = set_stamp(self.command(t, lengths), sec, nanosec)
            return kind, ROD, msg, ('reject', 'header.stamp')
        if kind == 'bad_wrench':
            frame = str(rng.choice(['base_link', 'rdsr_tip']))
            values = rng.uniform(-1.0, 1.0, 6)
            values[rng.integers(6)] = rng.choice([np.nan, np.inf, -np.inf, 1e308, -1e308, 1e20,
                                                  150.0, -101.0, 10.5, -20.0])
            if np.isfinite(values).all() and math.hypot(*values[:3]) <= 100.0 and (
                    math.hypot(*values[3:]) <= 10.0):
                values[0] = 1e20
            return kind, LOAD, self.wrench(t, frame, values), ('reject', 'wrench')
        if kind == 'bad_frame':
            frame = str(rng.choice(['', 'world', 'base_link ', 'BASE_LINK', 'rdsr_tip/']))
            return kind, LOAD, self.wrench(t, frame, [1.0, 0, 0, 0, 0, 0]), ('reject', 'frame_id')
        if kind == 'bad_stamp_wrench':
            sec, nanosec = BAD_STAMPS[rng.integers(len(BAD_STAMPS))]
            msg = set_stamp(self.wrench(t, 'base_link', [1.0, 0, 0, 0, 0, 0]), sec, nanosec)
            return kind, LOAD, msg, ('reject', 'header.stamp')
        name, value, fragment = BAD_PARAMETERS[rng.integers(len(BAD_PARAMETERS))]
        return kind, 'set_parameters', {name: value}, ('refuse', fragment)


ROD, LOAD = 'on_rod_lengths', 'on_tip_wrench'
CLASSES_MODEL, WEIGHTS_MODEL = zip(*[
    ('good_command', 0.14), ('far_future_command', 0.01), ('good_wrench', 0.05),
    ('infeasible_command', 0.004), ('bad_value', 0.15), ('wrong_size', 0.09),
    ('bad_names', 0.12), ('bad_stamp_command', 0.10), ('bad_wrench', 0.12),
    ('bad_frame', 0.06), ('bad_stamp_wrench', 0.08), ('bad_parameter', 0.067)])
WEIGHTS_MODEL = np.array(WEIGHTS_MODEL) / sum(WEIGHTS_MODEL)
BAD_PARAMETERS = [
    ('gravity', [1e308, 0.0, 0.0], 'gravity'), ('gravity', [0.0, float('nan'), 0.0], 'gravity'),
    ('gravity', [9.81, 0.0], 'gravity'), ('base_frame', '', 'base_frame'),
    ('tip_frame', '', 'tip_frame'), ('tip_frame', 'base_link', 'tip_frame'),
    ('base_frame', 'rdsr_tip', 'tip_frame'), ('no_such_parameter', 1, 'no_such_parameter'),
    ('max_tip_force', 1e300, 'max_tip_force'), ('min_rod_length_ratio', 0.0, 'min_rod_length'),
    ('solve_time_budget', -1.0, 'solve_time_budget'), ('max_iterations', 1.5, 'max_iterations'),
    ('solve_time_budget', float('inf'), 'solve_time_budget'),
]


def solve(core, command) -> None:
    """Send a good command; fail the test unless it is answered."""
    assert core.on_rod_lengths(command), f'a good command was not answered: {core.last_error}'


def probe(core_inputs, factory, stamp, frame):
    """Return a sane 1.96 N load (200 gf) and a command at the same stamp."""
    load = msgs.wrench_stamped(factory, stamp, frame, [1.96, 0, 0, 0, 0, 0])
    command = msgs.joint_state(factory, stamp, RODS, position=core_inputs.rest * 0.98)
    return load, command


@pytest.mark.slow
@pytest.mark.parametrize('factory', factories())
def test_model_core_fuzz(factory):
    rng = np.random.default_rng(SEED)
    # No time budget: the richer strain sets can take 90 ms on the generated 13 mm jumps under
    # follower loads, and an answer that depends on the machine's speed cannot be compared.
    params = {'gravity_enabled': True, 'diagnostics_period': 0.0, 'marker_period': 0.0,
              'solve_time_budget': 0.0}
    cold_params = dict(params, warm_start=False)
    # Each fuzzed core has a twin fed only the good inputs: the cold one is not a fresh core,
    # for good inputs may have made the rods springs for its life (rod_compliance auto).
    outs = {name: Outputs() for name in ('warm', 'twin', 'cold', 'cold_twin')}
    cores = {'warm': ModelCore(factory, outs['warm'], params),
             'twin': ModelCore(factory, outs['twin'], params),
             'cold': ModelCore(factory, outs['cold'], cold_params),
             'cold_twin': ModelCore(factory, outs['cold_twin'], cold_params)}
    fuzzed = ('warm', 'cold')
    rest = cores['warm'].estimator.model.rod_paths.rest
    inputs = ModelInputs(factory, rng, rest)
    counts = Counter()
    for burst in range(50):
        for _ in range(150):
            kind, handler, msg, expect = inputs.next()
            counts[kind] += 1
            if expect == 'answer':
                for n in cores:
                    solve(cores[n], msg)
                items = {n: answers(outs[n].take()) for n in cores}
                assert items['warm'] == items['twin'], kind
                assert items['cold'] == items['cold_twin'], kind
                continue
            if expect == 'load':
                assert all(cores[n].on_tip_wrench(msg) for n in cores), kind
                for n in cores:
                    outs[n].take()
                continue
            for n in fuzzed:
                core, before = cores[n], dict(cores[n].params)
                if expect == 'fail':
                    assert not core.on_rod_lengths(msg), kind
                    items = outs[n].take()
                    assert diagnosed(items, 'solver failed', [msgs.ERROR]), statuses(items)
                    continue
                action, fragment = expect
                if action == 'refuse':
                    ok, reason = getattr(core, handler)(msg)
                    assert not ok and fragment in reason, (kind, msg, reason)
                    assert core.params == before
                    continue
                assert not getattr(core, handler)(msg), (kind, msg)
                items = outs[n].take()
                assert [t for t, _, _ in items] == ['/diagnostics'], kind
                assert diagnosed(items, fragment), (kind, statuses(items))
        # After the burst: a sane load and a command, answered as the twins answer them.
        frame = ('base_link', 'rdsr_tip')[burst % 2]
        inputs.clock += 100 * MS
        load, command = probe(inputs, factory, inputs.clock, frame)
        for n in cores:
            assert cores[n].on_tip_wrench(load)
            solve(cores[n], command)
        got = {n: answers(outs[n].take()) for n in cores}
        assert got['warm'] == got['twin'], f'burst {burst}: bad inputs changed a warm answer'
        assert got['cold'] == got['cold_twin'], f'burst {burst}: bad inputs changed a cold answer'
    total = sum(counts.values())
    assert set(counts) == set(CLASSES_MODEL) and min(counts.values()) >= 10, counts
    assert total >= 7500, total


# -- the sensor core ------------------------------------------------------------


class SensorInputs:
    """
    Generates sensor-core inputs: (class, 'voltages' or 'predicted', message, stamp, expect).

    The expectation is 'ok', ('warn', fragment) for an input used but warned about,
    or ('reject', fragment). ``newest`` follows the stamp of the newest measurement,
    against which far stamps are far.
    """

    def __init__(self, factory, rng, calibration):
        self.f, self.rng, self.cal = factory, rng, calibration
        self.clock = 10 * S
        self.newest = None

    def far_from_newest(self, candidates):
        """Return a candidate stamp more than 1.5 s (max_stamp_gap + margin) from the newest."""
        far = [c for c in candidates if abs(c - self.newest) > 1.5 * S
               and msgs.STAMP_RANGE[0] <= c <= msgs.STAMP_RANGE[1]]
        return far[self.rng.integers(len(far))] if far else None

    def volts(self, lengths):
        return msgs.float_array(self.f, self.cal.voltages_for(lengths))

    def prediction(self, stamp, lengths, names=SENSORS):
        return msgs.joint_state(self.f, stamp, names, position=np.asarray(lengths, dtype=float))

    def next(self):
        rng, cal = self.rng, self.cal
        self.clock += int(rng.integers(1, 10)) * MS
        t = self.clock
        lengths = cal.rest_length * (1.0 + rng.uniform(-0.02, 0.02, 18))
        kind = CLASSES_SENSOR[rng.choice(len(CLASSES_SENSOR), p=WEIGHTS_SENSOR)]
        far = None
        if kind == 'far_voltage_stamp':
            far = self.far_from_newest([FAR, t + 3600 * S, 0, t - 5 * S])
        elif kind == 'far_prediction':
            far = self.far_from_newest([FAR, self.newest + 2 * S, self.newest + 3600 * S])
        if kind in ('far_voltage_stamp', 'far_prediction') and far is None:
            kind = 'good_voltages'
        if kind in ('good_voltages', 'absurd_voltages', 'far_voltage_stamp'):
            self.newest = far if far is not None else t
        if kind == 'good_voltages':
            return kind, 'voltages', self.volts(lengths), t, 'ok'
        if kind == 'good_prediction':
            stamp = t - int(rng.integers(0, 30)) * MS
            return kind, 'predicted', self.prediction(stamp, lengths), None, 'ok'
        if kind == 'bad_voltages':
            data = cal.voltages_for(lengths)
            case = rng.integers(3)
            if case == 0:
                data[rng.integers(18)] = rng.choice([np.nan, np.inf, -np.inf])
            elif case == 1:
                data[rng.integers(18)] = rng.choice([0.0, -1.0, cal.supply_voltage, 1e308])
            else:
                data = data[: int(rng.choice([0, 1, 17]))] if rng.integers(2) else np.r_[
                    data, data[:int(rng.integers(1, 100))]]
            return kind, 'voltages', msgs.float_array(self.f, data), t, ('reject', 'daq/voltages')
        if kind == 'absurd_voltages':
            data = cal.voltages_for(lengths)
            i = rng.integers(18)
            data[i] = rng.choice([4.99, 4.9999999999, cal.voltages_for(2.5 * cal.rest_length)[i]])
            return kind, 'voltages', msgs.float_array(self.f, data), t, ('warn', 'plausible')
        if kind == 'bad_voltage_stamp':
            stamps = [2**64 - 1, -(2**63), 2**31 * S, -(2**31) * S - 1]
            stamp = stamps[rng.integers(len(stamps))]  # Python ints: numpy would round them
            return kind, 'voltages', self.volts(lengths), stamp, ('reject', 'stamp')
        if kind == 'far_voltage_stamp':
            return kind, 'voltages', self.volts(lengths), far, ('warn', 'pairing restarted')
        if kind == 'bad_prediction':
            case = rng.integers(4)
            if case == 0:
                lengths[rng.integers(18)] = rng.choice([np.nan, np.inf, -np.inf])
                msg = self.prediction(t, lengths)
            elif case == 1:
                msg = self.prediction(t, lengths[:17], SENSORS[:17])
            elif case == 2:
                msg = self.prediction(t, lengths)
                msg.position = self.f.floats(lengths[: int(rng.integers(0, 18))])
            else:
                msg = self.prediction(t, lengths, ['S19'] + SENSORS[1:])
            return kind, 'predicted', msg, None, ('reject', 'pss_lengths/predicted rejected')
        if kind == 'bad_prediction_stamp':
            sec, nanosec = BAD_STAMPS[rng.integers(len(BAD_STAMPS))]
            msg = set_stamp(self.prediction(t, lengths), sec, nanosec)
            return kind, 'predicted', msg, None, ('reject', 'header.stamp')
        expect = ('warn', 'max_stamp_gap') if far > self.newest else ('warn', 'pairing tolerance')
        return kind, 'predicted', self.prediction(far, lengths), None, expect


CLASSES_SENSOR, WEIGHTS_SENSOR = zip(*[
    ('good_voltages', 0.25), ('good_prediction', 0.2), ('bad_voltages', 0.12),
    ('absurd_voltages', 0.08), ('bad_voltage_stamp', 0.06), ('far_voltage_stamp', 0.02),
    ('bad_prediction', 0.12), ('bad_prediction_stamp', 0.08), ('far_prediction', 0.07)])
WEIGHTS_SENSOR = np.array(WEIGHTS_SENSOR) / sum(WEIGHTS_SENSOR)


def sensor_probe(core, inputs, out):
    """Measure, predict 1 ms later, measure again 9 ms later: the first pair's error."""
    t = inputs.clock
    lengths = inputs.cal.rest_length * 1.01
    assert core.on_voltages(inputs.volts(lengths), t)
    assert core.on_predicted(inputs.prediction(t + MS, inputs.cal.rest_length))
    assert core.on_voltages(inputs.volts(lengths), t + 10 * MS)
    errors = [n for topic, m, n in out.take()
              if topic == 'pss_lengths/error' and msgs.stamp_ns(m) == t + MS]
    assert len(errors) == 1, 'the probe was not paired'
    return errors[0]


@pytest.mark.slow
@pytest.mark.parametrize('factory', factories())
def test_sensor_core_fuzz(factory):
    rng = np.random.default_rng(SEED + 1)
    out = Outputs()
    core = SensorCore(factory, out, {'diagnostics_period': 0.0})
    inputs = SensorInputs(factory, rng, core.calibration)
    inputs.newest = inputs.clock
    assert core.on_voltages(inputs.volts(core.calibration.rest_length), inputs.clock)
    out.take()
    counts = Counter()
    for burst in range(50):
        for _ in range(250):
            kind, topic, msg, stamp, expect = inputs.next()
            counts[kind] += 1
            ok = core.on_voltages(msg, stamp) if topic == 'voltages' else core.on_predicted(msg)
            items = out.take()
            if expect == 'ok':
                assert ok and not diagnosed(items, '', [msgs.ERROR]), (kind, statuses(items))
            else:
                action, fragment = expect
                assert ok == (action == 'warn'), (kind, core.last_error)
                assert diagnosed(items, fragment), (kind, statuses(items))
                if action == 'reject':
                    assert [t for t, _, _ in items] == ['/diagnostics'], kind
            assert len(core.pending) <= core.params['max_pending']
            assert len(core.measured) <= 100, 'measured samples pile up'
        # After the burst: a good pair, answered as a fresh core answers it.
        inputs.clock += 2 * S
        inputs.newest = inputs.clock + 10 * MS
        fresh_out = Outputs()
        fresh = SensorCore(factory, fresh_out, {'diagnostics_period': 0.0})
        fresh_inputs = SensorInputs(factory, None, fresh.calibration)
        fresh_inputs.clock = inputs.clock
        assert sensor_probe(core, inputs, out) == sensor_probe(fresh, fresh_inputs, fresh_out)
    total = sum(counts.values())
    assert set(counts) == set(CLASSES_SENSOR) and min(counts.values()) >= 100, counts
    assert total >= 12500, total


# -- the estimator core ---------------------------------------------------------


class SolverClock:
    """
    The solver's and the estimator's clock in the budgeted fuzz: each reading 1/1024 s later.

    A wall-clock budget cuts a solve short wherever the machine is at that moment, so two cores
    in the same state given the same input need not give the same answer: no bitwise
    comparison can hold. On this clock a budget of k/1024 s is k clock readings of a solve
    (exact binary fractions): the solves the budget cuts short, and where, follow from the state
    and the input alone, so the budgeted twins are compared bitwise as the unbudgeted ones.
    """

    TICK = 2.0**-10

    def __init__(self):
        self.now = 0.0

    def perf_counter(self):
        self.now += self.TICK
        return self.now


ESTIMATE_TICKS = 40     # the budgeted estimates' budget, in readings of the shared clock
ESTIMATOR_CLASSES, ESTIMATOR_WEIGHTS = zip(*[
    ('good_measured', 0.26), ('good_command', 0.04), ('command_jump', 0.04),
    ('infeasible_command', 0.04), ('good_forces', 0.08), ('tare', 0.05), ('far_measured', 0.05),
    ('lagging_measured', 0.04), ('bad_measured', 0.05), ('bad_measured_names', 0.05),
    ('bad_command', 0.05), ('bad_command_names', 0.05), ('bad_forces', 0.05),
    ('absurd_forces', 0.06), ('bad_stamp', 0.05), ('bad_parameter', 0.04)])
MEASUREMENTS = ('good_measured', 'far_measured', 'lagging_measured')
ESTIMATES = set(outputs('estimator_node')) - {DIAGNOSTICS.name}
MODULI = 'body_modulus/estimated'      # with plausible, consistent, moduli-fitted estimates
# Absurd measured rod forces (N): every one beyond max_rod_force (30 N) or, pushing, beyond the
# rods' buckling load in the channel (24.8 N).
ABSURD_FORCES = [1e300, -1e300, 1e6, -1e6, 1e4, -100.0, 30.5, -24.9, 1e20, -5e3]


@pytest.mark.parametrize('budget', ['unbudgeted', 'budgeted'])
def test_estimator_core_fuzz(budget, monkeypatch):
    """Bad inputs, failed and implausible estimates change no later estimate (quick)."""
    fuzz_estimator_core(monkeypatch, budget, steps=200, seed=SEED + 2)


@pytest.mark.slow
@pytest.mark.parametrize('budget', ['unbudgeted', 'budgeted'])
def test_estimator_core_fuzz_long(budget, monkeypatch):
    """Bad inputs, failed and implausible estimates change no later estimate (long)."""
    fuzz_estimator_core(monkeypatch, budget, steps=2500, seed=SEED)


def fuzz_estimator_core(monkeypatch, budget, steps, seed):
    """
    Fuzz three estimator cores; every good estimate must be the same, bitwise, in each.

    The fuzzed core gets every input. Its twin gets the good ones: every command, rod-force
    message, tare request and measurement of the good classes (none of which is rejected),
    whatever became of it in the fuzzed core; after each good-class measurement both return
    alike and publish the same estimate and sensed state. The answered core gets what the
    fuzzed core answered: the good commands, rod forces and tare requests, and only the
    measurements the fuzzed core answered with a good estimate (published with an OK status, or
    a WARN that it is inconsistent), so no failed estimate, no implausible one and nothing
    rejected; it publishes the same estimate
    and sensed state for each of those.
    Measurements far from any equilibrium (``far_measured``), of another command's shape
    (``lagging_measured``), command jumps, commands without an equilibrium, rod forces of
    another load and tares on a loaded tip make estimates fail or come out implausible.
    ``budget`` 'budgeted': a budget of 3 readings of ``SolverClock`` cuts solves short, one of
    ``ESTIMATE_TICKS`` estimates.
    """
    from rdsr_model.cores.estimator_core import EstimatorCore
    from rdsr_model.gvs import solver as solver_module
    from rdsr_model.gvs.sampling import sensor_lengths
    from rdsr_model.gvs.scene import Scene
    from rdsr_model.gvs.solver import OUT_OF_TIME, StaticsSolver
    from rdsr_model.gvs.statics import StaticsProblem

    factory = msgs.MessageFactory.for_typestore(get_typestore(Stores.ROS2_JAZZY))
    rng = np.random.default_rng(seed)
    params = {'gravity_enabled': True, 'diagnostics_period': 0.0, 'solve_time_budget': 0.0,
              'estimate_time_budget': 0.0}
    counts, outcomes = Counter(), Counter()
    if budget == 'budgeted':        # the solves' and the estimates' budgets, on one clock
        from rdsr_model.inverse import tip_load
        solver_clock = SolverClock()
        monkeypatch.setattr(solver_module, 'time', solver_clock)
        monkeypatch.setattr(tip_load, 'time', solver_clock)
        params['solve_time_budget'] = 3 * SolverClock.TICK
        params['estimate_time_budget'] = ESTIMATE_TICKS * SolverClock.TICK
        solve = StaticsSolver.solve

        def counted(solver, *args, **kwargs):
            result = solve(solver, *args, **kwargs)
            outcomes['solves cut short'] += result.reason.startswith(OUT_OF_TIME)
            return result

        monkeypatch.setattr(StaticsSolver, 'solve', counted)
    names = ('fuzzed', 'twin', 'answered')
    outs = {name: Outputs() for name in names}
    cores = {name: EstimatorCore(factory, outs[name], params) for name in names}
    model = cores['twin'].estimator.model
    rods = [rod.name for rod in model.rods]
    sensors = [s.name for s in model.sensors]
    sensor_rest = model.sensor_rest_lengths
    rod_rest = model.rod_paths.rest
    commands = [np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340]),
                np.array([0.152, 0.158, 0.181, 0.312, 0.309, 0.338]),
                np.array([0.153, 0.157, 0.183, 0.307, 0.313, 0.337])]
    truths = []         # per command: (sensor lengths, rod forces) under three tip forces
    for command in commands:
        truths.append([])
        for force in ([0, 0, 0], [0.5, 1.0, -0.5], [-0.3, 0.2, 1.5]):
            problem = StaticsProblem(model, Scene(gravity=[9.81, 0, 0],
                                                  tip_wrench=np.r_[force, 0, 0, 0]))
            result = StaticsSolver(problem).solve(command).require()
            truths[-1].append((sensor_lengths(model, result.q), result.rod_forces))
    current, load = 0, 0     # the command the cores have, the tip force on the robot
    clock = 10 * S

    def state(stamp, names, **fields):
        return msgs.joint_state(factory, stamp, names, **fields)

    def bad_values(values, rest):
        out = np.array(values, dtype=float)
        i = rng.integers(out.size)
        out[i] = rng.choice([np.nan, np.inf, -np.inf, 1e300, -1e300, 0.0, -0.1, 0.3 * rest[i],
                             2.1 * rest[i]])
        return out

    def bad_names(names, values):
        names, values = list(names), list(values)
        case = rng.integers(4)
        if case == 0:
            names[rng.integers(len(names))] = str(rng.choice(['rod_7', 'S19', '', 's1']))
        elif case == 1:
            i, j = rng.choice(len(names), 2, replace=False)
            names[i] = names[j]
        elif case == 2:
            names, values = [], []
        else:
            values = values[:-1]
        return names, np.array(values, dtype=float)

    def outcome(ok, items):
        """
        Say what the fuzzed core made of a measurement: answered, implausible or failed.

        Answered: a good estimate, OK or with a WARN that the model does not fit the data
        within the noise (inconsistent: a good fit all the same, warm-started from).
        """
        said = statuses(items)
        outcomes['out of time'] += any(OUT_OF_TIME in message for _, message in said)
        outcomes['estimate cut short'] += any('of the estimate' in m for _, m in said)
        outcomes['tare not taken'] += any('the tare is not taken' in m for _, m in said)
        if not ok:
            assert [t for t, _, _ in items] == ['/diagnostics'], items
            if said == [(msgs.WARN, 'no rod_lengths command yet: nothing to estimate')]:
                return 'no command'
            assert diagnosed(items, 'estimate', [msgs.ERROR]), said
            return 'failed'
        topics = {t for t, _, _ in items}
        assert topics - {MODULI} == ESTIMATES - {MODULI} | {DIAGNOSTICS.name}, items
        misfit = said[-1][0] == msgs.WARN and said[-1][1].startswith(
            ('estimate inconsistent', 'estimate implausible'))
        if misfit:                  # moduli of a model that fits only
            assert MODULI not in topics, said
        elif said[-1][0] == msgs.OK and '(' not in said[-1][1]:   # nothing skipped
            assert MODULI in topics, said
        if said[-1][0] == msgs.OK:
            return 'answered'
        if said[-1][0] == msgs.WARN and said[-1][1].startswith('estimate inconsistent'):
            outcomes['inconsistent'] += 1
            return 'answered'
        assert said[-1][0] == msgs.WARN and said[-1][1].startswith('estimate implausible'), said
        return 'implausible'

    def give(handler, msg, to=names):
        """Give a good input to cores (all by default); assert they take it alike."""
        got = [getattr(cores[n], handler)(msg) for n in to]
        items = [outs[n].take() for n in to]
        assert all(g == got[0] for g in got), (handler, got)
        return got[0], items

    last = 'answered'
    for step in range(steps):
        clock += int(rng.integers(1, 20)) * MS
        kind = str(rng.choice(ESTIMATOR_CLASSES, p=ESTIMATOR_WEIGHTS))
        counts[kind] += 1
        if kind == 'command_jump':
            current = (current + 1 + int(rng.integers(len(commands) - 1))) % len(commands)
        if rng.random() < 0.03:
            load = int(rng.integers(3))
        if kind == 'tare' and rng.random() < 0.75:
            load = 0        # the tip unloaded for the tare (else the rod forces refuse it)
        command = commands[current]
        lengths, forces = truths[current][load]
        measured = lengths + 1e-4 * rng.standard_normal(lengths.size)
        if kind == 'far_measured':        # within the plausible lengths, far from any shape
            measured = np.clip(measured + rng.uniform(-0.005, 0.005, lengths.size),
                               0.6 * sensor_rest, 1.8 * sensor_rest)
        elif kind == 'lagging_measured':   # the shape of another command
            other = (current + 1 + int(rng.integers(len(commands) - 1))) % len(commands)
            measured = truths[other][rng.integers(3)][0] + 1e-4 * rng.standard_normal(18)
        if kind in MEASUREMENTS:
            if kind == 'good_measured' and rng.random() < 0.5:  # with the rod forces, as a rate
                assert give('on_rod_forces', state(clock, rods, effort=forces))[0]
            msg = state(clock, sensors, position=measured)
            ok, items = give('on_measured', msg, ('fuzzed', 'twin'))
            assert answers_of(items[0]) == answers_of(items[1]), (step, kind)
            now = outcome(ok, items[0])
            outcomes[now] += 1
            if now == 'answered':
                ok, answered = give('on_measured', msg, ['answered'])
                assert ok and answers_of(answered[0]) == answers_of(items[0]), (step, kind, last)
                outcomes['answered after a failure'] += last != 'answered'
            if now != 'no command':
                last = now
            continue
        if kind in ('good_command', 'command_jump'):
            assert give('on_rod_lengths', state(clock, rods, position=command))[0], step
            continue
        if kind == 'infeasible_command':   # accepted; no equilibrium: the estimates fail
            factors = INFEASIBLE[rng.integers(len(INFEASIBLE))]
            assert give('on_rod_lengths', state(clock, rods, position=rod_rest * factors))[0]
            continue
        if kind == 'good_forces':
            assert give('on_rod_forces', state(clock, rods, effort=forces))[0], step
            continue
        if kind == 'tare':
            give('on_tare', factory.new('std_msgs/msg/Empty'))
            continue
        core = cores['fuzzed']
        if kind == 'bad_parameter':
            name, value = [('sensor_noise', 0.0), ('estimate', 'torque'), ('strains', 'auto'),
                           ('prior_std', float('nan')), ('tip_frame', 'base_link'),
                           ('min_length_ratio', 2.0), ('no_such', 1),
                           ('max_rod_force', 0.0)][rng.integers(8)]
            before = dict(core.params)
            ok, reason = core.set_parameters({name: value})
            assert not ok and name in reason and core.params == before, (name, reason)
            continue
        fragment = 'rejected'
        if kind == 'bad_measured':
            msg, handler = state(clock, sensors, position=bad_values(measured, sensor_rest)), \
                'on_measured'
        elif kind == 'bad_measured_names':
            names_, values = bad_names(sensors, measured)
            msg, handler = state(clock, names_, position=values), 'on_measured'
        elif kind == 'bad_command':
            msg, handler = state(clock, rods, position=bad_values(command, rod_rest)), \
                'on_rod_lengths'
        elif kind == 'bad_command_names':
            names_, values = bad_names(rods, command)
            msg, handler = state(clock, names_, position=values), 'on_rod_lengths'
        elif kind == 'bad_forces':
            names_, values = bad_names(rods, forces)
            msg, handler = state(clock, names_, effort=values), 'on_rod_forces'
        elif kind == 'absurd_forces':
            values = np.array(forces)
            i = int(rng.integers(values.size))
            values[i] = rng.choice(ABSURD_FORCES)
            msg, handler = state(clock, rods, effort=values), 'on_rod_forces'
            fragment = f'rod_forces/measured rejected: effort[{rods[i]}]: '
        else:
            msg = state(clock, sensors, position=measured)
            set_stamp(msg, *BAD_STAMPS[rng.integers(len(BAD_STAMPS))])
            handler = 'on_measured'
        ok = getattr(core, handler)(msg)
        items = outs['fuzzed'].take()
        assert not ok, (kind, msg)
        assert [t for t, _, _ in items] == ['/diagnostics'], (kind, items)
        assert diagnosed(items, fragment, [msgs.ERROR]), (kind, statuses(items))
        if kind == 'absurd_forces':
            assert 'plausible range' in core.last_error and '\n' not in core.last_error
    assert set(counts) == set(ESTIMATOR_CLASSES) and min(counts.values()) >= 5, counts
    assert cores['twin'].estimated > steps // 12, outcomes
    # The failures the fuzz is for: estimates failed and implausible, good ones after them.
    assert min(outcomes[o] for o in ('failed', 'implausible', 'answered after a failure',
                                     'tare not taken')) >= 2, outcomes
    assert budget == 'unbudgeted' or outcomes['solves cut short'] >= 10, outcomes
    assert budget == 'unbudgeted' or outcomes['estimate cut short'] >= 1, outcomes


def answers_of(items):
    """
    Return the numbers of every estimator output but the status: estimate and sensed state.

    The fuzz measures every sensor, so no residual is NaN (NaN would never compare equal).
    """
    return {topic: numbers for topic, _, numbers in items if topic in ESTIMATES}


# -- the simulated robot's core ---------------------------------------------------


class SimInputs:
    """
    Generates sim-core inputs: (class, handler, message, good).

    The handler is 'on_rod_lengths', 'on_tip_wrench', 'set_parameters' or 'tick'; a good
    input goes to the twin too, a bad one must be refused with a reason.
    """

    def __init__(self, factory, rng, rest):
        self.f, self.rng, self.rest = factory, rng, rest
        self.clock = 0

    def command(self, lengths, names=RODS, stamp=None):
        return msgs.joint_state(self.f, self.clock if stamp is None else stamp, names,
                                position=np.asarray(lengths, dtype=float))

    def wrench(self, frame, values):
        return msgs.wrench_stamped(self.f, self.clock, frame, values)

    def next(self):
        rng = self.rng
        kind = CLASSES_SIM[rng.choice(len(CLASSES_SIM), p=WEIGHTS_SIM)]
        lengths = self.rest * (1.0 + rng.uniform(-0.03, 0.03, 6))
        if kind == 'tick':
            self.clock += int(rng.integers(1, 8)) * MS
            return kind, 'tick', self.clock, True
        if kind == 'good_command':
            order = rng.permutation(6)
            return kind, ROD, self.command(lengths[order], [RODS[i] for i in order]), True
        if kind == 'good_wrench':
            return kind, LOAD, self.wrench('base_link', rng.uniform(-1.0, 1.0, 6)
                                           * [1.5, 1.5, 1.5, 0.0, 0.0, 0.0]), True
        if kind == 'good_parameter':
            name, value = GOOD_SIM_PARAMETERS[rng.integers(len(GOOD_SIM_PARAMETERS))]
            return kind, 'set_parameters', {name: value}, True
        if kind == 'bad_command':
            case = rng.integers(4)
            if case == 0:
                lengths[rng.integers(6)] = rng.choice([np.nan, np.inf, -np.inf, 1e308, 0.0,
                                                       -0.1, 10.0])
                return kind, ROD, self.command(lengths), False
            if case == 1:
                names = list(RODS)
                names[rng.integers(6)] = str(rng.choice(['rod_7', '', 'ROD_1']))
                return kind, ROD, self.command(lengths, names), False
            if case == 2:
                return kind, ROD, self.command(lengths[:int(rng.integers(0, 6))],
                                               RODS[:5]), False
            sec, nanosec = BAD_STAMPS[rng.integers(len(BAD_STAMPS))]
            return kind, ROD, set_stamp(self.command(lengths), sec, nanosec), False
        if kind == 'bad_wrench':
            case = rng.integers(3)
            values = rng.uniform(-1.0, 1.0, 6) * [1.5, 1.5, 1.5, 0.0, 0.0, 0.0]
            if case == 0:
                values[rng.integers(3)] = rng.choice([np.nan, np.inf, 1e308, 1e6])
                return kind, LOAD, self.wrench('base_link', values), False
            if case == 1:
                frame = str(rng.choice(['', 'rdsr_tip', 'world', 'base_link ']))
                return kind, LOAD, self.wrench(frame, values), False
            sec, nanosec = BAD_STAMPS[rng.integers(len(BAD_STAMPS))]
            return kind, LOAD, set_stamp(self.wrench('base_link', values), sec, nanosec), False
        if kind == 'bad_tick':
            return kind, 'tick', int(rng.choice([-1, 2**63, msgs.STAMP_RANGE[1] + 1])), False
        name, value = BAD_SIM_PARAMETERS[rng.integers(len(BAD_SIM_PARAMETERS))]
        return kind, 'set_parameters', {name: value}, False


CLASSES_SIM, WEIGHTS_SIM = zip(*[
    ('tick', 0.45), ('good_command', 0.10), ('good_wrench', 0.05), ('good_parameter', 0.03),
    ('bad_command', 0.15), ('bad_wrench', 0.10), ('bad_tick', 0.04), ('bad_parameter', 0.08)])
WEIGHTS_SIM = np.array(WEIGHTS_SIM) / sum(WEIGHTS_SIM)
GOOD_SIM_PARAMETERS = [('camera_rate', 50.0), ('camera_rate', 200.0), ('voltage_noise', 1e-3),
                       ('rod_force_rate', 100.0), ('camera_noise', 2e-4)]
BAD_SIM_PARAMETERS = [('modulus_scale', 1.3), ('seed', 4), ('max_rod_speed', 0.1),
                      ('camera_rate', -1.0), ('camera_rate', float('nan')),
                      ('voltage_noise', float('inf')), ('no_such_parameter', 1),
                      ('max_load', -2.0), ('truth_rate', 'fast')]
PUBLISHED = ('daq/voltages', 'tip/ground_truth', 'rod_forces/measured', 'rod_lengths/measured')


@pytest.mark.slow
@pytest.mark.parametrize('factory', factories())
def test_sim_core_fuzz(factory):
    rng = np.random.default_rng(SEED)
    params = {'diagnostics_period': 0.0, 'camera_rate': 100.0, 'rod_force_rate': 200.0,
              'actuation_latency': 0.01}
    outs = {name: Outputs() for name in ('fuzzed', 'twin')}
    cores = {name: SimCore(factory, outs[name], params) for name in outs}
    inputs = SimInputs(factory, rng, cores['fuzzed'].robot.problem.rest_lengths)
    counts, ticks = Counter(), 0
    for burst in range(25):
        for _ in range(60):
            kind, handler, msg, good = inputs.next()
            counts[kind] += 1
            received = inputs.clock
            for name in (outs if good else ('fuzzed',)):
                core, before = cores[name], dict(cores[name].params)
                if handler == 'set_parameters':
                    ok, reason = core.set_parameters(msg)
                    assert ok == good, (kind, msg, reason)
                    assert good or (core.params == before and reason), (kind, msg)
                    continue
                args = (msg, received) if handler == ROD else (msg,)
                ok = getattr(core, handler)(*args)
                if handler == 'tick' and good:
                    assert ok, core.last_error
                    continue
                assert ok == good, (kind, core.last_error)
                if not good:
                    items = outs[name].take()
                    assert [t for t, _, _ in items] == ['/diagnostics'], kind
                    assert statuses(items)[-1][0] == msgs.ERROR, statuses(items)
                    assert core.last_error and '\n' not in core.last_error
            if handler == 'tick' and good:
                ticks += 1
                got = {n: [(t, numbers) for t, _, numbers in outs[n].take() if t in PUBLISHED]
                       for n in outs}
                assert got['fuzzed'] == got['twin'], f'burst {burst}: bad input changed {kind}'
                assert got['fuzzed'] and got['fuzzed'][0][0] == 'daq/voltages'
    assert set(counts) == set(CLASSES_SIM) and min(counts.values()) >= 10, counts
    assert ticks >= 500 and cores['fuzzed'].solves >= 100, (ticks, cores['fuzzed'].solves)
    assert np.array_equal(cores['fuzzed'].state.tip, cores['twin'].state.tip)
