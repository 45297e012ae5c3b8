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
Closed-loop tip control: inverse statics on the sensed load, corrected by the sensed tip.

The model is never the robot: at the same command its tip is off the robot's (4-8 mm for a
10 % modulus error), and the tip load is not known but estimated. Each control tick aims the
model at a goal p_ref + c: the inverse statics (``InverseStatics``, warm from the last answer)
give the command, under the estimated tip load filtered at ``load_gain`` (one estimate's
noise, 0.1-0.2 N from the sensors alone, would move the tip by millimetres) unless it moved
by more than ``load_step``: a new load is taken at once. Each module's modulus, when the
estimator gives it, follows its estimates alike in log scale at ``modulus_gain`` (the
estimate moves with each measurement's noise; the robot's silicone does not), so the model
the inverse solves is the robot's stiffness as sensed: where the modulus is off, the goal may
be an equilibrium of the model that the robot reaches on another branch. The correction c
integrates the sensed error, the reference less the sensed tip p_s (the estimator's, at its
stamp t_s) against the reference of that tick,

    c <- c + k dt (p_ref(t_s) - p_s),

at ``correction_gain`` k, so that at a set-point the sensed tip comes to the reference
whatever the model's error. The robot answers a change of goal by 1 + e of it (e: the
stiffness error, 0.2 for 20 %), one tick and the sensing later, so the loop is stable while
k (1 + e) (tick + latency) stays well below pi / 2: k = 5/s has a margin of 20 and averages
the sensed tip's noise over 0.2 s. c is held at most ``max_correction`` and does not
integrate while the command is cut by a limit or held for a paused solve (anti-windup).

Limits on every command: the inverse's (rod length range, forces within max_rod_force and
the rods' buckling load), each rod's speed (``max_rod_speed``: a longer step is cut short, and
the cut command checked by a forward solve against the force limits), and a hold: no fresh
sensed tip for ``feedback_timeout``, or an inverse that fails, and the last command is kept,
with the reason. An inverse solve that outlasts ``solve_budget`` pauses and the tick holds;
the next tick resumes it, for the goal of the moment, so a far goal costs short ticks, not
a long one. A goal the inverse failed or could not reach (then the command heads for the
nearest reachable point) is solved again after ``retry_period``, or sooner when the goal moves
or the load jumps, so one that keeps failing does not cost a full solve every tick. Which
command a sensed tip answers is the one sent ``actuation_latency`` before its stamp; the
estimator vouches for the tip (it publishes only plausible estimates).
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .statics import InverseStatics

HISTORY = 4096      # ticks remembered for the sensed tips' stamps (40 s at 100 Hz)
RETRY_MOVE = 1e-3   # m: a goal that moved farther than this from a failed one is solved again


@dataclass(frozen=True)
class ControllerOptions:
    """The loop's gain, the limits and the hold; checked on construction."""

    correction_gain: float = 5.0        # 1/s, k: the integral's gain on the sensed error
    load_gain: float = 5.0              # 1/s: the feed-forward's load follows the estimates
    load_step: float = 0.5              # N: a load estimate this far from the filtered one
    #                                     is a new load, taken at once
    max_correction: float = 0.03        # m, |c| at most
    max_rod_speed: float = 0.02         # m/s per rod
    feedback_timeout: float = 0.1       # s without a sensed tip: hold
    actuation_latency: float = 0.0      # s from a command to the robot following it
    retry_period: float = 0.2           # s: a goal the inverse failed or could not reach is
    #                                     solved again after this, its outcome kept till then
    max_feedback_error: float = math.inf  # m: a sensed tip farther from the model's tip at
    #                                       the command it answers is implausible: refused
    modulus_gain: float = 1.0           # 1/s: the model's moduli follow the estimates
    solve_budget: float = 0.004         # s an inverse solve may take in one tick; past it
    #                                     the solve pauses, the tick holds, the next resumes
    #                                     (inf: never; a run then repeats bit for bit)

    def __post_init__(self):
        for name in ('correction_gain', 'load_gain', 'load_step', 'max_correction',
                     'max_rod_speed', 'feedback_timeout', 'retry_period', 'modulus_gain'):
            value = getattr(self, name)
            if not 0.0 < value < math.inf:
                raise ValueError(f'{name}: {value}; accepted range (0, inf)')
        if not 0.0 < self.solve_budget <= math.inf:
            raise ValueError(f'solve_budget: {self.solve_budget}; accepted range (0, inf] s '
                             '(inf: never pause)')
        if not 0.0 < self.max_feedback_error <= math.inf:
            raise ValueError(f'max_feedback_error: {self.max_feedback_error}; accepted range '
                             '(0, inf] m')
        if not 0.0 <= self.actuation_latency < 10.0:
            raise ValueError(f'actuation_latency: {self.actuation_latency}; accepted range '
                             '[0, 10) s')


