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

"""The simulated robot, the tip controller and the closed loop against a stiffer truth."""

import dataclasses
import math

import numpy as np
import pytest

from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs
from rdsr_model.gvs.model import RobotModel
from rdsr_model.gvs.simulated_robot import ActuatorOptions, SimulatedRobot
from rdsr_model.gvs.strain_presets import PAPER
from rdsr_model.inverse.control import ControllerOptions, TipController, Trajectory
from rdsr_model.inverse.statics import InverseStatics
from rdsr_model.offline.closed_loop import ClosedLoop, LoopOptions, robot_description

HANGING = (9.81, 0.0, 0.0)
MS = 1_000_000


def untimed(**options) -> ControllerOptions:
    """Return options whose inverse never pauses: ticks independent of the machine's speed."""
    return ControllerOptions(solve_budget=math.inf, **options)


@pytest.fixture(scope='module')
def paper_model():
    return RobotModel(PAPER.apply(robot_description()))


def test_the_actuators_take_a_command_after_their_latency_at_their_speed(paper_model):
    robot = SimulatedRobot(paper_model, HANGING, ActuatorOptions(latency=0.02,
                                                                 max_rod_speed=0.01))
    rest = robot.lengths.copy()
    target = rest + np.array([-3e-3, 1e-3, 0, 0, 0, 2e-3])
    robot.command(0, target)
    assert np.array_equal(robot.advance(20 * MS - 1).rod_lengths, rest)   # not yet taken
    state = robot.advance(120 * MS)     # 0.1 s at 0.01 m/s: 1 mm, the 1 mm rod there
    moved = state.rod_lengths - rest
    assert np.allclose(np.abs(moved), np.minimum(np.abs(target - rest), 1e-3 - 1e-11))
    assert np.allclose(robot.advance(400 * MS).rod_lengths, target, atol=1e-15)
    # The statics are solved where the rods are: the same as a fresh solve there.
    fresh = robot.solver.solve(state.rod_lengths).require()
    tip = robot.kinematics.pose_and_jacobian(fresh.q)[0][:3, 3]
    assert np.allclose(state.tip, tip, atol=1e-9) and state.result.converged
    with pytest.raises(ValueError, match='before the last'):
        robot.advance(100 * MS)


def test_the_trajectory_interpolates_and_holds_its_ends():
    path = Trajectory([0, 10 * MS], [[0.3, 0, 0], [0.3, 0.01, 0]])
    assert np.allclose(path.at(5 * MS), [0.3, 0.005, 0])
    assert np.allclose(path.at(-5 * MS), [0.3, 0, 0]) and np.allclose(path.at(1e9), [0.3, 0.01, 0])
    with pytest.raises(ValueError, match='trajectory'):
        Trajectory([10, 0], [[0.3, 0, 0], [0.3, 0, 0]])


def _target(model, rng, wrench=(0, 0, 0)):
    """Return a tip the model reaches under ``wrench`` (N): its tip at a random command."""
    robot = SimulatedRobot(model, HANGING)
    robot.set_tip_wrench(np.r_[wrench, np.zeros(3)])
    robot.command(0, arc_rod_lengths(model, random_arcs(model, rng)))
    return robot.advance(10**10).tip


def test_a_long_solve_pauses_and_holds_then_sends_what_one_solve_sends(paper_model):
    """Past solve_budget a tick holds and says so; the next ticks resume the same solve."""
    target = _target(paper_model, np.random.default_rng(3))
    whole = TipController(InverseStatics(paper_model, HANGING), untimed()).tick(10 * MS, target)
    assert not whole.held
    controller = TipController(InverseStatics(paper_model, HANGING),
                               ControllerOptions(solve_budget=1e-9))   # one step a tick
    for k in range(1, 200):
        step = controller.tick(k * 10 * MS, target)
        if not step.held:
            break
        assert step.lengths is None and 'inverse under way' in step.reason
    assert k > 2 and np.array_equal(step.lengths, whole.lengths), step.reason
    # A far goal: while its solve is paused the sensed error does not wind the correction up.
    assert controller.feedback(k * 10 * MS + 1, step.model_tip) is None
    far = _target(paper_model, np.random.default_rng(4))
    held = controller.tick((k + 1) * 10 * MS, far)
    assert held.held and 'inverse under way' in held.reason
    assert controller.feedback((k + 1) * 10 * MS + 1, step.model_tip) is None   # 'far' off
    assert not controller.correction.any()


