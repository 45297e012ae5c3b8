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

"""rclpy glue shared by the nodes: parameters, publishers, guarded callbacks, spinning."""

from __future__ import annotations

import argparse
import gc
import sys
import time
from typing import Callable

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args

from ..cores.messages import ERROR, MessageFactory
from ..cores.parameters import ParameterSpec
from ..cores.topics import TOPICS, QosProfile, outputs

_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
    list: ParameterType.PARAMETER_DOUBLE_ARRAY,
}


def declare_parameters(node: Node, specs: tuple[ParameterSpec, ...]) -> dict:
    """Declare every parameter with its descriptor and range; returns the values."""
    values = {}
    for spec in specs:
        descriptor = ParameterDescriptor(
            name=spec.name,
            type=_TYPES[type(spec.default)],
            description=spec.description,
            additional_constraints=spec.constraints,
            read_only=spec.read_only,
        )
        if (
            isinstance(spec.default, int)
            and not isinstance(spec.default, bool)
            and spec.low is not None
        ):
            descriptor.integer_range = [
                IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=spec.step)
            ]
        elif isinstance(spec.default, float) and spec.low is not None:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)
            ]
        value = node.declare_parameter(spec.name, spec.default, descriptor).value
        values[spec.name] = list(value) if isinstance(spec.default, list) else value
    return values


class DeclaredParametersNode(Node):
    """A node whose parameter services name the undeclared parameters they refuse."""

    def set_parameters_atomically(self, parameter_list):
        """Set the parameters as rclpy does; an undeclared one is named in the exception."""
        # rclpy's own check exhausts a generator before listing it: "parameter(s): []".
        undeclared = [p.name for p in parameter_list if not self.has_parameter(p.name)]
        if undeclared:
            raise ParameterNotDeclaredException(undeclared)
        return super().set_parameters_atomically(parameter_list)


def attach_core(node: Node, core, specs: tuple[ParameterSpec, ...]) -> None:
    """
    Give ``core`` the node's fully qualified name for its statuses, and its parameter changes.

    Changes of ``specs``' parameters go to ``core.set_parameters``; the others are rclpy's own
    (``use_sim_time``), which rclpy applies.
    """
    core.status.hardware_id = node.get_fully_qualified_name()
    ours = {spec.name for spec in specs}

    def callback(parameters) -> SetParametersResult:
        changes = {
            p.name: (list(p.value) if p.type_ == p.Type.DOUBLE_ARRAY else p.value)
            for p in parameters if p.name in ours
        }
        ok, reason = core.set_parameters(changes) if changes else (True, '')
        return SetParametersResult(successful=ok, reason=reason)

    node.add_on_set_parameters_callback(callback)


def guarded(node: Node, handler: Callable, report: Callable[[int, int, str], None]) -> Callable:
    """Wrap a subscription callback so that no exception escapes into the executor."""

    def callback(*args):
        try:
            handler(*args)
        except Exception as err:  # noqa: B902 - the node must survive any message
            node.get_logger().error(f'unexpected error in {handler.__name__}: {err!r}')
            report(time.time_ns(), ERROR, f'internal error: {err!r}')

    return callback


def qos(profile: QosProfile, depth: int | None = None) -> QoSProfile:
    """Return the rclpy QoS of a topic-table profile (its depth, or ``depth``)."""
    return QoSProfile(
        history=(HistoryPolicy.KEEP_LAST if profile.history == 'keep_last'
                 else HistoryPolicy.KEEP_ALL),
        depth=profile.depth if depth is None else depth,
        reliability=(ReliabilityPolicy.RELIABLE if profile.reliability == 'reliable'
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.VOLATILE if profile.durability == 'volatile'
                    else DurabilityPolicy.TRANSIENT_LOCAL))


def create_publishers(node: Node, factory: MessageFactory, source: str) -> dict:
    """
    Create the publishers of the topics ``source`` publishes (topic table: name, type, QoS).

    ``source`` is the table's name for the node ('model_node'), whatever it is renamed to.
    A topic whose message package is not installed (tf2_msgs, say) is left out, with a warning.
    """
    publishers = {}
    for topic in outputs(source).values():
        if not factory.available(topic.msgtype):
            package = topic.msgtype.split('/')[0]
            node.get_logger().warning(
                f'{package} is not installed: {topic.name} is not published (install '
                f"ros-$ROS_DISTRO-{package.replace('_', '-')})")
            continue
        publishers[topic.name] = node.create_publisher(factory.message_class(topic.msgtype),
                                                       topic.name, qos(topic.qos))
    return publishers


