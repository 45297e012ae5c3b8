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
Inverse statics: rod lengths l that put the tip at a target, under the current loads.

Unknowns (x, l), x = (q, u). With the statics r(x; l) = 0 (eq. 12 with the length rows
(16)-(17)), the tip constraint c(q) = (p(q) - p_t, and optionally the orientation) = 0, and
six rods for three (or five, six) constraints, the redundancy is resolved by

    min  |(l - l_ref) / length_scale|^2 + force_weight |u / force_scale|^2
    s.t. r(x; l) = 0,  c(q) = 0,  l_min <= l <= l_max,  -u_push <= u <= max_rod_force,

l_ref the reference command (the current one), u_push the smaller of max_rod_force and the
rod's buckling load in its channel (``gvs.checks.rod_buckling_loads``). Newton/SQP on the
joint system: at (x, l), with J = dr/dx factored (the solver's scaled LU), the linearised
statics give every state as an affine function of the length step d,

    dx = -J^-1 r + S d,    S = dx/dl = J^-1 [0; diag(1 + u / EA)]    (implicit function),

so the tip c + C_q dq and the forces u + du are affine in d too (C_q: the tip's geometric
Jacobian, ``TipKinematics``). Each step (``init``, ``step``, ``terminate``) solves the quadratic
program in d: the Lagrangian's Hessian B (the objective's Gauss-Newton Hessian, then damped
BFGS: it learns the tip constraint's curvature times its multipliers, large when l_ref is far)
under the linearised tip constraint, the bounds and a trust box |d| <= radius, by least
distance programming (Lawson and Hanson, NNLS). When no d meets the tip constraint within
them, the step minimises the tip distance instead (phase 1, Gauss-Newton); a stationary point
of it within the limits is the answer "unreachable", and its tip the nearest reachable point
(local: the minimiser reached from the start). A trial is kept when it lowers the merit of its
phase (phase 1: the distance; phase 2: an l1 penalty, after a second-order correction back
onto the target), else the box halves; a phase-2 step halved until its statics hold (within
``RESTORE_NORM``) sets the box to its length. x and l move together, so a step costs one
residual and Jacobian of the statics (a halved trial, its residual alone), no inner forward
solve; a short step of phase 2 first restores the statics by chord steps on the factorisation
it has (residuals alone), so the state it reaches is an equilibrium, and one within
``SHORT_STEP`` of where that factorisation's J was keeps it, as does the last, stationary
step. The answer is a
converged equilibrium of its own rod lengths (the result's ``StaticResult``). A warm solve
under a load moved a little since the last answer starts from that answer's factorisation.
A solve given a deadline pauses past it, between steps: the next solve resumes from its last
iterate, under the load and for the target of the moment, so a far target costs a controller
several short ticks instead of one long one.

Strain field: any model. The CLI and the node default to ``medium`` (44 DOF): warm 1.1 ms and
cold 10 ms (median, ``benchmarks/bench_inverse.py``); the paper's 18 DOF 1.1 and 4.8 ms in the
same run.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.linalg.lapack import dgeqrf, dgetrs

from ..gvs.checks import PUSH_LIMIT, RodSprings, Stability, rod_buckling_loads, stability
from ..gvs.model import RobotModel
from ..gvs.sampling import TipKinematics
from ..gvs.scene import Scene
from ..gvs.solver import (BROYDEN_GUARD, CONVERGED as SOLVED, Newton, Run, SolverOptions,
                          StaticResult, StaticsSolver, factorise, newton_step)
from ..gvs.statics import StaticsProblem
from ..gvs.strain_selection import TIP_TOLERANCE
from ..maths.rotations import matrix_to_quaternion, quaternion_to_matrix

REACHED = 'reached'
UNREACHABLE = 'unreachable'
ORIENTATIONS = ('full', 'direction')
RESTORE_TRIALS = 4      # halvings of a step whose statics residual blows up,
RESTORE_NORM = 0.1      # beyond this scaled residual (Newton brings back less)
RELINEARISE_NORM = 1e-3  # the last answer's residual under a new load, beyond which J anew
CHORD_STEPS = 8         # chord steps that restore a step's statics before its J,
CHORD_STEP = 1e-3       # m, on a step of the rods this long at most,
CHORD_CONTRACTION = 0.5  # each shrinking the scaled residual by this at least
SHORT_STEP = 2e-5       # m: a state this near (rods) to its factorisation's J keeps it
#                         (J^-1 J' within about 5 % of I over it)
RESTORE_WEIGHT = 10.0   # m of tip error that 1 force_scale of excess force weighs
FORCE_SLACK = 1e-5      # N: an answer's forces may exceed the limit by this (linearisation)
FORCE_LIMITS = f'max_rod_force; {PUSH_LIMIT}'
DISTANCE_GAIN = 1e-3    # phase 1 stops when a step would shorten the distance by less (x tol)
NEAREST_GAIN = 1e-6     # or by less than this share of the distance (a far target)
UNIT_TOLERANCE = 1e-3   # a target orientation's quaternion norm: within this of 1
RESUME_MOVE = 1e-3      # m: a paused solve resumed for a target this close counts on its
#                         iterations (max_iterations bounds them all); farther, from zero


@dataclass(frozen=True)
class InverseOptions:
    """
    Limits, objective weights and tolerances of an inverse solve; checked on construction.

    Rod length limits are ``min_length_ratio``..``max_length_ratio`` of each rod's rest
    length, or ``length_bounds`` (low, high: one value per actuated rod, m) when given.
    """

    min_length_ratio: float = 0.8
    max_length_ratio: float = 1.2
    length_bounds: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    max_rod_force: float = 30.0         # N, on |u| of every actuated rod
    length_scale: float = 1e-3          # m: a rod change this long costs 1 in the objective
    force_scale: float = 1.0            # N
    force_weight: float = 0.1           # weight of |u / force_scale|^2 against the lengths
    orientation: str = 'full'           # with a target orientation: 'full' or 'direction'
    tip_tolerance: float = 1e-6         # m, reached when the tip is this close
    orientation_tolerance: float = 1e-5  # rad
    step_tolerance: float = 1e-5        # m: stationary when no rod would move more
    max_step: float = 0.02              # m, largest rod length change per iteration
    max_iterations: int = 200

    def __post_init__(self):
        for name in ('max_rod_force', 'length_scale', 'force_scale', 'tip_tolerance',
                     'orientation_tolerance', 'step_tolerance', 'max_step'):
            value = getattr(self, name)
            if not 0.0 < value < math.inf:
                raise ValueError(f'{name}: {value}; accepted range (0, inf)')
        if not 0.0 <= self.force_weight < math.inf:
            raise ValueError(f'force_weight: {self.force_weight}; accepted range [0, inf)')
        if not 0.0 < self.min_length_ratio <= 1.0 <= self.max_length_ratio < math.inf:
            raise ValueError(f'min_length_ratio, max_length_ratio: {self.min_length_ratio}, '
                             f'{self.max_length_ratio}; accepted 0 < min <= 1 <= max, finite')
        if self.orientation not in ORIENTATIONS:
            raise ValueError(f'orientation: {self.orientation!r}; accepted: '
                             f'{", ".join(ORIENTATIONS)}')
        if not 1 <= self.max_iterations <= 10000:
            raise ValueError(f'max_iterations: {self.max_iterations}; accepted range [1, 10000]')
        if self.length_bounds is not None:
            low, high = (np.asarray(b, dtype=float) for b in self.length_bounds)
            if (low.shape != high.shape or low.ndim != 1 or not np.all(np.isfinite(low))
                    or not np.all(np.isfinite(high)) or np.any(low <= 0.0)
                    or np.any(low > high)):
                raise ValueError('length_bounds: expected (low, high), one finite value per '
                                 'rod each, 0 < low <= high (m)')

    def bounds(self, rest_lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the rod length limits (m) for rods of these rest lengths."""
        if self.length_bounds is None:
            return self.min_length_ratio * rest_lengths, self.max_length_ratio * rest_lengths
        low, high = (np.asarray(b, dtype=float) for b in self.length_bounds)
        if low.size != rest_lengths.size:
            raise ValueError(f'length_bounds: expected {rest_lengths.size} values each, '
                             f'got {low.size}')
        return low, high


@dataclass(frozen=True)
class InverseResult:
    """
    Outcome of an inverse solve; ``lengths`` and ``result`` only when the target is reached.

    When it is not (``reachable`` False, converged), ``nearest`` is the nearest reachable tip
    position within the limits, ``nearest_lengths`` the command that reaches it and
    ``distance`` its distance to the target. ``converged`` False: the iteration stopped
    before either answer (``reason`` says why); ``nearest`` is then the tip that the closest
    command seen reaches (solved anew: an iterate need not be an equilibrium).
    """

    converged: bool
    reachable: bool
    reason: str
    target_position: np.ndarray
    target_orientation: np.ndarray | None
    tip_position: np.ndarray            # of the last iterate (the answer when reachable)
    tip_rotation: np.ndarray            # 3 x 3, base axes
    position_error: float               # m, |tip - target|
    orientation_error: float            # rad; nan without a target orientation
    rod_forces: np.ndarray              # N, the actuated rods
    iterations: int
    solve_time_s: float
    active_limits: tuple[str, ...]
    objective: float
    lengths: np.ndarray | None = None
    nearest: np.ndarray | None = None
    nearest_lengths: np.ndarray | None = None
    distance: float = 0.0
    result: StaticResult | None = field(default=None, repr=False)
    # of the equilibrium at the answer (or nearest point); None: not checked
    stability: Stability | None = field(default=None, repr=False)
    paused: bool = False                # out of time: the next solve resumes from the last
    #                                     iterate (``InverseStatics.solve``)

    @property
    def stable(self) -> bool | None:
        """Return whether the equilibrium holds; None where it was not checked."""
        return None if self.stability is None else self.stability.stable

    @property
    def min_stiffness_eigenvalue(self) -> float:
        """Return the equilibrium's smallest scaled stiffness eigenvalue (nan: not checked)."""
        return math.nan if self.stability is None else self.stability.min_eigenvalue

    @property
    def tip_orientation(self) -> np.ndarray:
        """Return the tip's orientation as a quaternion x, y, z, w (nan without a tip)."""
        if not np.all(np.isfinite(self.tip_rotation)):
            return np.full(4, math.nan)
        return matrix_to_quaternion(self.tip_rotation)


def rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """Return the axis-angle vector (rad) of a rotation matrix, angle in [0, pi]."""
    x, y, z, w = matrix_to_quaternion(rotation)
    v = np.array([x, y, z])
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return 2.0 * v / w
    return 2.0 * math.atan2(s, w) * v / s


@dataclass
class _State:
    """Iteration state: (x, l), r and the factorisation of R J C there, the tip there."""

    x: np.ndarray
    lengths: np.ndarray
    r: np.ndarray
    norm: float
    factor: object
    pose: np.ndarray
    tip_jacobian: np.ndarray
    factored_at: np.ndarray | None = None   # the rod lengths where J of ``factor`` was
    iterations: int = 0
    nearest: bool = False       # the last step minimised the tip distance (phase 1)
    step: float = math.inf      # |d|_inf of the last step, m
    best: tuple | None = None   # (distance, tip, lengths) closest to the target so far
    hessian: np.ndarray | None = None       # of the Lagrangian in z (BFGS), phase 2
    multipliers: np.ndarray | None = None   # of the tip constraint, at the last step
    lagrangian_gradient: np.ndarray | None = None
    moved: np.ndarray | None = None         # the last step in z
    radius: float = math.inf                # m, trust box (max_step at most)
    penalty: float = 0.0                    # rho of phase 2's merit
    gain: float = math.inf                  # m, phase 1's predicted distance decrease


class InverseStatics:
    """Rod lengths for tip targets of one robot under gravity and a tip load; warm-starts."""

    def __init__(self, model: RobotModel, gravity=(0.0, 0.0, 0.0), frame: str = 'base',
                 solver_options: SolverOptions | None = None,
                 options: InverseOptions | None = None, rod_compliance: bool | None = None):
        self.model = model
        self.options = options or InverseOptions()
        # The rods as springs: rod_compliance, or (None) where their stretch matters
        self.rods = RodSprings(rod_compliance, TIP_TOLERANCE)
        self.problem = StaticsProblem(model, Scene(gravity=gravity, tip_frame=frame,
                                                   rod_compliance=rod_compliance),
                                      tip_load=True)
        self.solver = StaticsSolver(self.problem, solver_options)
        self.kinematics = TipKinematics.of(model)
        # Per rod, the largest pull (max_rod_force) and push (that, or the buckling load)
        self.pull = np.full(self.problem.active_index.size, self.options.max_rod_force)
        self.push = np.minimum(rod_buckling_loads(model)[self.problem.active],
                               self.options.max_rod_force)
        self.low, self.high = self.options.bounds(self.problem.rest_lengths)
        self.low = np.maximum(self.low, self.solver.options.min_length_ratio
                              * self.problem.rest_lengths)
        self.high = np.minimum(self.high, self.solver.options.max_length_ratio
                               * self.problem.rest_lengths)
        self._reset()

    def _reset(self) -> None:
        """Forget the warm start; set what depends on the problem's rows."""
        self.last: StaticResult | None = None      # the last reached answer, to warm-start
        self._answer: tuple[int, _State] | None = None   # (load version, its final state)
        self._paused: tuple | None = None   # (load version, state, target, reference) of a
        #                                     paused solve
        n = self.problem.active_index.size
        # The columns of -dr/dl = [0; I] (times the rods' stretch at x), scaled by the rows' R.
        self._unit = (np.hstack([np.zeros((n, self.model.dof)), np.eye(n)])
                      / self.problem.row_scale)

    def _make_springs(self) -> None:
        """Solve with the rods as axial springs from now on (same load and moduli, cold)."""
        scale = self.problem.modulus_scale
        self.problem = StaticsProblem(
            self.model, self.problem.scene.with_changes(rod_compliance=True), tip_load=True)
        if np.any(scale != 1.0):
            self.problem.set_modulus_scale(scale)
        self.solver = StaticsSolver(self.problem, self.solver.options)
        self._reset()

    def set_tip_wrench(self, wrench) -> None:
        """Set the current tip load (fx, fy, fz, mx, my, mz; N, N m) in the problem's frame."""
        self.problem.set_tip_wrench(wrench)

    @property
    def modulus_scale(self) -> np.ndarray:
        """Return the soft links' modulus scales the model solves with (1: the description's)."""
        return self.problem.modulus_scale.copy()

    def set_modulus_scale(self, scale) -> None:
        """Scale each soft link's body modulus (``StaticsProblem.set_modulus_scale``), kept."""
        self.problem.set_modulus_scale(scale)

    def warm_up(self) -> InverseResult | None:
        """
        Solve for a tip pose near rest twice, by position then with the orientation too.

        So every compiled kernel a solve calls is loaded before the first target. On an
        inverse of its own, so this one's warm start and load are untouched. Return the
        second answer; None if the robot has no equilibrium near rest to aim at.
        """
        scene = self.problem.scene
        untimed = InverseStatics(self.model, scene.gravity, scene.tip_frame,
                                 replace(self.solver.options, time_budget=0.0), self.options,
                                 self.rods.scene_setting)
        rest = self.problem.rest_lengths
        bent = untimed.solver.solve(rest * np.r_[1.002, np.ones(rest.size - 1)])
        if not bent.converged:
            return None
        tip, _ = untimed.kinematics.pose_and_jacobian(bent.q)
        untimed.solve(tip[:3, 3], reference=rest)
        return untimed.solve(tip[:3, 3], matrix_to_quaternion(tip[:3, :3]), reference=rest)

    def solve(self, position, orientation=None, reference=None, start=None,
              deadline: float = math.inf) -> InverseResult:
        """
        Find rod lengths that put the tip at ``position`` (m; with ``orientation``, x, y, z, w).

        ``reference``: the command the objective stays close to (default: the start's).
        ``start``: rod lengths to start from, solved cold; default: a paused solve's last
        iterate, else the last answer, else ``reference``, else the rest lengths. ValueError
        names a bad target or command. ``deadline`` (``time.perf_counter()``, s): past it the
        solve pauses after its next step (``paused``; not converged), and the next solve
        without ``start`` goes on from there. Where the rods' stretch at the answer (reached
        or nearest) matters (``rods``), they become springs and the target is solved again
        from that answer's lengths.
        """
        answer = self._solve(position, orientation, reference, start, deadline)
        final = self._final
        if final is None or not self.rods.decide(self.problem, *final):
            return answer
        self._make_springs()
        again = self._solve(position, orientation, reference, final[1], deadline)
        return replace(again, solve_time_s=again.solve_time_s + answer.solve_time_s)

    def _solve(self, position, orientation, reference, start, deadline) -> InverseResult:
        started = time.perf_counter()
        self._final: tuple | None = None    # x, lengths, J of the answer's equilibrium
        position, orientation = self._check_target(position, orientation)
        if reference is not None:
            reference = self.solver.check_lengths(reference).copy()
        with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
            paused = self._paused if start is None else None
            state, failure = self.init(start, reference, position)
            if state is None:
                return self._failed(position, orientation, failure, started)
            if reference is None:       # the start's, or the paused solve's
                reference = state.lengths.copy() if paused is None else paused[3]
            stepped = False
            while (reason := self.terminate(state, position, orientation)) is None:
                if stepped and time.perf_counter() > deadline:
                    return self._pause(state, position, orientation, reference, started)
                self.step(state, position, orientation, reference)
                stepped = True
        return self._outcome(state, reason, position, orientation, reference, started)

    # -- init / step / terminate -----------------------------------------------------------
    def init(self, start, reference, position=None) -> tuple[_State | None, str]:
        """
        Return the start state: an equilibrium (or the last one, under the current loads).

        A paused solve's last iterate first (``_resumed``; for ``position``), unless ``start``.
        """
        paused, self._paused = self._paused, None
        if start is not None:
            initial = self.solver.solve(np.clip(self.solver.check_lengths(start), self.low,
                                                self.high))
        elif paused is not None and (state := self._resumed(paused, position)) is not None:
            return state, ''
        elif self._answer is not None and (state := self._last_answer()) is not None:
            return state, ''
        elif self.last is not None:
            initial = self.last
        else:
            lengths = self.problem.rest_lengths if reference is None else reference
            initial = self.solver.solve(np.clip(lengths, self.low, self.high))
        if not initial.converged:
            return None, f'statics failed at the start: {initial.reason}'
        state = self._evaluate(initial.x.copy(), initial.lengths.copy())
        if state is None:
            return None, 'singular statics Jacobian at the start'
        return state, ''

    def step(self, s: _State, position, orientation, reference) -> None:
        """Take one SQP step on (x, l); restore the statics if the step breaks them."""
        n, ls = self.problem.dof, self.options.length_scale
        dx0, sens = self._linearised(s)
        rows, error = self._constraint(s, position, orientation)
        c_q = rows @ s.tip_jacobian
        a, e = c_q @ sens[:n], error - c_q @ dx0[:n]
        u0, g = s.x[n:] + dx0[n:], sens[n:]
        gradient = self._gradient(s.lengths, u0, g, reference)
        if s.moved is not None and not s.nearest:
            self._update_hessian(s, gradient + (a * ls).T @ s.multipliers)
        d, s.nearest, s.multipliers = self._step_program(s, reference, u0, g, a, e)
        if not s.nearest:
            s.lagrangian_gradient = gradient + (a * ls).T @ s.multipliers
        s.step = float(np.max(np.abs(d)))
        s.iterations += 1
        if s.step <= self.options.step_tolerance and s.norm <= self.solver.options.tolerance:
            self._settle(s, d, dx0, sens)   # stationary at an equilibrium: the answer
            return
        if self._nearest_stationary(s, float(np.linalg.norm(s.pose[:3, 3] - position))):
            self._settle(s, d, dx0, sens)   # the nearest point: its statics restored
            return
        p = self.problem
        for halvings in range(RESTORE_TRIALS):
            lengths = np.clip(s.lengths + d, self.low, self.high)
            x, at_equilibrium = s.x + dx0 + sens @ (lengths - s.lengths), False
            if not s.nearest:   # phase 1 keeps to its linearisation (``_settle`` only its last)
                x, at_equilibrium = self._restored(s, lengths, x)
            # J only where the statics hold well enough to go on (the residual alone else)
            if at_equilibrium or p.scaled_norm(p.residual(x, lengths)) <= RESTORE_NORM:
                short = (s.factored_at is not None
                         and np.max(np.abs(lengths - s.factored_at)) <= SHORT_STEP)
                new = self._evaluate(x, lengths, s if short else None)
                if new is not None and new.norm <= RESTORE_NORM:
                    break
            d = 0.5 * d
        else:
            restored = self.solver.solve(lengths, guess=s.x)
            new = self._evaluate(restored.x, lengths) if restored.converged else None
            if new is None:
                s.norm = math.nan
                return
        small = s.step <= self.options.step_tolerance     # a step that corrects the statics
        before = (e, u0)        # the tip error and forces at s, corrected onto r = 0
        if not (small or s.nearest
                or self._improves(s, before, new, position, orientation, reference)):
            # Second-order correction: the tip constraint's curvature took the trial off the
            # target; back onto it by the minimum-norm length change of the trial's own rows.
            corrected = self._back_onto_target(new, position, orientation)
            if corrected is not None:
                new, lengths = corrected, corrected.lengths
        if not (small or self._improves(s, before, new, position, orientation, reference)):
            # The linearisation misled (Gauss-Newton on a distance that need not vanish, or
            # curvature the Hessian misses): the step is refused and the trust box shrinks.
            s.radius = 0.5 * min(s.radius, s.step)
            s.step = s.radius if s.radius > self.options.step_tolerance else 0.0
            s.moved = None      # no secant without a move
            return
        # The box doubles; in phase 2, after a step halved for its statics, it is that step.
        s.radius = min(self.options.max_step, 2.0 * s.radius if s.nearest or not halvings
                       else float(np.max(np.abs(lengths - s.lengths))))
        s.moved = (lengths - s.lengths) / ls
        s.x, s.lengths, s.r, s.norm = new.x, new.lengths, new.r, new.norm
        s.factor, s.factored_at = new.factor, new.factored_at
        s.pose, s.tip_jacobian = new.pose, new.tip_jacobian

    def _settle(self, s: _State, d: np.ndarray, dx0: np.ndarray, sens: np.ndarray) -> None:
        """
        Take a stationary state's last step (within ``step_tolerance``) on its own J.

        The statics restored by chord steps (``_restored``); the state keeps its factorisation,
        a step this short away. Where they do not restore it, the state stays as it is.
        """
        lengths = np.clip(s.lengths + d, self.low, self.high)
        if np.array_equal(lengths, s.lengths):
            return
        p = self.problem
        x = self._restored(s, lengths, s.x + dx0 + sens @ (lengths - s.lengths))[0]
        r = p.residual(x, lengths)
        norm = p.scaled_norm(r)
        if not norm <= self.solver.options.tolerance:
            return
        s.pose, s.tip_jacobian = self.kinematics.pose_and_jacobian(x[:p.dof])
        s.x, s.lengths, s.r, s.norm = x, lengths, r, norm

    def _back_onto_target(self, s: _State, position, orientation) -> _State | None:
        """Return s moved by the minimum-norm length change that meets the linearised tip."""
        n = self.problem.dof
        dx0, sens = self._linearised(s)
        rows, error = self._constraint(s, position, orientation)
        c_q = rows @ s.tip_jacobian
        change = np.linalg.lstsq(c_q @ sens[:n], error - c_q @ dx0[:n], rcond=None)[0]
        lengths = np.clip(s.lengths + change, self.low, self.high)
        return self._evaluate(s.x + dx0 + sens @ (lengths - s.lengths), lengths)

    def _pause(self, s: _State, position, orientation, reference, started) -> InverseResult:
        """Keep s for the next solve to resume; return that the solve is paused there."""
        self._paused = (self.problem.load_version, s, position.copy(), reference)
        return InverseResult(converged=False, reachable=False, paused=True,
                             reason=f'paused: out of time after {s.iterations} iterations; '
                                    f'the next solve resumes',
                             solve_time_s=time.perf_counter() - started,
                             **self._common(s, position, orientation, reference))

    def _resumed(self, paused: tuple, position) -> _State | None:
        """
        Return a paused solve's state for ``position`` under the current load, or None.

        Its residual anew if the load moved (and J, past ``RELINEARISE_NORM``), no secant
        across that change; its closest tip forgotten (the target may have moved), its
        iterations counted on only for a target within ``RESUME_MOVE`` of its own.
        """
        version, s, target, _ = paused
        if version != self.problem.load_version:
            r = self.problem.residual(s.x, s.lengths)
            norm = self.problem.scaled_norm(r)
            s.factored_at = None        # J of another load: not kept past the next step
            if not norm <= RELINEARISE_NORM:
                fresh = self._evaluate(s.x, s.lengths)
                if fresh is None:
                    return None
                r, norm, s.factor, s.factored_at = (fresh.r, fresh.norm, fresh.factor,
                                                    fresh.factored_at)
            s.r, s.norm, s.moved = r, norm, None
        s.best = None
        if position is None or not np.linalg.norm(position - target) <= RESUME_MOVE:
            s.iterations = 0
        return s

    def _last_answer(self) -> _State | None:
        """
        Return the last answer's state under the current load, or None to evaluate J anew.

        Under its own load, as it was. Under a load moved since, while its residual stays
        within ``RELINEARISE_NORM``: J's change is the load's, small, so the state keeps its
        factorisation for the first step, and each state the steps reach has its own J.
        """
        version, last = self._answer
        r, norm, factored_at = last.r, last.norm, last.factored_at
        if version != self.problem.load_version:
            r = self.problem.residual(last.x, last.lengths)
            norm = self.problem.scaled_norm(r)
            if not norm <= RELINEARISE_NORM:
                return None
            factored_at = None      # of J under another load: not kept past the first step
        return _State(x=last.x, lengths=last.lengths, r=r, norm=norm, factor=last.factor,
                      pose=last.pose, tip_jacobian=last.tip_jacobian, factored_at=factored_at)

    def _restored(self, s: _State, lengths: np.ndarray,
                  predicted: np.ndarray) -> tuple[np.ndarray, bool]:
        """
        Return the equilibrium at ``lengths`` by chord steps on s's factorisation, if found.

        From s (its residual r at its lengths) the compiled warm solve's predictor is the
        linearised state ``predicted``; its chord steps cost residuals alone. For a step of
        at most ``CHORD_STEP`` (a longer one may cross to another branch) and where they
        converge (True); else ``predicted``: the step's own linearisation, as without them.
        """
        p, options = self.problem, self.solver.options
        if not np.max(np.abs(lengths - s.lengths)) <= CHORD_STEP:
            return predicted, False
        with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
            run = p.warm_solve(s.x, s.r, s.lengths, lengths, s.factor.lu, s.factor.piv,
                               options.tolerance, options.max_step, CHORD_STEPS,
                               CHORD_CONTRACTION, BROYDEN_GUARD, predictor_cap=options.max_step)
        if run is not None and run.outcome == SOLVED:
            return run.x, True
        return predicted, False

    def _linearised(self, s: _State) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the Newton step dx0 = -J^-1 r at s and the sensitivities S = dx/dl = J^-1 [0; I].

        S from (R J C) y = R [0; I], S = C y, one column at a time: OpenBLAS's threaded
        multi-column solve takes milliseconds on this size.
        """
        p = self.problem
        stretch = p.command_stretch(s.x)
        sens = p.col_scale[:, None] * np.column_stack(
            [dgetrs(s.factor.lu, s.factor.piv, column * k)[0]
             for column, k in zip(self._unit, stretch)])
        return newton_step(p, s.factor, s.r), sens

    def _corrected(self, s: _State, position, orientation):
        """Return the tip constraint's error and the forces at s, corrected onto r = 0."""
        n = self.problem.dof
        rows, error = self._constraint(s, position, orientation)
        dx0 = newton_step(self.problem, s.factor, s.r)
        return error - rows @ s.tip_jacobian @ dx0[:n], s.x[n:] + dx0[n:]

    def _improves(self, old: _State, before, new: _State, position, orientation,
                  reference) -> bool:
        """
        Tell whether the step from ``old`` to ``new`` lowers the merit of its phase.

        ``before``: the tip error and the forces at ``old``, corrected onto r = 0.

        Phase 1: |tip error|^2 + |RESTORE_WEIGHT force excess / force_scale|^2. Phase 2: the
        l1 penalty f / 2 + rho |tip error|_1, rho 1.5 times the largest multiplier; a step
        that keeps the tip within tolerance and lowers f passes too (curvature of the tip
        constraint would otherwise refuse the last steps).
        """
        opts = self.options
        (e0, u0), (e1, u1) = before, self._corrected(new, position, orientation)
        if old.nearest:
            def merit(e, u):
                excess = np.maximum(self._force_excess(u), 0.0)
                return float(e @ e + np.sum((RESTORE_WEIGHT * excess / opts.force_scale) ** 2))
            return merit(e1, u1) < merit(e0, u0)
        old.penalty = 1.5 * float(np.max(np.abs(old.multipliers)))
        f0 = 0.5 * self._objective(old.lengths, u0, reference)
        f1 = 0.5 * self._objective(new.lengths, u1, reference)
        if f1 < f0 and np.linalg.norm(e1[-3:]) <= opts.tip_tolerance:
            return True
        return f1 + old.penalty * np.sum(np.abs(e1)) < f0 + old.penalty * np.sum(np.abs(e0))

    def _gradient(self, lengths, forces, g, reference) -> np.ndarray:
        """Return the gradient of half the objective in z = l / length_scale."""
        opts = self.options
        gz = g * opts.length_scale / opts.force_scale
        return (lengths - reference) / opts.length_scale + opts.force_weight * gz.T @ (
            forces / opts.force_scale)

    def _update_hessian(self, s: _State, lagrangian_gradient: np.ndarray) -> None:
        """
        Update the Hessian of the Lagrangian (z units) by damped BFGS (Powell).

        The objective's Gauss-Newton Hessian misses the tip constraint's curvature times its
        multipliers, large when the reference is far: the secant of the Lagrangian's
        gradient along the last step supplies it.
        """
        step, change = s.moved, lagrangian_gradient - s.lagrangian_gradient
        hs = s.hessian @ step
        shs = float(step @ hs)
        if shs <= 1e-300:
            return
        sy = float(step @ change)
        if sy < 0.2 * shs:
            theta = 0.8 * shs / (shs - sy)
            change = theta * change + (1.0 - theta) * hs
            sy = float(step @ change)
        s.hessian = s.hessian + np.outer(change, change) / sy - np.outer(hs, hs) / shs

    def terminate(self, s: _State, position, orientation) -> str | None:
        """Return why the iteration stops at this state, or None to take another step."""
        opts = self.options
        if not math.isfinite(s.norm):
            return 'statics failed on the way (non-finite or singular)'
        distance = float(np.linalg.norm(s.pose[:3, 3] - position))
        if s.best is None or distance < s.best[0]:
            s.best = (distance, s.pose[:3, 3].copy(), s.lengths.copy())
        statics = s.norm <= self.solver.options.tolerance
        small = s.step <= opts.step_tolerance or self._nearest_stationary(s, distance)
        stationary = small and statics
        if stationary and self._on_target(s, position, orientation):
            return REACHED      # (in phase 1 too: at a corner of the limits, say)
        if stationary and s.nearest:
            return UNREACHABLE
        if s.iterations >= opts.max_iterations:
            return f'no convergence in {opts.max_iterations} iterations'
        return None

    # -- pieces ---------------------------------------------------------------------------
    def _nearest_stationary(self, s: _State, distance: float) -> bool:
        """
        Tell whether a phase-1 step would shorten the tip distance by too little to go on.

        Below ``DISTANCE_GAIN`` tip tolerances, or ``NEAREST_GAIN`` of the distance: far from
        the workspace, Gauss-Newton on the distance closes in on its minimum only linearly.
        """
        return s.nearest and s.gain <= max(DISTANCE_GAIN * self.options.tip_tolerance,
                                           NEAREST_GAIN * distance)

    def _evaluate(self, x, lengths, kept: _State | None = None) -> _State | None:
        """Return the state at (x, l): r, J factored (or ``kept``'s factorisation), the tip."""
        p = self.problem
        if kept is None:
            r, jac = p.evaluate(x, lengths)
            norm = p.scaled_norm(r)
            factor = factorise(p, jac) if math.isfinite(norm) else None
            factored_at = lengths
        else:
            r = p.residual(x, lengths)
            norm = p.scaled_norm(r)
            factor, factored_at = kept.factor, kept.factored_at
        if factor is None or not math.isfinite(norm):
            return None
        pose, tip_jacobian = self.kinematics.pose_and_jacobian(x[:p.dof])
        return _State(x=x, lengths=lengths, r=r, norm=norm, factor=factor, pose=pose,
                      tip_jacobian=tip_jacobian, factored_at=factored_at)

    def _constraint(self, s: _State, position, orientation) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the rows P picking constraints out of (rotation, position) and the error.

        The error is what the tip must still move: (rotation vector, m) in base axes, the
        rotation rows scaled by the body length so that every row is in m.
        """
        length = self.model.total_length
        pick = [np.hstack([np.zeros((3, 3)), np.eye(3)])]
        error = [position - s.pose[:3, 3]]
        if orientation is not None:
            rotation = s.pose[:3, :3]
            if self.options.orientation == 'full':
                pick.insert(0, length * np.hstack([np.eye(3), np.zeros((3, 3))]))
                error.insert(0, length * rotation_vector(quaternion_to_matrix(orientation)
                                                         @ rotation.T))
            else:   # the tip's x axis onto the target's: two rotation components across it
                axis, wanted = rotation[:, 0], quaternion_to_matrix(orientation)[:, 0]
                across = rotation[:, 1:].T
                turn = np.cross(axis, wanted)
                angle = math.atan2(float(np.linalg.norm(turn)), float(axis @ wanted))
                turn = turn / np.linalg.norm(turn) * angle if angle > 1e-15 else turn
                pick.insert(0, length * np.hstack([across, np.zeros((2, 3))]))
                error.insert(0, length * across @ turn)
        return np.vstack(pick), np.concatenate(error)

    def _on_target(self, s: _State, position, orientation) -> bool:
        opts = self.options
        if np.linalg.norm(s.pose[:3, 3] - position) > opts.tip_tolerance:
            return False
        return (orientation is None
                or self._orientation_error(s.pose, orientation) <= opts.orientation_tolerance)

    def _orientation_error(self, pose, orientation) -> float:
        if orientation is None:
            return math.nan
        rotation = pose[:3, :3]
        target = quaternion_to_matrix(orientation)
        if self.options.orientation == 'full':
            return float(np.linalg.norm(rotation_vector(target @ rotation.T)))
        return math.acos(float(np.clip(rotation[:, 0] @ target[:, 0], -1.0, 1.0)))

    def _step_program(self, s: _State, reference, u0, g, a, e):
        """
        Return the length step d (m), whether it is a nearest-point (phase 1) step, multipliers.

        In z = d / length_scale: min 1/2 z^T B z + grad^T z (B: the Lagrangian's Hessian,
        the objective |l + d - l_ref|^2 / ls^2 + w |(u0 + G d) / fs|^2 's Gauss-Newton one at
        first) subject to A d = e and the bounds on l + d, u0 + G d and |d| (trust box); if no
        z meets A d = e within them, min |A d - e|^2 under the same bounds (the objective's
        Gauss-Newton Hessian, times 1e-8 of the larger of 1 and the mean of its own diagonal,
        regularises its Hessian, not its minimiser). The multipliers are those of A d = e
        (None in phase 1).
        """
        opts, lengths = self.options, s.lengths
        ls, fs, w = opts.length_scale, opts.force_scale, opts.force_weight
        gz = g * ls / fs                              # du / dz in force scales
        newton = np.eye(lengths.size) + w * gz.T @ gz
        gradient = (lengths - reference) / ls + w * gz.T @ (u0 / fs)
        if s.hessian is None or s.nearest:
            s.hessian = newton
        box = min(opts.max_step, s.radius)
        low = np.maximum(self.low - lengths, -box) / ls
        high = np.minimum(self.high - lengths, box) / ls
        inequality = np.vstack([np.eye(lengths.size), -np.eye(lengths.size), gz, -gz])
        bound = np.concatenate([high, -low, (self.pull - u0) / fs, (self.push + u0) / fs])
        az = a * ls
        inside = _inside_qp(s.hessian, gradient, az, e, inequality, bound)
        if inside is not None:
            return ls * inside[0], False, inside[1]
        z = _equality_qp(s.hessian, gradient, az, e, inequality, bound)
        if z is not None:
            active = inequality @ z >= bound - 1e-9 * (1.0 + np.abs(bound))
            normals = np.vstack([az, inequality[active]])
            multipliers = np.linalg.lstsq(normals.T, -(s.hessian @ z + gradient),
                                          rcond=None)[0][:az.shape[0]]
            return ls * z, False, multipliers
        # Bounds the start already breaks (linearised forces) are kept from getting worse and
        # pulled back as least-squares rows, weighed by RESTORE_WEIGHT.
        broken = RESTORE_WEIGHT * inequality[bound < 0.0]
        excess = RESTORE_WEIGHT * bound[bound < 0.0]
        normal = az.T @ az + broken.T @ broken      # regularised relative to its size
        nearest = _lsi(normal + 1e-8 * max(1.0, np.trace(normal) / lengths.size) * newton,
                       -az.T @ e - broken.T @ excess,
                       inequality, np.maximum(bound, 0.0))
        if nearest is None:
            nearest = np.zeros(lengths.size)
        # What the step would take off the tip distance, by its linearisation: below
        # DISTANCE_GAIN tip tolerances (and no force to pull back) the distance is stationary.
        s.gain = math.inf if broken.size else float(
            np.linalg.norm(e) - np.linalg.norm(e - az @ nearest))
        return ls * nearest, True, None

    def _active(self, lengths, forces) -> tuple[str, ...]:
        names, opts = self.problem.rod_names, self.options
        slack = 1e-9 + 10.0 * opts.step_tolerance
        out = [f'{n} min length' for n, v, lo in zip(names, lengths, self.low) if v <= lo + slack]
        out += [f'{n} max length' for n, v, hi in zip(names, lengths, self.high)
                if v >= hi - slack]
        out += [f'{n} max force' for n, f, pull in zip(names, forces, self.pull)
                if f >= pull * (1.0 - 1e-6)]
        out += [f'{n} max push' for n, f, push in zip(names, forces, self.push)
                if -f >= push * (1.0 - 1e-6)]
        return tuple(sorted(out))

    def _force_excess(self, forces: np.ndarray) -> np.ndarray:
        """Return each rod's force beyond its limits (N; negative within): pull, or push."""
        return np.maximum(forces - self.pull, -forces - self.push)

    def _objective(self, lengths, forces, reference) -> float:
        opts = self.options
        return float(np.sum(((lengths - reference) / opts.length_scale) ** 2)
                     + opts.force_weight * np.sum((forces / opts.force_scale) ** 2))

    def _common(self, s: _State, position, orientation, reference) -> dict:
        """Return the fields of an ``InverseResult`` at the iterate s."""
        forces = s.x[self.problem.dof:].copy()
        return dict(
            target_position=position, target_orientation=orientation,
            tip_position=s.pose[:3, 3].copy(), tip_rotation=s.pose[:3, :3].copy(),
            position_error=float(np.linalg.norm(s.pose[:3, 3] - position)),
            orientation_error=self._orientation_error(s.pose, orientation), rod_forces=forces,
            iterations=s.iterations, active_limits=self._active(s.lengths, forces),
            objective=self._objective(s.lengths, forces, reference))

    def _outcome(self, s: _State, reason, position, orientation, reference, started):
        common = self._common(s, position, orientation, reference)
        forces, tip, distance = (common['rod_forces'], common['tip_position'],
                                 common['position_error'])
        over = self._force_excess(forces)
        if reason in (REACHED, UNREACHABLE) and s.factor is not None:
            # The robot rests only at a stable equilibrium: an unstable answer is none.
            check = stability(self.problem, s.x, s.lengths, s.factor.jacobian)
            common.update(stability=check)     # its eigenvalue computed when read
            if not check.stable:
                why = ('the equilibrium that ' + ('reaches the target' if reason == REACHED
                                                  else 'comes nearest')
                       + f' is unstable (smallest scaled stiffness eigenvalue '
                         f'{check.min_eigenvalue:.3g}): the robot would not rest there')
                if reason == REACHED:
                    return InverseResult(converged=False, reachable=False, reason=why,
                                         solve_time_s=time.perf_counter() - started, **common)
                s.best = (distance, tip, s.lengths.copy())   # where its rods put the robot
                reason = why
        if reason == REACHED and np.max(over) > FORCE_SLACK:
            reason = (f'reached, but the force of {self.problem.rod_names[int(np.argmax(over))]} '
                      f'exceeds its limit by {np.max(over):.3g} N ({FORCE_LIMITS})')
        if reason in (REACHED, UNREACHABLE):
            self._final = s.x, s.lengths, s.factor and s.factor.jacobian
        if reason == REACHED:
            result = self._result(s)
            self.last, self._answer = result, (self.problem.load_version, s)
            return InverseResult(converged=True, reachable=True, reason=REACHED,
                                 lengths=s.lengths.copy(), result=result,
                                 solve_time_s=time.perf_counter() - started, **common)
        if reason == UNREACHABLE and np.max(over) > FORCE_SLACK:
            reason = (f'the rod forces cannot be kept within their limits ({FORCE_LIMITS}): '
                      f'{self.problem.rod_names[int(np.argmax(over))]} at '
                      f'{forces[int(np.argmax(over))]:.3g} N at the stationary point')
        if reason == UNREACHABLE:
            what = ('outside the limits or the workspace: nearest reachable tip '
                    f'({", ".join(f"{v:.6f}" for v in tip)}) m, {1e3 * distance:.3f} mm away')
            return InverseResult(converged=True, reachable=False, reason=what, nearest=tip,
                                 nearest_lengths=s.lengths.copy(), distance=distance,
                                 solve_time_s=time.perf_counter() - started, **common)
        best = s.best or (distance, tip, s.lengths)
        # An iterate need not be an equilibrium: the nearest tip is where its command puts it.
        landed = self.solver.solve(best[2])
        if landed.converged:
            self._final = landed.x, landed.lengths, landed.jacobian
            nearest = self.kinematics.pose_and_jacobian(landed.q)[0][:3, 3]
            best = (float(np.linalg.norm(nearest - position)), nearest, best[2])
        return InverseResult(converged=False, reachable=False, reason=reason, nearest=best[1],
                             nearest_lengths=best[2], distance=best[0],
                             solve_time_s=time.perf_counter() - started, **common)

    def _result(self, s: _State) -> StaticResult:
        """Return the forward result of the answer: (x, l) is an equilibrium of its lengths."""
        newton = Newton(self.problem, self.solver.options)
        run = Run(reason=SOLVED, x=s.x.copy(), norm=s.norm, residual=s.r, factor=s.factor)
        return self.solver._result(newton, run, s.lengths.copy(), 0, 0.0)

    def _check_target(self, position, orientation):
        position = np.asarray(position, dtype=float).reshape(-1)
        if position.size != 3 or not np.all(np.isfinite(position)):
            raise ValueError(f'tip: expected 3 finite numbers (m), got {position.tolist()}')
        if orientation is None:
            return position, None
        return position, unit_quaternion(orientation)

    def _failed(self, position, orientation, reason, started) -> InverseResult:
        k = self.problem.active_index.size
        return InverseResult(
            converged=False, reachable=False, reason=reason, target_position=position,
            target_orientation=orientation, tip_position=np.full(3, math.nan),
            tip_rotation=np.full((3, 3), math.nan), position_error=math.nan,
            orientation_error=math.nan, rod_forces=np.full(k, math.nan), iterations=0,
            solve_time_s=time.perf_counter() - started, active_limits=(), objective=math.nan,
            distance=math.nan)


def unit_quaternion(orientation, name: str = 'orientation') -> np.ndarray:
    """
    Return a target orientation x, y, z, w normalised; ValueError unless a unit quaternion.

    Its norm must be within ``UNIT_TOLERANCE`` of 1 (the inverse node's and the CLI's rule);
    the message names ``name``. The norm is taken without overflow, so 1e300 is refused quietly.
    """
    orientation = np.asarray(orientation, dtype=float).reshape(-1)
    finite = orientation.size == 4 and np.all(np.isfinite(orientation))
    norm = math.hypot(*orientation) if finite else math.nan
    if not abs(norm - 1.0) <= UNIT_TOLERANCE:
        raise ValueError(f'{name}: expected a unit quaternion qx, qy, qz, qw (norm within '
                         f'{UNIT_TOLERANCE:g} of 1), got {orientation.tolist()}')
    return orientation / norm


def _inside_qp(hessian, gradient, a, e, inequality, bound
               ) -> tuple[np.ndarray, np.ndarray] | None:
    """
    Return z and the multipliers of ``_equality_qp``'s program where no inequality binds.

    Its KKT system [H A^T; A 0] (z, y) = (-g, e), one solve: the program's minimiser where
    every C z < c holds strictly (within ``_step_program``'s 1e-9 slack), and y the
    multipliers of A z = e. None where an inequality binds, A is rank-deficient (QR of A^T,
    as ``_equality_qp``; more rows than columns) or H is not positive definite: those take
    the general program.
    """
    k, n = a.shape
    if k > n:
        return None
    tri = dgeqrf(a.T)[0][:k]
    diagonal = np.abs(np.diag(tri))
    if diagonal.min() <= 1e-10 * max(diagonal.max(), 1e-300):
        return None
    kkt = np.zeros((n + k, n + k))
    kkt[:n, :n], kkt[:n, n:], kkt[n:, :n] = hessian, a.T, a
    try:
        np.linalg.cholesky(hessian)     # H positive definite: the KKT point is the minimiser
        solution = np.linalg.solve(kkt, np.concatenate([-gradient, e]))
    except np.linalg.LinAlgError:
        return None
    z = solution[:n]
    if not np.all(inequality @ z < bound - 1e-9 * (1.0 + np.abs(bound))):
        return None
    return z, solution[n:]


def _equality_qp(hessian, gradient, a, e, inequality, bound) -> np.ndarray | None:
    """
    Solve min 1/2 z^T H z + g^T z s.t. A z = e, C z <= c; None if infeasible.

    The equality is eliminated by QR of A^T (z = z_p + N w, N a null-space basis), the rest
    is ``_lsi``; a rank-deficient A (fewer directions than constraints) counts as infeasible.
    """
    k = a.shape[0]
    if k > a.shape[1]:
        return None
    basis, tri = np.linalg.qr(a.T, mode='complete')
    diagonal = np.abs(np.diag(tri[:k]))
    if diagonal.min() <= 1e-10 * max(diagonal.max(), 1e-300):
        return None
    particular = basis[:, :k] @ np.linalg.solve(tri[:k].T, e)
    null = basis[:, k:]
    if null.shape[1] == 0:
        ok = np.all(inequality @ particular <= bound + 1e-9)
        return particular if ok else None
    w = _lsi(null.T @ hessian @ null, null.T @ (hessian @ particular + gradient),
             inequality @ null, bound - inequality @ particular)
    return None if w is None else particular + null @ w


def _lsi(hessian, gradient, inequality, bound) -> np.ndarray | None:
    """
    Solve min 1/2 z^T H z + g^T z s.t. C z <= c (H positive definite); None if infeasible.

    None also where H is not positive definite to rounding.

    With H = L L^T and v = L^T (z - z0), z0 = -H^-1 g, it is the least distance program
    min |v| s.t. (C L^-T) v <= c - C z0, solved by NNLS (Lawson and Hanson, ch. 23).
    """
    try:
        chol = np.linalg.cholesky(hessian)
    except np.linalg.LinAlgError:       # not positive definite to rounding: no step
        return None
    z0 = -np.linalg.solve(hessian, gradient)
    g = np.linalg.solve(chol, inequality.T).T          # C L^-T
    h = bound - inequality @ z0
    if np.all(h >= 0.0):
        return z0
    # LDP: min |v| s.t. G' v >= h', G' = -g, h' = -h; NNLS on E = [G'^T; h'^T], f = e_{n+1}.
    n = hessian.shape[0]
    scale = max(1.0, float(np.max(np.abs(h))))
    matrix = np.vstack([-g.T, -h[None, :] / scale])
    target = np.zeros(n + 1)
    target[-1] = 1.0
    from scipy.optimize import nnls     # 0.2 s to import: only a constrained step needs it
    weights, residual = nnls(matrix, target, maxiter=50 * matrix.shape[1])
    r = matrix @ weights - target
    if residual <= 1e-10 or abs(r[-1]) <= 1e-12:
        return None
    v = -r[:n] / r[-1] * scale
    z = z0 + np.linalg.solve(chol.T, v)
    if np.any(inequality @ z > bound + 1e-8 * (1.0 + np.abs(bound))):
        return None
    return z