def test_the_controller_holds_on_stale_feedback_and_keeps_its_limits(paper_model):
    options = untimed(max_rod_speed=0.01, feedback_timeout=0.05)
    controller = TipController(InverseStatics(paper_model, HANGING), options)
    target = _target(paper_model, np.random.default_rng(3))
    first = controller.tick(10 * MS, target)
    assert not first.held and first.lengths is not None
    # No sensed tip yet: every later tick holds the first command, and says why.
    late = controller.tick(70 * MS, target)
    assert late.held and 'feedback stale' in late.reason
    assert np.array_equal(late.lengths, first.lengths)
    # A sensed tip brings it back; each rod then moves at most max_rod_speed * dt.
    assert controller.feedback(70 * MS, first.model_tip) is None
    commands = [first.lengths]
    for k in range(8, 12):
        step = controller.tick(k * 10 * MS, target)
        assert not step.held, step.reason
        commands.append(step.lengths)
        assert controller.feedback(k * 10 * MS + 1, step.model_tip) is None
        # the model's tip at a cut command (solved warm from the last cut one): a cold solve's
        inverse = controller.inverse
        cold = inverse.solver.solve(step.lengths)
        tip = inverse.kinematics.pose_and_jacobian(cold.require().q)[0][:3, 3]
        assert step.speed_limited and np.linalg.norm(step.model_tip - tip) < 1e-9
    steps = np.abs(np.diff(commands, axis=0))
    assert np.all(steps[1:] <= 0.01 * 0.01 + 1e-15) and np.all(np.isfinite(commands))
    low, high = controller.inverse.low, controller.inverse.high
    assert np.all((np.array(commands) >= low) & (np.array(commands) <= high))


def test_a_goal_out_of_reach_is_solved_again_only_after_the_retry_period(paper_model):
    controller = TipController(InverseStatics(paper_model, HANGING),
                               untimed(retry_period=0.05))
    solves = []
    solve = controller.inverse.solve
    controller.inverse.solve = lambda *a, **k: solves.append(a[0]) or solve(*a, **k)
    far = np.array([0.1, 0.4, 0.0])             # beyond any reach: the nearest point
    for k in range(1, 11):
        step = controller.tick(k * 10 * MS, far)
        assert not step.held and not step.reachable and 'goal unreachable' in step.reason
        assert controller.feedback(k * 10 * MS, step.model_tip) is None
    assert len(solves) == 2                     # at 10 ms, and 50 ms later
    controller.tick(110 * MS, far + [0.0, 0.0, 2e-3])      # moved: at once
    assert len(solves) == 3
    controller.set_tip_wrench(115 * MS, [0.0, 1.0, 0.0, 0.0, 0.0, 0.0])   # a load jump: too
    controller.tick(120 * MS, far + [0.0, 0.0, 2e-3])
    assert len(solves) == 4


def test_a_refused_sensed_tip_changes_nothing(paper_model):
    controller = TipController(InverseStatics(paper_model, HANGING), untimed())
    target = _target(paper_model, np.random.default_rng(4))
    assert 'no command' in controller.feedback(MS, target)
    step = controller.tick(10 * MS, target)
    assert controller.feedback(20 * MS, step.model_tip) is None
    assert controller.feedback(30 * MS, step.model_tip + 0.001) is None
    before = controller.correction.copy()
    assert 'finite' in controller.feedback(40 * MS, [np.nan, 0, 0])
    assert 'not newer' in controller.feedback(30 * MS, step.model_tip)
    assert np.array_equal(controller.correction, before) and controller.sensed_at == 30 * MS