def subscribe(node: Node, factory: MessageFactory, key: str, name: str, callback: Callable,
              depth: int):
    """Subscribe ``name`` as the table's topic ``key`` (its type and QoS), ``depth`` deep."""
    topic = TOPICS[key]
    return node.create_subscription(factory.message_class(topic.msgtype), name, callback,
                                    qos(topic.qos, depth))


# The executors a node can spin with (``--executor``); EventsExecutor is experimental in Jazzy.
EXECUTORS = {
    'single': SingleThreadedExecutor,
    'events': EventsExecutor,
}
DEFAULT_EXECUTOR = 'single'
REFUSED_EXECUTORS = {     # --executor values refused, and why
    'multi': ("'multi' is not offered: a node's callbacks share one solver and cannot run at "
              'once, and the multi-threaded executor lost 40-95 % of the commands at 200-500 Hz '
              "(bench_node_latency.py); use 'single' (the default) or 'events'"),
}
SPIN_WAIT = 1.0    # s: the longest an idle executor waits before checking for shutdown


class _OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit 2."""

    def error(self, message):
        """Print ``prog: error: message`` on one line and exit 2."""
        self.exit(2, f'{self.prog}: error: {message}\n')


def _executor(value: str) -> str:
    """Return an ``--executor`` value; a refused one is an error that says why."""
    if value in REFUSED_EXECUTORS:
        raise argparse.ArgumentTypeError(REFUSED_EXECUTORS[value])
    return value


def node_arguments(prog: str, args: list[str] | None = None) -> argparse.Namespace:
    """
    Parse a node executable's own arguments: those before ``--ros-args`` or after ``--``.

    ``args`` is the whole command line with the program first (``sys.argv`` when None).
    """
    parser = _OneLineParser(prog=prog, description='Run the node; ROS arguments go after '
                            '--ros-args (parameters, remappings).')
    parser.add_argument('--executor', type=_executor, choices=list(EXECUTORS),
                        default=DEFAULT_EXECUTOR,
                        help='the rclpy executor that spins the node (default: %(default)s; '
                        'events is rclpy.experimental.EventsExecutor)')
    return parser.parse_args(remove_ros_args(args)[1:])


def spin_executor(executor: Executor) -> None:
    """Spin ``executor`` until its context shuts down, as ``rclpy.spin`` does."""
    try:
        # A finite wait: Jazzy's EventsExecutor (rclpy 7.1.5 here) runs no callback in spin() or
        # in spin_once() without a timeout.
        while executor.context.ok():
            executor.spin_once(timeout_sec=SPIN_WAIT)
    except ExternalShutdownException:
        pass


def spin(make_node: type[Node], args=None) -> None:
    """
    Run a node until shutdown on its ``--executor`` (Jazzy has no ``with rclpy.init()``).

    ``make_node`` is a node class with its ``NAME``, which errors and log lines carry.
    """
    name = make_node.NAME
    executor_class = EXECUTORS[node_arguments(name, args).executor]
    rclpy.init(args=args)
    get_logger(name).info(
        'loading the model and its compiled kernels (the first start after an install '
        'compiles them: about a minute)')
    started = time.monotonic()
    try:
        node = make_node()
    except (ValueError, OSError, ParameterException, NameValidationException) as err:
        # A bad parameter, name or file given at start-up: one line, exit 2.
        print(f'{name}: error: {" ".join(str(err).split())}', file=sys.stderr)
        rclpy.try_shutdown()
        raise SystemExit(2) from None
    node.get_logger().info(f'ready in {time.monotonic() - started:.1f} s')
    executor = executor_class()
    # Keep the start-up heap (numpy, numba, rclpy) out of the garbage collector's full
    # passes: they otherwise stall a callback for tens of ms every few hundred messages.
    gc.freeze()
    executor.add_node(node)
    try:
        spin_executor(executor)
    except KeyboardInterrupt:
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