@dataclass(frozen=True)
class ControlStep:
    """One tick's outcome: the command sent (None: nothing to send), or held and why."""

    lengths: np.ndarray | None      # m, the actuated rods
    held: bool                      # the last command was kept (lengths: it, or None)
    reason: str                     # 'tracking', or what holds or limits the command
    goal: np.ndarray                # m, the position the model was aimed at: p_ref + c
    correction: np.ndarray          # m, c
    model_tip: np.ndarray | None    # m, the model's tip at the command
    speed_limited: bool = False
    reachable: bool = True
    solve_time_s: float = 0.0
    rod_forces: np.ndarray | None = field(default=None, repr=False)   # N, the model's


class Trajectory:
    """Tip positions (m, base frame) at times (ns), linear between them, held outside."""

    def __init__(self, stamps, positions):
        self.stamps = np.asarray(stamps, dtype=np.int64).reshape(-1)
        self.positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        if (not self.stamps.size or self.positions.shape[0] != self.stamps.size
                or np.any(np.diff(self.stamps) < 0) or not np.all(np.isfinite(self.positions))):
            raise ValueError('trajectory: expected at least one pose, finite positions and '
                             'stamps in order')

    def at(self, stamp: int) -> np.ndarray:
        """Return the reference at ``stamp`` (ns)."""
        t = float(stamp - self.stamps[0])
        times = (self.stamps - self.stamps[0]).astype(float)
        return np.array([np.interp(t, times, self.positions[:, i]) for i in range(3)])