def test_the_load_filter_averages_noise_and_takes_a_new_load_at_once(paper_model):
    controller = TipController(InverseStatics(paper_model, HANGING), untimed())
    rng = np.random.default_rng(6)
    for k in range(200):
        noisy = np.r_[1.0 + 0.1 * rng.standard_normal(3), np.zeros(3)]
        controller.set_tip_wrench(k * 10 * MS, noisy)
    assert np.linalg.norm(controller.load[:3] - 1.0) < 0.05     # one estimate: 0.17 N off
    controller.set_tip_wrench(2010 * MS, [0.0, 2.0, 0.0, 0, 0, 0])
    assert np.array_equal(controller.load, [0.0, 2.0, 0.0, 0, 0, 0])
    assert np.array_equal(controller.inverse.problem.scene.tip_wrench, controller.load)


def test_the_correction_brings_a_biased_robot_to_the_reference(paper_model):
    """A robot whose tip is the model's plus 5 mm: the correction converges to -5 mm."""
    controller = TipController(InverseStatics(paper_model, HANGING), untimed())
    target = _target(paper_model, np.random.default_rng(5))
    bias = np.array([0.0, 0.004, -0.003])
    for k in range(1, 201):             # 2 s at 100 Hz: 10 time constants of k = 5/s
        step = controller.tick(k * 10 * MS, target)
        controller.feedback(k * 10 * MS + 1, step.model_tip + bias)
    assert np.linalg.norm(step.model_tip + bias - target) < 1e-5
    assert np.allclose(controller.correction, -bias, atol=1e-5)


@pytest.mark.parametrize('modulus_error', [-0.2, 0.2])
def test_closed_loop_reaches_set_points_the_open_loop_misses(modulus_error):
    """A robot 20 % softer or stiffer than the model, under a tip load the loop is not told."""
    loop = ClosedLoop(LoopOptions(modulus_error=modulus_error, seed=2,
                                  controller=untimed()))
    rng = np.random.default_rng(7)
    for _ in range(2):
        direction = rng.standard_normal(3)
        load = direction / np.linalg.norm(direction) * 1.0      # N, about 100 gf
        target = _target(loop.robot.model, rng, load)
        record = loop.run(lambda stamp: target, lambda stamp: load, 2.0).arrays()
        settled = record['tip'][-60:]
        closed = np.linalg.norm(settled.mean(axis=0) - target)
        open_loop = np.linalg.norm(loop.open_loop_tip(target, load) - target)
        assert closed < 0.5e-3 and open_loop > 3e-3, (closed, open_loop)
        assert not record['held'][-100:].any()


def test_in_real_time_a_long_tick_delays_its_command_and_loses_the_ticks_behind_it(
        monkeypatch):
    """A 25 ms tick at 100 Hz: its command acts 25 ms late, the next two ticks are lost."""
    from rdsr_model.offline.closed_loop import LOST
    loop = ClosedLoop(LoopOptions(modulus_error=0.1, real_time=True, controller=untimed()))
    sent, tick = [], loop.controller.tick

    def slow_first(stamp, reference):
        step = tick(stamp, reference)
        return dataclasses.replace(step, solve_time_s=0.025) if not sent else step
    monkeypatch.setattr(loop.controller, 'tick', slow_first)
    monkeypatch.setattr(loop.robot, 'command', lambda stamp, lengths: sent.append(stamp))
    target = loop.robot.state.tip + [0.0, 0.005, 0.0]
    record = loop.run(lambda stamp: target, lambda stamp: np.zeros(3), 0.05).arrays()
    assert list(record['reason'][1:3]) == [LOST, LOST] and LOST not in record['reason'][3:]
    assert sent[0] == 10 * MS + 25 * MS         # and each later one its own time late
    assert sent[1] == 40 * MS + int(record['controller_s'][3] * 1e9)
