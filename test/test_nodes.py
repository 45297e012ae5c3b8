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
Integration tests of the model and sensor nodes on real rclpy.

The outer test re-runs this file inside a private network namespace with only
loopback (``unshare -n``) and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, so no DDS
traffic leaves the machine; the inner tests are skipped outside it. It runs once per tier:
the quick tier's inner tests (the model, sensor and inverse nodes against their cores, the
simulated robot and the controller closing the loop), and,
marked slow, the rest.
"""

import os
import shutil
import subprocess
import sys
import threading
import time
from xml.etree import ElementTree

import numpy as np
import pytest

INNER = os.environ.get('RDSR_MODEL_NODE_TEST') == 'inner'
S_COMMAND = [0.150, 0.160, 0.180, 0.310, 0.310, 0.340]
ROD_NAMES = [f'rod_{i}' for i in range(1, 7)]
SENSOR_NAMES = [f'S{i}' for i in range(1, 19)]


def _namespace_problem() -> str | None:
    if shutil.which('unshare') is None or shutil.which('ip') is None:
        return 'unshare or ip (util-linux, iproute2) not installed: cannot isolate DDS traffic'
    if os.geteuid() != 0:
        return 'not root: cannot create a private network namespace to isolate DDS traffic'
    probe = subprocess.run(['unshare', '-n', 'sh', '-c', 'ip link set lo up'], capture_output=True)
    if probe.returncode != 0:
        return f'unshare -n failed ({probe.stderr.decode().strip()}): cannot isolate DDS traffic'
    return None


@pytest.mark.skipif(INNER, reason='this is the inner run')
@pytest.mark.parametrize('selection, count', [
    ('', 11), pytest.param('-m slow', 32, marks=pytest.mark.slow)], ids=['quick', 'slow'])
def test_nodes_in_a_private_network_namespace(tmp_path, selection, count):
    pytest.importorskip('rclpy', reason='rclpy is not installed (pip install .[ros])')
    problem = _namespace_problem()
    if problem:
        pytest.skip(problem)
    env = dict(
        {k: v for k, v in os.environ.items() if k != 'PYTEST_ADDOPTS'},   # colcon test's
        RDSR_MODEL_NODE_TEST='inner',
        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
        ROS_DOMAIN_ID='42',
        PYTHONDONTWRITEBYTECODE='1',
    )
    report = tmp_path / 'inner.xml'
    inner = (
        f'{sys.executable} -m pytest -q -p no:cacheprovider -n 0 {__file__} {selection} '
        f"-k 'not private_network_namespace' --junitxml={report}"
    )
    run = subprocess.run(
        ['unshare', '-n', 'sh', '-c', f'ip link set lo up && exec {inner}'],
        capture_output=True, text=True, env=env, timeout=900,
    )
    assert run.returncode == 0, run.stdout[-6000:] + run.stderr[-3000:]
    suite = ElementTree.parse(report).getroot().find('testsuite')
    counts = {k: int(suite.get(k)) for k in ('tests', 'failures', 'errors', 'skipped')}
    assert counts['tests'] == count, counts
    assert counts['failures'] == counts['errors'] == counts['skipped'] == 0, counts


@pytest.mark.parametrize('argv, executor', [
    (['model_node'], 'single'),
    (['model_node', '--executor', 'events', '--ros-args', '-p', 'strains:=paper'], 'events'),
    (['model_node', '--ros-args', '-r', '__node:=left', '--', '--executor', 'events'], 'events'),
])
def test_the_executor_is_read_from_the_non_ros_arguments(argv, executor):
    pytest.importorskip('rclpy', reason='rclpy is not installed (pip install .[ros])')
    from rdsr_model.nodes.ros_glue import node_arguments
    assert node_arguments('model_node', argv).executor == executor


@pytest.mark.parametrize('argv, named', [
    (['model_node', '--executor', 'static'], '--executor'),
    (['model_node', '--executor'], '--executor'),
    (['model_node', '--executr', 'events'], '--executr'),
])
def test_a_bad_node_argument_is_one_line_and_exit_2(argv, named, capsys):
    pytest.importorskip('rclpy', reason='rclpy is not installed (pip install .[ros])')
    from rdsr_model.nodes.ros_glue import node_arguments
    with pytest.raises(SystemExit) as exit_:
        node_arguments('model_node', argv)
    lines = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and len(lines) == 1 and named in lines[0], lines
    if argv[-1] == 'static':
        assert all(name in lines[0] for name in ('single', 'events')), lines


def test_the_multi_threaded_executor_is_refused_with_the_reason(capsys):
    pytest.importorskip('rclpy', reason='rclpy is not installed (pip install .[ros])')
    from rdsr_model.nodes.ros_glue import node_arguments
    with pytest.raises(SystemExit) as exit_:
        node_arguments('model_node', ['model_node', '--executor', 'multi'])
    lines = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and len(lines) == 1, lines
    assert all(words in lines[0] for words in ('--executor', "'multi' is not offered",
                                               'share one solver', "use 'single'")), lines


if INNER:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import (PoseArray, PoseStamped, PoseWithCovarianceStamped,
                                   WrenchStamped)
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from visualization_msgs.msg import MarkerArray

    from rdsr_model.cores import messages as msgs
    from rdsr_model.cores.model_core import ModelCore
    from rdsr_model.cores.estimator_core import EstimatorCore
    from rdsr_model.nodes.estimator_node import EstimatorNode
    from rdsr_model.nodes.model_node import ModelNode
    from rdsr_model.nodes.sensor_node import SensorNode

    class Probe:
        """A node that publishes inputs and records every output topic."""

        TOPICS = {
            'backbone': PoseArray,
            'tip_pose': PoseStamped,
            'rod_forces': JointState,
            'pss_lengths/predicted': JointState,
            'backbone_markers': MarkerArray,
            '/diagnostics': DiagnosticArray,
            'pss_lengths/measured': JointState,
            'pss_lengths/error': JointState,
            'tip_wrench/estimated': WrenchStamped,
            'tip_wrench/estimated/covariance': Float64MultiArray,
            'backbone/estimated': PoseArray,
            'tip_pose/estimated': PoseWithCovarianceStamped,
            'pss_lengths/residual': JointState,
        }

        def __init__(self):
            self.node = rclpy.create_node('probe')
            self.lock = threading.Lock()
            self.received = {topic: [] for topic in self.TOPICS}
            for topic, kind in self.TOPICS.items():
                self.node.create_subscription(kind, topic, self._recorder(topic), 50)
            self.rods = self.node.create_publisher(JointState, 'rod_lengths', 10)
            self.wrench = self.node.create_publisher(WrenchStamped, 'tip_wrench', 10)
            self.voltages = self.node.create_publisher(Float64MultiArray, 'daq/voltages', 10)
            self.predicted = self.node.create_publisher(JointState, 'pss_lengths/predicted', 10)
            self.measured = self.node.create_publisher(JointState, 'pss_lengths/measured', 10)

        def _recorder(self, topic):
            def record(msg):
                with self.lock:
                    self.received[topic].append(msg)

            return record

        def clear(self):
            with self.lock:
                for items in self.received.values():
                    items.clear()

        def wait(self, predicate, timeout=20.0):
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                with self.lock:
                    if predicate(self.received):
                        return True
                time.sleep(0.01)
            return False

        def wait_for_subscribers(self, timeout=20.0):
            end = time.monotonic() + timeout
            pubs = (self.rods, self.wrench, self.voltages)
            while time.monotonic() < end:
                if all(p.get_subscription_count() > 0 for p in pubs):
                    return
                time.sleep(0.05)
            raise TimeoutError('nodes did not discover the probe')

        def diagnostics(self, name):
            with self.lock:
                return [
                    s
                    for arr in self.received['/diagnostics']
                    for s in arr.status
                    if s.name == name
                ]

    @pytest.fixture(scope='module')
    def system():
        rclpy.init()
        every = [Parameter('marker_period', value=0.0), Parameter('diagnostics_period', value=0.0)]
        unlimited = [Parameter('solve_time_budget', value=0.0)]    # a busy CI fails no solve
        weightless = [Parameter('gravity_enabled', value=False)]   # turned on by a test
        model = ModelNode(parameter_overrides=every + unlimited + weightless)
        sensor = SensorNode(parameter_overrides=every[1:])
        estimator = EstimatorNode(parameter_overrides=every[1:] + unlimited + [
            Parameter('estimate_time_budget', value=0.0)])
        probe = Probe()
        executor = SingleThreadedExecutor()
        for node in (model, sensor, estimator, probe.node):
            executor.add_node(node)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        probe.wait_for_subscribers()
        yield model, sensor, probe
        executor.shutdown()
        for node in (model, sensor, estimator, probe.node):
            node.destroy_node()
        rclpy.try_shutdown()
        thread.join(timeout=5)

    FACTORY = None

    def factory():
        global FACTORY
        if FACTORY is None:
            FACTORY = msgs.MessageFactory.for_rclpy()
        return FACTORY

    def command(stamp, lengths=S_COMMAND, names=ROD_NAMES):
        return msgs.joint_state(factory(), stamp, names, position=np.array(lengths, dtype=float))

    def statics_status(probe):
        return probe.diagnostics('rdsr_model: statics')

    def send_and_wait(probe, msg, topic='backbone'):
        probe.clear()
        probe.rods.publish(msg)
        assert probe.wait(lambda r: r[topic] and r['/diagnostics']), f'no {topic} output'

    @pytest.mark.slow
    def test_the_estimator_node_answers_as_its_core(system):
        _, _, probe = system
        stamp = time.time_ns()
        lengths = np.linspace(0.048, 0.052, 18)
        measured = msgs.joint_state(factory(), stamp, SENSOR_NAMES, position=lengths)
        probe.clear()
        probe.rods.publish(command(stamp))
        time.sleep(0.3)
        probe.measured.publish(measured)
        assert probe.wait(lambda r: r['tip_wrench/estimated']
                          and r['tip_wrench/estimated/covariance'] and r['tip_pose/estimated']
                          and r['pss_lengths/residual']), 'no estimate'
        direct = []
        core = EstimatorCore(factory(), lambda t, m: direct.append((t, m)),
                             {'solve_time_budget': 0.0, 'estimate_time_budget': 0.0})
        core.on_rod_lengths(command(stamp))
        assert core.on_measured(measured)
        expected = dict(direct)
        with probe.lock:
            wrench = probe.received['tip_wrench/estimated'][-1]
            covariance = probe.received['tip_wrench/estimated/covariance'][-1]
        assert msgs.stamp_ns(wrench) == stamp and wrench.header.frame_id == 'base_link'
        assert np.allclose(msgs.read_wrench(wrench)[1],
                           msgs.read_wrench(expected['tip_wrench/estimated'])[1], atol=1e-9)
        assert np.allclose(covariance.data,
                           expected['tip_wrench/estimated/covariance'].data, rtol=1e-9)
        with probe.lock:
            tip = probe.received['tip_pose/estimated'][-1]
            residual = probe.received['pss_lengths/residual'][-1]
        assert msgs.stamp_ns(tip) == stamp and tip.header.frame_id == 'base_link'
        assert np.allclose(tip.pose.covariance, expected['tip_pose/estimated'].pose.covariance,
                           rtol=1e-6, atol=1e-15)
        assert np.allclose(residual.position, expected['pss_lengths/residual'].position,
                           atol=1e-9)
        assert probe.diagnostics('rdsr_model: tip load')

    def test_outputs_match_the_core_and_carry_the_command_stamp(system):
        model, _, probe = system
        stamp = time.time_ns()
        probe.wrench.publish(
            msgs.wrench_stamped(factory(), stamp, 'base_link', [1.96, 0, 0, 0, 0, 0])
        )
        time.sleep(0.2)
        # Names matched by name, not order.
        order = [5, 2, 0, 1, 4, 3]
        msg = command(stamp, [S_COMMAND[i] for i in order], [ROD_NAMES[i] for i in order])
        probe.clear()
        probe.rods.publish(msg)
        topics = (
            'backbone',
            'tip_pose',
            'rod_forces',
            'pss_lengths/predicted',
            'backbone_markers',
        )
        assert probe.wait(lambda r: all(r[t] for t in topics))
        direct = []
        core = ModelCore(
            msgs.MessageFactory.for_rclpy(),
            lambda t, m: direct.append((t, m)),
            {'gravity_enabled': False, 'marker_period': 0.0, 'solve_time_budget': 0.0},
        )
        core.on_tip_wrench(
            msgs.wrench_stamped(factory(), stamp, 'base_link', [1.96, 0, 0, 0, 0, 0])
        )
        assert core.on_rod_lengths(msg)
        expected = dict(direct)
        with probe.lock:
            got = {t: probe.received[t][-1] for t in topics}
        for topic in ('backbone', 'tip_pose', 'rod_forces', 'pss_lengths/predicted'):
            header = got[topic].header
            assert header.stamp.sec * 10**9 + header.stamp.nanosec == stamp, topic
        assert got['backbone'].header.frame_id == 'base_link'
        assert len(got['backbone'].poses) == 34
        got_tip = msgs.read_pose(got['tip_pose'].pose)
        assert np.allclose(got_tip, msgs.read_pose(expected['tip_pose'].pose), atol=1e-9)
        for a, b in zip(got['backbone'].poses, expected['backbone'].poses):
            assert np.allclose(msgs.read_pose(a), msgs.read_pose(b), atol=1e-9)
        assert list(got['rod_forces'].name) == ROD_NAMES
        assert np.allclose(got['rod_forces'].effort, expected['rod_forces'].effort, atol=1e-7)
        assert list(got['pss_lengths/predicted'].name) == SENSOR_NAMES
        assert np.allclose(
            got['pss_lengths/predicted'].position, expected['pss_lengths/predicted'].position
        )
        markers = got['backbone_markers'].markers
        assert [m.ns for m in markers] == ['backbone', 'pss'] and len(markers[1].points) == 36
        status = statics_status(probe)[-1]
        assert msgs.diagnostic_level(status) == msgs.OK and status.hardware_id == '/model_node'
        values = {kv.key: kv.value for kv in status.values}
        assert values['converged'] == 'True' and values['load'] == 'base'

    @pytest.mark.slow
    def test_gravity_parameter_changes_the_shape(system):
        model, _, probe = system
        client = AsyncParameterClient(probe.node, 'model_node')
        assert client.wait_for_services(timeout_sec=10.0)
        send_and_wait(probe, command(time.time_ns()), 'tip_pose')
        before = msgs.read_pose(probe.received['tip_pose'][-1].pose)
        future = client.set_parameters([Parameter('gravity_enabled', value=True)])
        assert _wait_future(future).results[0].successful
        send_and_wait(probe, command(time.time_ns()), 'tip_pose')
        after = msgs.read_pose(probe.received['tip_pose'][-1].pose)
        assert np.linalg.norm(after[:3, 3] - before[:3, 3]) > 1e-4

    @pytest.mark.slow
    def test_rclpy_s_own_parameters_are_left_to_rclpy(system):
        """use_sim_time is no parameter of the core's: the node lets rclpy set it."""
        model, _, probe = system
        client = AsyncParameterClient(probe.node, 'model_node')
        assert client.wait_for_services(timeout_sec=10.0)
        for value in (True, False):
            result = _wait_future(client.set_parameters([Parameter('use_sim_time', value=value)]))
            assert result.results[0].successful, result.results[0].reason
            assert model.get_parameter('use_sim_time').value is value
        bad = _wait_future(client.set_parameters([Parameter('queue_depth', value=0)]))
        assert not bad.results[0].successful and 'queue_depth' in bad.results[0].reason

    @pytest.mark.slow
    def test_the_bundled_parameters_reach_a_node_in_a_namespace(tmp_path):
        """The file's sections are /**/node: a node launched in a namespace reads its own."""
        from support import CONFIG
        changed = tmp_path / 'params.yaml'      # the bundled file, one value off its default
        changed.write_text((CONFIG / 'params.yaml').read_text().replace(
            'gravity_enabled: true', 'gravity_enabled: false', 1))
        context = rclpy.Context()
        rclpy.init(args=['--ros-args', '-r', '__ns:=/robot', '--params-file', str(changed)],
                   context=context)
        try:
            node = ModelNode(context=context)
            assert node.get_fully_qualified_name() == '/robot/model_node'
            assert node.get_parameter('gravity_enabled').value is False    # its default: True
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)

    def _wait_future(future, timeout=10.0):
        end = time.monotonic() + timeout
        while not future.done() and time.monotonic() < end:
            time.sleep(0.01)
        assert future.done(), 'parameter service did not answer'
        return future.result()

    @pytest.mark.slow
    @pytest.mark.parametrize(
        'name, value, reason',
        [
            ('bending_order', 99, None),  # outside the descriptor's range
            ('robot_description', '/nonexistent.yaml', 'cannot read'),
            ('zanna_order', 3, None),
            ('solver_tolerance', 1.0, None),
            ('no_such_parameter', 1, "['no_such_parameter']"),
            ('gravity', [1e308, 0.0, 0.0], 'gravity'),
            ('base_frame', '', 'base_frame: must not be empty'),
            ('tip_frame', 'base_link', 'the two must differ'),
        ],
    )
    def test_invalid_parameters_are_rejected(system, name, value, reason):
        _, _, probe = system
        client = AsyncParameterClient(probe.node, 'model_node')
        assert client.wait_for_services(timeout_sec=10.0)
        result = _wait_future(client.set_parameters([Parameter(name, value=value)])).results[0]
        assert not result.successful
        if reason:
            assert reason in result.reason
        send_and_wait(probe, command(time.time_ns()))  # still serving

    @pytest.mark.slow
    @pytest.mark.parametrize('node, override', [
        ('model_node', 'bending_order:=99'),                      # outside the range
        ('model_node', 'robot_description:=/nonexistent.yaml'),   # the core refuses it
        ('sensor_node', 'calibration:=/nonexistent.yaml'),
    ])
    def test_bad_start_up_parameter_is_one_line_and_exit_2(node, override):
        run = subprocess.run(
            [sys.executable, '-m', f'rdsr_model.nodes.{node}', '--ros-args', '-p', override],
            capture_output=True, text=True, timeout=120)
        assert run.returncode == 2, run.stderr[-2000:]
        lines = [line for line in run.stderr.strip().splitlines()
                 if not line.startswith('[INFO]')]     # the start-up log line
        assert len(lines) == 1 and override.split(':=')[0] in lines[0], run.stderr[-2000:]
        assert lines[0].startswith(f'{node}: error: '), lines[0]

    @pytest.mark.slow
    def test_a_renamed_node_still_publishes_every_output():
        node = ModelNode(cli_args=['--ros-args', '-r', '__node:=left_model'])
        try:
            assert node.get_name() == 'left_model'
            assert node.core.status.hardware_id == '/left_model'    # its statuses' owner
            assert sorted(node._outputs) == sorted(
                ['backbone', 'tip_pose', 'rod_forces', 'pss_lengths/predicted',
                 'backbone_markers', '/diagnostics'])
        finally:
            node.destroy_node()

    @pytest.mark.slow
    def test_dof_order_change_rebuilds_the_model(system):
        model, _, probe = system
        client = AsyncParameterClient(probe.node, 'model_node')
        assert client.wait_for_services(timeout_sec=10.0)
        assert (
            _wait_future(client.set_parameters([Parameter('strains', value='custom'),
                                                Parameter('bending_order', value=5)]))
            .results[0]
            .successful
        )
        assert model.core.estimator.model.dof == 2 * (2 * 6 + 1)
        send_and_wait(probe, command(time.time_ns()))
        assert (
            _wait_future(client.set_parameters([Parameter('bending_order', value=3)]))
            .results[0]
            .successful
        )
        send_and_wait(probe, command(time.time_ns()))

    @pytest.mark.slow
    @pytest.mark.parametrize(
        'case',
        [
            'nan',
            'wrong_size',
            'unknown_name',
            'missing_name',
            'negative',
            'absurd',
            'solver_failure',
        ],
    )
    def test_bad_commands_publish_no_shape_and_the_node_carries_on(system, case):
        model, _, probe = system
        send_and_wait(probe, command(time.time_ns()))
        lengths, names = list(S_COMMAND), list(ROD_NAMES)
        msg = None
        if case == 'nan':
            lengths[2] = float('nan')
        elif case == 'wrong_size':
            msg = command(time.time_ns())
            msg.position = lengths[:4]
        elif case == 'unknown_name':
            names[3] = 'rod_9'
        elif case == 'missing_name':
            lengths, names = lengths[:5], names[:5]
        elif case == 'negative':
            lengths[0] = -0.1
        elif case == 'absurd':
            lengths[4] = 5.0
        if case == 'solver_failure':
            model.core.set_parameters({'max_iterations': 1, 'warm_start': False})
            lengths = [0.32, 0.09, 0.09, 0.66, 0.17, 0.17]   # no branch from rest reaches it
        msg = msg or command(time.time_ns(), lengths, names)
        probe.clear()
        probe.rods.publish(msg)
        assert probe.wait(lambda r: r['/diagnostics'])
        time.sleep(0.2)
        assert not probe.received['backbone'], 'a shape was published for a bad command'
        status = statics_status(probe)[-1]
        assert msgs.diagnostic_level(status) == msgs.ERROR
        assert model.core.last_good is not None
        if case == 'solver_failure':
            assert 'solver failed' in status.message
            model.core.set_parameters({'max_iterations': 40, 'warm_start': True})
        send_and_wait(probe, command(time.time_ns()))  # still serving

    @pytest.mark.slow
    def test_stale_and_foreign_frame_loads_are_reported(system):
        _, _, probe = system
        probe.wrench.publish(
            msgs.wrench_stamped(factory(), time.time_ns(), 'camera_link', [1, 0, 0, 0, 0, 0])
        )
        assert probe.wait(
            lambda r: any('camera_link' in s.message for a in r['/diagnostics'] for s in a.status)
        )
        old = time.time_ns() - 10**10
        probe.wrench.publish(msgs.wrench_stamped(factory(), old, 'base_link', [1, 0, 0, 0, 0, 0]))
        time.sleep(0.2)
        send_and_wait(probe, command(time.time_ns()))
        status = statics_status(probe)[-1]
        assert msgs.diagnostic_level(status) == msgs.WARN
        assert {kv.key: kv.value for kv in status.values}['load'] == 'stale'

    def test_sensor_node_measures_pairs_and_reports(system):
        _, sensor, probe = system
        calibration = sensor.core.calibration
        lengths = np.linspace(0.048, 0.052, 18)
        probe.clear()
        probe.voltages.publish(msgs.float_array(factory(), calibration.voltages_for(lengths)))
        assert probe.wait(lambda r: r['pss_lengths/measured'])
        measured = probe.received['pss_lengths/measured'][-1]
        assert list(measured.name) == SENSOR_NAMES
        assert np.allclose(measured.position, lengths, atol=1e-12)
        stamp = measured.header.stamp.sec * 10**9 + measured.header.stamp.nanosec
        predicted = lengths + 1e-3
        ours = stamp + 1_000_000

        def our_error(received):
            return [
                m
                for m in received['pss_lengths/error']
                if m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == ours
            ]

        probe.predicted.publish(
            msgs.joint_state(factory(), ours, SENSOR_NAMES, position=predicted)
        )
        time.sleep(0.1)
        probe.voltages.publish(msgs.float_array(factory(), calibration.voltages_for(lengths)))
        assert probe.wait(our_error)
        assert np.allclose(our_error(probe.received)[-1].position, -1e-3, atol=1e-12)
        assert probe.wait(lambda r: any(s.name == 'rdsr_model: sensors' and s.message == 'paired'
                                        for a in r['/diagnostics'] for s in a.status))
        status = [s for s in probe.diagnostics('rdsr_model: sensors') if s.message == 'paired'][-1]
        values = {kv.key: kv.value for kv in status.values}
        assert float(values['S1 rmse_mm']) > 0.0

    @pytest.mark.slow
    @pytest.mark.parametrize('data', [[1.0] * 5, [float('nan')] * 18, [7.0] * 18])
    def test_bad_voltages_are_reported_and_the_sensor_node_carries_on(system, data):
        _, sensor, probe = system
        probe.clear()
        probe.voltages.publish(msgs.float_array(factory(), data))
        assert probe.wait(
            lambda r: any(
                msgs.diagnostic_level(s) == msgs.ERROR
                for a in r['/diagnostics']
                for s in a.status
                if s.name == 'rdsr_model: sensors'
            )
        )
        assert not probe.received['pss_lengths/measured']
        good = sensor.core.calibration.voltages_for(np.full(18, 0.05))
        probe.voltages.publish(msgs.float_array(factory(), good))
        assert probe.wait(lambda r: r['pss_lengths/measured'])

    @pytest.mark.slow
    def test_a_far_future_prediction_does_not_stall_the_pairing(system):
        _, sensor, probe = system
        calibration = sensor.core.calibration
        volts = calibration.voltages_for(np.full(18, 0.05))
        far = (2**31 - 1) * 10**9
        probe.predicted.publish(
            msgs.joint_state(factory(), far, SENSOR_NAMES, position=np.full(18, 0.05))
        )
        time.sleep(0.1)
        for _ in range(3):
            probe.clear()
            stamp = time.time_ns()
            probe.predicted.publish(
                msgs.joint_state(factory(), stamp, SENSOR_NAMES, position=np.full(18, 0.049))
            )
            time.sleep(0.01)
            probe.voltages.publish(msgs.float_array(factory(), volts))
            assert probe.wait(lambda r: any(
                m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == stamp
                for m in r['pss_lengths/error']))
        assert len(sensor.core.pending) <= 1

    def test_the_inverse_node_answers_a_target_as_its_core(system):
        from rdsr_model.cores.inverse_core import InverseCore
        from rdsr_model.nodes.inverse_node import InverseNode
        every = [Parameter('diagnostics_period', value=0.0)]
        node, probe = InverseNode(parameter_overrides=every), rclpy.create_node('inverse_probe')
        received, lock = [], threading.Lock()

        def record(msg):
            with lock:
                received.append(msg)

        probe.create_subscription(JointState, 'rod_lengths/target', record, 10)
        targets = probe.create_publisher(PoseStamped, 'tip_pose/target', 10)
        executor = SingleThreadedExecutor()
        for each in (node, probe):
            executor.add_node(each)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        try:
            goal = np.eye(4)
            goal[:3, 3] = [0.31, 0.04, -0.05]
            msg = msgs.pose_stamped(factory(), time.time_ns(), 'base_link', goal)
            end = time.monotonic() + 20.0
            while targets.get_subscription_count() == 0 and time.monotonic() < end:
                time.sleep(0.05)
            targets.publish(msg)
            end = time.monotonic() + 20.0
            while not received and time.monotonic() < end:
                time.sleep(0.01)
            assert received, 'no rod_lengths/target'
            direct = []
            assert InverseCore(factory(), lambda t, m: direct.append((t, m)), {}).on_target(msg)
            assert msgs.stamp_ns(received[0]) == msgs.stamp_ns(msg)
            assert np.array_equal(msgs.values_by_name(received[0], ROD_NAMES),
                                  msgs.values_by_name(direct[0][1], ROD_NAMES))
        finally:
            executor.shutdown()
            for each in (node, probe):
                each.destroy_node()
            thread.join(timeout=5)

    def test_the_simulated_robot_and_the_controller_close_the_loop_live():
        """sim_node, sensor, estimator and controller in a namespace: the tip comes to a target."""
        from geometry_msgs.msg import PointStamped
        from rdsr_model.nodes.controller_node import ControllerNode
        from rdsr_model.nodes.sim_node import SimNode
        space = {'namespace': '/loop'}
        nodes = [SimNode(**space, parameter_overrides=[
                     Parameter('daq_rate', value=50.0), Parameter('truth_rate', value=0.0),
                     Parameter('camera_rate', value=10.0)]),
                 SensorNode(**space),
                 EstimatorNode(**space, parameter_overrides=[
                     Parameter('publish_tf', value=False),
                     Parameter('estimate_time_budget', value=0.0)]),
                 ControllerNode(**space, parameter_overrides=[
                     Parameter('feedback_timeout', value=0.5)])]
        probe = rclpy.create_node('loop_probe', namespace='/loop')
        truths, lock = [], threading.Lock()

        def record(msg):
            with lock:
                truths.append([msg.point.x, msg.point.y, msg.point.z])

        probe.create_subscription(PointStamped, 'tip/ground_truth', record, 10)
        targets = probe.create_publisher(PoseStamped, 'tip_pose/target', 10)
        executor = SingleThreadedExecutor()
        for each in nodes + [probe]:
            executor.add_node(each)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        try:
            goal = np.eye(4)
            goal[:3, 3] = [0.31, 0.03, 0.02]
            end = time.monotonic() + 20.0
            while targets.get_subscription_count() == 0 and time.monotonic() < end:
                time.sleep(0.05)
            targets.publish(msgs.pose_stamped(factory(), time.time_ns(), 'base_link', goal))
            end, errors = time.monotonic() + 30.0, []
            while time.monotonic() < end:
                time.sleep(0.2)
                with lock:
                    errors = [np.linalg.norm(np.array(t) - goal[:3, 3]) for t in truths[-3:]]
                if len(errors) == 3 and max(errors) < 1e-3:
                    break
            assert len(errors) == 3 and max(errors) < 1e-3, errors
            # The truth is built at start: a live change of its modulus is refused, with why.
            ok, reason = nodes[0].core.set_parameters({'modulus_scale': 1.0})
            assert not ok and 'restart' in reason
        finally:
            executor.shutdown()
            for each in nodes + [probe]:
                each.destroy_node()
            thread.join(timeout=5)

    @pytest.mark.slow
    @pytest.mark.parametrize('executor', ['single', 'events'])
    def test_the_model_node_answers_a_command_under_each_executor(system, executor):
        # The node executable in its own process, in a namespace of its own: no cross-talk
        # with the module's nodes.
        space = f'/executor_{executor}'
        node = subprocess.Popen(
            [sys.executable, '-m', 'rdsr_model.nodes.model_node', '--executor', executor,
             '--ros-args', '-r', f'__ns:={space}', '-p', 'diagnostics_period:=0.0',
             '-p', 'solve_time_budget:=0.0'],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        probe = rclpy.create_node('executor_probe')
        received, lock = [], threading.Lock()

        def record(msg):
            with lock:
                received.append(msg)

        probe.create_subscription(JointState, f'{space}/pss_lengths/predicted', record, 10)
        rods = probe.create_publisher(JointState, f'{space}/rod_lengths', 10)
        executor_ = SingleThreadedExecutor()
        executor_.add_node(probe)
        thread = threading.Thread(target=executor_.spin, daemon=True)
        thread.start()
        try:
            end = time.monotonic() + 60.0
            while rods.get_subscription_count() == 0 and time.monotonic() < end:
                time.sleep(0.05)
            assert rods.get_subscription_count() > 0, f'no model node under {executor}'
            stamp = time.time_ns()
            end = time.monotonic() + 30.0
            while time.monotonic() < end:     # until the node's publisher has matched too
                rods.publish(command(stamp))
                time.sleep(0.2)
                with lock:
                    if received:
                        break
            with lock:
                assert received, f'no pss_lengths/predicted under {executor}'
                got = received[0]
            direct = []
            core = ModelCore(factory(), lambda t, m: direct.append((t, m)),
                             {'solve_time_budget': 0.0})
            assert core.on_rod_lengths(command(stamp))
            assert msgs.stamp_ns(got) == stamp
            assert np.allclose(got.position, dict(direct)['pss_lengths/predicted'].position)
            node.terminate()              # rclpy's SIGTERM handler: a clean shutdown
            assert node.wait(timeout=20) == 0, node.stderr.read()[-2000:]
        finally:
            if node.poll() is None:
                node.kill()
                node.wait()
            executor_.shutdown()
            probe.destroy_node()
            thread.join(timeout=5)

    @pytest.mark.slow
    def test_a_bad_executor_is_one_line_and_exit_2():
        run = subprocess.run(
            [sys.executable, '-m', 'rdsr_model.nodes.model_node', '--executor', 'static',
             '--ros-args', '-p', 'strains:=paper'],
            capture_output=True, text=True, timeout=120)
        assert run.returncode == 2, run.stderr[-2000:]
        lines = run.stderr.strip().splitlines()
        assert len(lines) == 1 and '--executor' in lines[0] and 'events' in lines[0], lines