class TipController:
    """Rod-length commands for tip references, corrected by the sensed tip (module docstring)."""

    def __init__(self, inverse: InverseStatics, options: ControllerOptions | None = None,
                 start=None):
        """Control through ``inverse``; ``start``: the rods' lengths now (the first step's)."""
        self.inverse = inverse
        self.options = options or ControllerOptions()
        self.correction = np.zeros(3)
        # the last command sent, or where the rods start
        self.command = None if start is None else np.asarray(start, dtype=float).copy()
        # per tick that sent a command: (stamp, reference, cut by a limit, the model's tip)
        self.history: deque[tuple[int, np.ndarray, bool, np.ndarray]] = deque(maxlen=HISTORY)
        self.sensed_at: int | None = None           # ns, the last sensed tip's stamp
        self.load: np.ndarray | None = None         # the feed-forward's tip load (filtered)
        self.loaded_at = 0                          # ns, of the last load estimate
        self.modulus_at: int | None = None          # ns, of the last modulus estimate
        self.last_tick: int | None = None
        # a goal the inverse failed or could not reach: until, goal, lengths, tip, forces, why
        self._retry: tuple | None = None
        self._forwarded = None      # the forward solve of the last command, if speed-limited
        self._solving = False       # holding for a paused inverse solve

    def set_tip_wrench(self, stamp: int, wrench) -> None:
        """
        Take an estimated tip load (fx, fy, fz, mx, my, mz; base axes) at ``stamp`` (ns).

        The feed-forward's load follows the estimates as a first-order filter of rate
        ``load_gain``, or jumps to one beyond ``load_step`` (module docstring).
        """
        wrench = np.asarray(wrench, dtype=float).reshape(-1)
        if wrench.size != 6 or not np.all(np.isfinite(wrench)):
            raise ValueError('tip load: expected 6 finite numbers (N, N m)')
        if self.load is None or np.linalg.norm(wrench - self.load) > self.options.load_step:
            self.load = wrench.copy()
            self._retry = None          # a new load: a failed goal may solve now
        else:
            dt = max(0.0, (stamp - self.loaded_at) * 1e-9)
            self.load = self.load + (1.0 - math.exp(-self.options.load_gain * dt)) * (
                wrench - self.load)
        self.loaded_at = stamp
        self.inverse.set_tip_wrench(self.load)

    def set_modulus_scale(self, stamp: int, scale) -> None:
        """
        Take estimated modulus scales (one per soft link, of the description's) at ``stamp``.

        The model's follow them in log scale, a first-order filter of rate ``modulus_gain``;
        the first is taken as it is.
        """
        scale = np.asarray(scale, dtype=float).reshape(-1)
        current = self.inverse.modulus_scale
        if scale.shape != current.shape or not np.all((scale > 0.0) & (scale < math.inf)):
            raise ValueError(f'modulus scales: expected {current.size} in (0, inf)')
        if self.modulus_at is not None:
            dt = max(0.0, (stamp - self.modulus_at) * 1e-9)
            weight = 1.0 - math.exp(-self.options.modulus_gain * dt)
            scale = np.exp(np.log(current) + weight * (np.log(scale) - np.log(current)))
        self.modulus_at = stamp if self.modulus_at is None else max(stamp, self.modulus_at)
        self.inverse.set_modulus_scale(scale)

    def feedback(self, stamp: int, tip) -> str | None:
        """
        Take a sensed tip (m, base frame) at ``stamp`` (ns); return why it is refused, or None.

        Refused: not finite, not newer than the last one, before any command, or farther than
        ``max_feedback_error`` from the model's tip at the command it answers; a refused tip
        changes nothing. It integrates unless the command it answers was cut by a limit or
        the controller holds for a paused solve.
        """
        tip = np.asarray(tip, dtype=float).reshape(-1)
        if tip.size != 3 or not np.all(np.isfinite(tip)):
            return 'sensed tip: expected 3 finite numbers (m)'
        if self.sensed_at is not None and stamp <= self.sensed_at:
            return 'sensed tip: not newer than the last one taken'
        acting = self._acting(stamp - int(round(self.options.actuation_latency * 1e9)))
        if acting is None:
            return 'sensed tip: no command was acting at its stamp yet'
        distance = float(np.linalg.norm(tip - acting[3]))
        if distance > self.options.max_feedback_error:
            return (f"sensed tip: {1e3 * distance:.1f} mm from the model's tip at its command; "
                    f'more than max_feedback_error {1e3 * self.options.max_feedback_error:g} mm')
        if self.sensed_at is not None and not acting[2] and not self._solving:
            error = self._acting(stamp)[1] - tip          # against the reference then
            dt = (stamp - self.sensed_at) * 1e-9
            correction = self.correction + self.options.correction_gain * dt * error
            size = float(np.linalg.norm(correction))
            if size > self.options.max_correction:
                correction *= self.options.max_correction / size
            self.correction = correction
        self.sensed_at = stamp
        return None

    def _acting(self, stamp: int):
        """Return the last tick at or before ``stamp`` that sent a command, or None."""
        return next((entry for entry in reversed(self.history) if entry[0] <= stamp), None)

    def tick(self, stamp: int, reference) -> ControlStep:
        """Return the command for the reference tip position (m, base frame) at ``stamp``."""
        started = time.perf_counter()
        opts = self.options
        reference = np.asarray(reference, dtype=float).reshape(-1)
        goal = reference + self.correction
        dt = 0.0 if self.last_tick is None else (stamp - self.last_tick) * 1e-9
        self.last_tick = stamp
        if self.history and (
                self.sensed_at is None or stamp - self.sensed_at > opts.feedback_timeout * 1e9):
            return self._hold(goal, started, f'feedback stale: no sensed tip for more than '
                                             f'feedback_timeout {opts.feedback_timeout:g} s')
        if (self._retry is not None and stamp < self._retry[0]
                and np.linalg.norm(goal - self._retry[1]) <= RETRY_MOVE):
            _, _, lengths, tip, forces, reason = self._retry    # a goal that failed: not yet
            if lengths is None:
                return self._hold(goal, started, reason)
            reachable = False
        else:
            self._retry = None
            answer = self.inverse.solve(goal, reference=self.command,
                                        deadline=started + opts.solve_budget)
            self._solving = answer.paused
            if answer.paused:
                return self._hold(goal, started, f'inverse under way: {answer.iterations} '
                                                 f'iterations, resumed at the next tick')
            lengths, tip, forces = answer.lengths, answer.tip_position, answer.rod_forces
            reachable, reason = answer.reachable, 'tracking'
            if not reachable:
                until = stamp + int(round(opts.retry_period * 1e9))
                if not (answer.converged and answer.nearest_lengths is not None):
                    self._retry = (until, goal, None, None, None,
                                   f'inverse failed: {answer.reason}')
                    return self._hold(goal, started, self._retry[5])
                lengths, tip = answer.nearest_lengths, answer.nearest
                reason = f'goal unreachable: {answer.reason}'
                self._retry = (until, goal, lengths, tip, forces, reason)
        limited = False
        if self.command is not None:
            reach = opts.max_rod_speed * dt
            step = np.clip(lengths - self.command, -reach, reach)
            limited = not np.array_equal(self.command + step, lengths)
            if limited:
                lengths = self.command + step
                checked = self._forward(lengths)
                if isinstance(checked, str):
                    return self._hold(goal, started, checked)
                tip, forces = checked
                reason = f'{reason}; max_rod_speed'
        if not limited:
            self._forwarded = None
        self.command = lengths.copy()
        self.history.append((stamp, reference.copy(), limited or not reachable, tip.copy()))
        return ControlStep(lengths=self.command.copy(), held=False, reason=reason, goal=goal,
                           correction=self.correction.copy(), model_tip=tip.copy(),
                           speed_limited=limited, reachable=reachable,
                           solve_time_s=time.perf_counter() - started, rod_forces=forces)

    def _forward(self, lengths: np.ndarray):
        """
        Return the model's tip and forces at a cut command, or why it cannot be sent.

        Warm from the last command's forward solve where it was cut too (a rod-speed step
        away), else from the inverse's last answer.
        """
        inv = self.inverse
        result = inv.solver.solve(lengths, self._forwarded or inv.last)
        if not result.converged:
            return f'the speed-limited command does not solve: {result.reason}'
        self._forwarded = result
        forces = result.x[inv.problem.dof:]
        if np.any(forces > inv.pull) or np.any(-forces > inv.push):
            return 'the speed-limited command passes a rod force limit'
        return inv.kinematics.pose_and_jacobian(result.q)[0][:3, 3], forces

    def _hold(self, goal, started, reason) -> ControlStep:
        command = None if self.command is None else self.command.copy()
        return ControlStep(lengths=command, held=True, reason=reason, goal=goal,
                           correction=self.correction.copy(), model_tip=None,
                           solve_time_s=time.perf_counter() - started)
