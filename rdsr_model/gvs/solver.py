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
Newton solver for the statics, with line search, warm start and continuation.

The unknowns are x = (q, u) and the residual r(x) is the equilibrium (12) with
the length rows (16)-(17), r = (K q + B u - Q_e, l(q) - l_cmd); its analytic
Jacobian J comes with it (statics.py). The loads enter scaled by s in [0, 1].
Steps solve the scaled system

    (R J C) y = -R r,    dx = C y,

R = diag(1 / row scale) (stiffness diagonal, rest lengths), C = diag(column
scale) (1 for q, the backbone's axial stiffness for u). Convergence is
|R r|_inf <= tolerance; the line search's merit is m = |R r|_2^2.

One Newton run (``Newton``: ``init``, then ``step`` until ``terminate``):

- step: dx from the last factorisation of R J C (Broyden-updated by the full
  steps taken on it since), damped to alpha = min(1, max_step / |dq|_inf);
- line search: backtrack alpha by halves until m decreases (Armijo, 1e-4) or
  the trial converges; a stale factorisation gets one trial only;
- Jacobian reuse: a trial is evaluated with its J when the step is damped or
  the last step contracted |R r|_inf by less than ``REFRESH_RATIO``, and the
  accepted trial is refactored; otherwise the factorisation is kept (a chord
  step), and refreshed at x after a slow or failed chord step;
- terminate: line search stalled, residual not finite, singular Jacobian,
  converged, time budget, iteration cap (checked in this order).

The Jacobian's factorisation outlives a solve: warm solves go on with it
(chord, then Broyden steps: ``Newton.direction``) until a step contracts too
little, so most warm solves evaluate no Jacobian at all. With numba, a warm
solve's predictor and Broyden steps run in one compiled call, the residual
included (``StaticsProblem.warm_solve``); where it gives up (a step damped or
slow), the Python solver goes on from its last iterate with J refreshed. That
call is not cut short by the time budget: it takes at most ``WARM_STEPS``
residuals (under a millisecond on the paper's strains, a few on the full ones).
A warm solve that takes more residuals than the first one on its factorisation
plus ``WARM_SLOWDOWN`` refreshes J at its solution, for the solves to come.
Cold solves run on the same call: the command met without loads from rest on J
at rest (made once: it is the same for every command), then each load step's
corrector, Newton's step and Broyden steps on J at the tangent predictor. Where
one gives up, the Python solver goes on (the unloaded stage from rest, a
corrector from its last iterate, under the same caps).

One solve (``StaticsSolver.solve``) follows a path from a solved state to the
command, on that state's branch (``_follow``): a straight path in the command and
the load scale s, t from 0 to 1. Each step predicts along the tangent dx/dt =
-J^-1 dr/dt (after the first, on the quadratic with that tangent through the
state solved before), and its corrector must converge within
``LOAD_STEP_ITERATIONS`` and stay within ``LOAD_STEP_DRIFT`` of the prediction
(a longer way means another branch); a step that fails halves, an easy one lets
the next double. On the load path a step whose first Newton step would be damped
halves at once, and a compiled corrector that gives up is run again from its
iterate on J there before Python's Newton goes on. The starts, in turn:

1. a converged result of this same problem (same load version): the command
   path from it, with the load held. Its first step is the warm start above: the
   tangent predictor on the kept factorisation, then chord and Broyden steps (the
   compiled call, and Python's Newton from where it gave up); later steps are
   corrected compiled, Python's Newton going on only at the smallest step. A
   step that cannot be made smaller than 2^-``continuation_depth`` ends the
   branch there (``BRANCH_ENDS``, the result's ``branch_end``): a fold in the
   command, where the robot snaps through, or nearly one; the next start answers.
   After a load change, that result's x is first solved at its own command under
   the new loads;
2. the straight, unloaded state: cold solves first meet the command at s = 0,
   then follow the loads from s = 0 to 1 on that equilibrium's branch (the load
   path), so a cold solve returns the equilibrium connected to the unloaded
   state. There a load step that cannot be made small enough is a limit point:
   the path is then followed by pseudo-arclength continuation in (x, s) past the
   folds (``_pass_limit_points``), and the result lists the load fractions at
   which s turned back; a fold the arc steps cannot pass either is reported. An
   arc step's corrector may move at most ``ARC_DISTANCE`` of the step from its
   prediction: between folds close together, a longer move jumps branches.
   Where the unloaded stage fails, the path from rest to the command at the full
   load.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dgecon, dgetrf, dgetrs

from .statics import StaticsProblem

REFRESH_RATIO = 0.05  # refresh the Jacobian after a step that contracts the residual less
BROYDEN_GUARD = 0.1   # smallest |denominator| of a Broyden step; below it, a chord step
WARM_CONTRACTION = 0.2   # the compiled warm path's REFRESH_RATIO (bench_statics: 0.05-0.5)
WARM_SLOWDOWN = 1        # evaluations past the factorisation's first solve's (bench_statics)
LINE_SEARCH_TRIALS = 12
ARMIJO = 1e-4  # sufficient decrease of the merit, per unit step

CONVERGED = 'converged'
STALLED = 'line search failed to reduce the residual'
NOT_FINITE = 'non-finite residual'
SINGULAR = 'singular Jacobian'
STALE = 'the factorisation wants refreshing'
LIMIT_POINT = 'limit point: the path turns back (snap-through)'
OUT_OF_TIME = 'gave up at the time budget'
BRANCH_ENDS = 'the branch cannot be followed further (a fold, or a command it cannot meet)'
LOAD_STEP_ITERATIONS = 8  # a corrector that needs more has likely left the branch
LOAD_STEP_DRIFT = 0.5  # largest coordinate change from the prediction on one load step
LOAD_STEP_EASY = 3  # a step this easy lets the next one double
ARC_DISTANCE = 0.5  # an arc step's corrector moves at most this share of the step
ARC_STEPS = 400  # arc-length steps a load path may take
PATH_UNFINISHED = f'the load path did not reach the full load in {ARC_STEPS} arc-length steps'


class SolverError(RuntimeError):
    """A solve did not converge; the message says why."""


@dataclass(frozen=True)
class SolverOptions:
    """Tolerance, limits and strategy of a solve; checked on construction."""

    tolerance: float = 1e-10  # on the scaled residual (rad, strain, relative length)
    max_iterations: int = 40  # per Newton run
    max_step: float = 2.0  # largest change of one coordinate per iteration (bench_max_step)
    continuation_depth: int = 6  # halvings of the command/load step on failure
    warm_start: bool = True
    min_length_ratio: float = 0.5  # accepted rod lengths, as fractions of the rest lengths
    max_length_ratio: float = 2.0
    time_budget: float = 0.0  # wall time (s) a solve may take; 0: no limit

    def __post_init__(self):
        if not 0.0 < self.tolerance < 1e-2:
            raise ValueError(f'tolerance: {self.tolerance}; accepted range (0, 0.01)')
        if not 1 <= self.max_iterations <= 10000:
            raise ValueError(f'max_iterations: {self.max_iterations}; accepted range [1, 10000]')
        if not 0.0 < self.max_step <= 10.0:
            raise ValueError(f'max_step: {self.max_step}; accepted range (0, 10]')
        if not 0 <= self.continuation_depth <= 20:
            raise ValueError(
                f'continuation_depth: {self.continuation_depth}; accepted range [0, 20]'
            )
        if not 0.0 < self.min_length_ratio <= 1.0 <= self.max_length_ratio < np.inf:
            raise ValueError(
                f'min_length_ratio, max_length_ratio: {self.min_length_ratio}, '
                f'{self.max_length_ratio}; accepted 0 < min <= 1 <= max, finite'
            )
        if not 0.0 <= self.time_budget < np.inf:
            raise ValueError(f'time_budget: {self.time_budget}; accepted: 0 (no limit) or more')


class Factor(NamedTuple):
    """LU factors of the scaled Jacobian R J C, its 1-norm, and J itself (unscaled)."""

    lu: np.ndarray
    piv: np.ndarray
    norm_1: float
    jacobian: np.ndarray


def factorise(problem: StaticsProblem, jac: np.ndarray) -> Factor | None:
    """Factor the scaled Jacobian R J C; None if singular or not finite."""
    scaled = jac * problem.jacobian_scale
    lu, piv, info = dgetrf(scaled)
    if info != 0 or not np.isfinite(lu).all():
        return None
    return Factor(lu, piv, np.abs(scaled).sum(axis=0).max(), jac)


def newton_step(problem: StaticsProblem, factor: Factor, r: np.ndarray) -> np.ndarray:
    """Return dx = C y, where (R J C) y = -R r."""
    y, _ = dgetrs(factor.lu, factor.piv, -r / problem.row_scale)
    return problem.col_scale * y


def condition(factor: Factor | None) -> float:
    """Estimate the 1-norm condition number of R J C; inf without a factorisation."""
    if factor is None:
        return float('inf')
    rcond, info = dgecon(factor.lu, factor.norm_1, norm='1')
    return 1.0 / rcond if info == 0 and rcond > 0 else float('inf')


def _solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """Solve a (bordered) system by LU; None if singular or not finite."""
    lu, piv, info = dgetrf(matrix)
    if info != 0 or not np.isfinite(lu).all():
        return None
    return dgetrs(lu, piv, rhs)[0]


def _fold(before: np.ndarray, after: np.ndarray, rate_before: float, rate_after: float
          ) -> float:
    """
    Return the path parameter at the fold between two path points z = (y, t).

    t along the step is the cubic Hermite interpolant of t and dt/da (the tangents' t
    components) over the chord; the fold is its extremum, where dt/da changes sign.
    """
    t0, t1, chord = before[-1], after[-1], float(np.linalg.norm(after - before))
    d0, d1 = chord * rate_before, chord * rate_after  # dt/dtau, tau = a / chord in [0, 1]
    # d/dtau of the Hermite cubic: a tau^2 + b tau + c.
    roots = np.roots([6.0 * (t0 - t1) + 3.0 * (d0 + d1), -6.0 * (t0 - t1) - 4.0 * d0 - 2.0 * d1,
                      d0])
    # d0, d1 have opposite signs: one root in [0, 1]; take the one nearest it.
    tau = float(np.clip(min(roots, key=lambda r: abs(r - np.clip(r.real, 0.0, 1.0))).real,
                        0.0, 1.0))
    h00, h10 = 2 * tau**3 - 3 * tau**2 + 1, tau**3 - 2 * tau**2 + tau
    h01, h11 = -2 * tau**3 + 3 * tau**2, tau**3 - tau**2
    return float(h00 * t0 + h10 * d0 + h01 * t1 + h11 * d1)


class _Path(NamedTuple):
    """
    The straight path from (lengths0, s0) to (lengths1, s1), at t in [0, 1].

    A cold solve's load path holds the command and scales the loads from 0 to 1; a warm
    solve's command path holds the loads and moves the command.
    """

    lengths0: np.ndarray
    lengths1: np.ndarray
    s0: float
    s1: float

    def at(self, t: float) -> tuple[np.ndarray, float]:
        """Return the command and the load scale at t (exactly the end's at t = 1)."""
        if t == 1.0:
            return self.lengths1, self.s1
        return (self.lengths0 + t * (self.lengths1 - self.lengths0),
                self.s0 + t * (self.s1 - self.s0))

    def rate(self, problem: StaticsProblem, x: np.ndarray) -> np.ndarray:
        """
        Return dr/dt at x: (s1 - s0) dr/ds, and the command's change on the length rows.

        That is -(lengths1 - lengths0) times the rods' stretch (``command_stretch``).
        """
        rate = ((self.s1 - self.s0) * problem.load_rate(x) if self.s1 != self.s0
                else np.zeros(problem.size))
        rate[problem.dof:] -= (self.lengths1 - self.lengths0) * problem.command_stretch(x)
        return rate

    @property
    def name(self) -> str:
        """Say what the path moves: the load, the command or both."""
        if np.array_equal(self.lengths0, self.lengths1):
            return 'load'
        return 'command step' if self.s1 == self.s0 else 'command and load'


@dataclass(frozen=True, eq=False, repr=False)
class WarmStart:
    """
    What a later solve may reuse from a converged one; opaque to callers.

    The solved x at the command ``lengths``, and r(x) with the factorisation
    of R J C at x, valid for ``problem`` at ``load_version`` only. Its arrays
    belong to it: nothing modifies them.
    """

    problem: StaticsProblem
    load_version: int
    lengths: np.ndarray
    x: np.ndarray
    residual: np.ndarray
    factor: Factor
    condition: float    # of the factorisation (``condition``), kept while it is
    # Residual evaluations of the first compiled warm solve on this factorisation (0: none yet).
    baseline: int = 0

    def fits(self, problem: StaticsProblem) -> bool:
        """Tell whether x has the size of the problem's unknowns."""
        return self.x.size == problem.size

    def current(self, problem: StaticsProblem) -> bool:
        """Tell whether this is of ``problem`` at its load version (its r and LU still hold)."""
        return self.problem is problem and self.load_version == problem.load_version

    def predict(self, problem: StaticsProblem, lengths: np.ndarray) -> np.ndarray | None:
        """
        Return the tangent predictor for a new command, or None unless ``current``.

        The length rows of r shift by the command change (times the rods' stretch); one
        Newton step with the saved factorisation follows.
        """
        if not self.current(problem):
            return None
        r = self.residual.copy()
        r[problem.dof:] += (self.lengths - lengths) * problem.command_stretch(self.x)
        return self.x + newton_step(problem, self.factor, r)


@dataclass
class StaticResult:
    """Outcome of a solve. ``x`` is None unless converged: no shape without convergence."""

    converged: bool
    reason: str
    iterations: int  # Newton steps (each one residual evaluation)
    jacobian_evaluations: int
    residual_norm: float  # scaled, max norm
    residual_norm_unscaled: float  # 2-norm of the raw residual
    condition: float  # 1-norm estimate, of the factorisation in use (``jacobian``)
    solve_time_s: float
    continuation_steps: int
    lengths: np.ndarray
    x: np.ndarray | None = None
    # Load fractions at which the load path turned back (snap-through folds it passed).
    limit_points: tuple[float, ...] = ()
    # Where the warm start's branch could not be followed further, as a fraction of the command
    # step (a fold, where the robot snaps through, or nearly one); the answer is then the next
    # start's, on the unloaded state's branch.
    branch_end: float | None = None
    problem: StaticsProblem | None = field(default=None, repr=False)
    warm_start: WarmStart | None = field(default=None, repr=False)  # None unless converged
    # J of the factorisation in use: at the solution, a step before it, or (warm solves that
    # reused it) at an earlier solve's iterate.
    jacobian: np.ndarray | None = field(default=None, repr=False)

    @property
    def q(self) -> np.ndarray:
        """Return the generalized coordinates; raise SolverError unless converged."""
        return self.require().x[: self.problem.dof]

    @property
    def rod_forces(self) -> np.ndarray:
        """Force of every rod (N, positive pulls; zero for free rods)."""
        return self.problem.split(self.require().x)[1]

    def require(self) -> 'StaticResult':
        """Return this result if converged; raise SolverError with the reason otherwise."""
        if not self.converged:
            raise SolverError(self.reason)
        return self


@dataclass(slots=True)
class NewtonState:
    """Iteration state of one Newton run, for the command and load scale it solves."""

    lengths: np.ndarray
    load_scale: float
    x: np.ndarray
    r: np.ndarray
    norm: float  # |R r|_inf
    factor: Factor | None  # of R J C, at x if fresh, else at an earlier iterate
    fresh: bool = True
    slow: bool = False  # the last step contracted the norm by less than REFRESH_RATIO
    stalled: bool = False  # the line search found no decrease with a fresh factor
    iterations: int = 0  # residual evaluations of trial points
    jacobians: int = 1
    limit: int = 0  # the most iterations of this run (``Newton.init``)
    steps: list = field(default_factory=list)  # scaled full steps since the factorisation


class Run(NamedTuple):
    """Outcome of one Newton run, or of a continuation that gave up before running."""

    reason: str
    x: np.ndarray
    norm: float = np.inf
    residual: np.ndarray | None = None
    factor: Factor | None = None
    # Path fractions of the folds on the way; where the branch ends (``BRANCH_ENDS``), of its end.
    limit_points: tuple[float, ...] = ()

    @property
    def converged(self) -> bool:
        """Tell whether the run met the tolerance."""
        return self.reason == CONVERGED


class Newton:
    """Newton's method with Jacobian reuse and a line search on r(x) = 0 (module docstring)."""

    def __init__(
        self, problem: StaticsProblem, options: SolverOptions, deadline: float = np.inf,
        budget: float | None = None
    ):
        self.problem = problem
        self.options = options
        self.deadline = deadline  # perf_counter time at which runs give up
        # s, the time they had, for the reason they give up with (default the options')
        self.budget = options.time_budget if budget is None else budget
        self.iterations = 0  # over all runs
        self.jacobians = 0

    def expired(self) -> bool:
        """Tell whether the time budget is used up."""
        return time.perf_counter() > self.deadline

    def budget_reason(self) -> str:
        """Say that a solve gave up at its time budget."""
        return f'{OUT_OF_TIME} of {1e3 * self.budget:g} ms'

    def run(self, x0: np.ndarray, lengths: np.ndarray, load_scale: float,
            factor: Factor | None = None, limit: int | None = None) -> Run:
        """
        Iterate from x0 until a check stops the run; count its work (``init``: factor).

        ``limit``: the most iterations (default: the options' ``max_iterations``).
        """
        state = self.init(x0, lengths, load_scale, factor, limit)
        while (reason := self.terminate(state)) is None:
            self.step(state)
        self.iterations += state.iterations
        self.jacobians += state.jacobians
        return Run(reason=reason, x=state.x, norm=state.norm, residual=state.r,
                   factor=state.factor)

    def init(self, x0: np.ndarray, lengths: np.ndarray, load_scale: float,
             factor: Factor | None = None, limit: int | None = None) -> NewtonState:
        """
        Evaluate r and J at x0 and factor R J C.

        Given a ``factor`` (of J near x0: a warm start's), evaluate r alone and start with
        chord steps on it; a slow or failed one refreshes J. ``limit``: the most iterations
        (default: the options' ``max_iterations``).
        """
        x = x0.copy()
        p = self.problem
        limit = self.options.max_iterations if limit is None else limit
        if factor is not None:
            r = p.residual(x, lengths, load_scale)
            return NewtonState(lengths=lengths, load_scale=load_scale, x=x, r=r,
                               norm=p.scaled_norm(r), factor=factor, fresh=False, jacobians=0,
                               limit=limit)
        r, jac = p.evaluate(x, lengths, load_scale)
        norm = p.scaled_norm(r)
        factor = factorise(p, jac) if math.isfinite(norm) else None
        return NewtonState(lengths=lengths, load_scale=load_scale, x=x, r=r, norm=norm,
                           factor=factor, limit=limit)

    def terminate(self, s: NewtonState) -> str | None:
        """Return why the run stops at this state, or None to take another step."""
        if s.stalled:
            return STALLED
        if not math.isfinite(s.norm):
            return NOT_FINITE
        if s.factor is None:
            return SINGULAR
        if s.norm <= self.options.tolerance:
            return CONVERGED
        if self.expired():
            return self.budget_reason()
        if s.iterations >= s.limit:
            return f'no convergence in {s.limit} iterations'
        return None

    def step(self, s: NewtonState) -> None:
        """Take one damped Newton step with a line search; refactor or reuse J."""
        dx = self.direction(s)
        trial = self.line_search(s, dx, self.damping(dx))
        if trial is None:
            if s.iterations >= s.limit:     # the trials the run had left: ``terminate`` says so
                return
            if s.fresh:
                s.stalled = True
            else:
                self.refresh(s)  # retry from x with J(x)
            return
        x, r, jac = trial
        norm = self.problem.scaled_norm(r)
        s.slow = norm > REFRESH_RATIO * s.norm
        if jac is not None:
            s.x, s.r, s.norm = x, r, norm
            s.factor, s.fresh, s.steps = factorise(self.problem, jac), True, []
            return
        s.steps.append((x - s.x) / self.problem.col_scale)     # a full step (no J: alpha 1)
        s.x, s.r, s.norm = x, r, norm
        s.fresh = False
        if s.slow and s.norm > self.options.tolerance:
            self.refresh(s)

    def direction(self, s: NewtonState) -> np.ndarray:
        """
        Return the step: Newton's on a fresh factorisation, else Broyden's on the steps since.

        Broyden's good update of B0 = R J0 C by the full steps sigma_0..sigma_n taken since
        (Kelley's form, which stores the steps alone): z = -B0^-1 R r, then
        z += sigma_{j+1} (sigma_j . z) / |sigma_j|^2 for j < n, and the step is
        z / (1 - sigma_n . z / |sigma_n|^2). With no step yet, the chord step -B0^-1 R r.
        """
        p = self.problem
        dx = newton_step(p, s.factor, s.r)
        if not s.steps:
            return dx
        z = dx / p.col_scale
        for before, after in zip(s.steps, s.steps[1:]):
            z += after * ((before @ z) / (before @ before))
        last = s.steps[-1]
        denominator = 1.0 - (last @ z) / (last @ last)
        if not abs(denominator) > BROYDEN_GUARD:
            s.steps = []
            return dx
        return p.col_scale * (z / denominator)

    def damping(self, dx: np.ndarray) -> float:
        """Return the step length alpha <= 1 that changes no coordinate of q by over max_step."""
        dof = self.problem.dof
        biggest = np.max(np.abs(dx[:dof])) if dof else 0.0
        return min(1.0, self.options.max_step / biggest) if biggest > 0 else 1.0

    def line_search(self, s: NewtonState, dx: np.ndarray, alpha: float) -> tuple | None:
        """
        Backtrack along dx until the merit decreases enough or the trial converges.

        At most the iterations the run has left are tried. Return the accepted (x, r, J or
        None); None if no trial is accepted. The accepted trial gets its J when it will be
        refactored: the step is damped or the last was slow. The first trial, usually the one
        accepted, is evaluated with it; a backtracked one gets it only once accepted (on hard
        cases most trials are rejected).
        """
        p, tolerance = self.problem, self.options.tolerance
        merit = p.merit(s.r)
        for trial in range(min(LINE_SEARCH_TRIALS, max(1, s.limit - s.iterations))):
            want_jacobian = alpha < 1.0 or s.slow
            x = s.x + alpha * dx
            r, jac = p.evaluate(x, s.lengths, s.load_scale,
                                jacobian=want_jacobian and trial == 0)
            s.iterations += 1
            s.jacobians += want_jacobian and trial == 0
            merit_t = p.merit(r)
            if math.isfinite(merit_t) and (
                merit_t <= (1.0 - ARMIJO * alpha) * merit or p.scaled_norm(r) <= tolerance
            ):
                if want_jacobian and jac is None:
                    r, jac = p.evaluate(x, s.lengths, s.load_scale)
                    s.jacobians += 1
                return x, r, jac
            if not s.fresh:
                return None
            alpha *= 0.5
        return None

    def refresh(self, s: NewtonState) -> None:
        """Re-evaluate r and J at x and refactor (Broyden starts over on the new factor)."""
        s.r, jac = self.problem.evaluate(s.x, s.lengths, s.load_scale)
        s.jacobians += 1
        s.steps = []
        s.norm = self.problem.scaled_norm(s.r)
        if math.isfinite(s.norm):
            s.factor, s.fresh = factorise(self.problem, jac), True
        else:
            s.factor, s.fresh = None, False


class _Step(NamedTuple):
    """A command path's first step as the warm start took it (``StaticsSolver._follow``)."""

    predicted: np.ndarray   # the tangent predictor
    trial: Run | None       # the compiled run that gave up; None: Newton from the prediction
    factor: Factor | None   # the kept factorisation Newton's chord steps start on


class _Start(NamedTuple):
    """
    A start of a solve: a state, and the command and load scale it is at (None: a guess).

    ``solved``: the state's run if it is an equilibrium there (else it is met there first);
    ``first``: the first step of the path from it, as the warm start took it.
    """

    x: np.ndarray
    lengths: np.ndarray | None = None
    load_scale: float = 1.0
    solved: Run | None = None
    first: _Step | None = None

    @property
    def cold(self) -> bool:
        """Tell whether this is the straight, unloaded state."""
        return self.lengths is not None and self.load_scale == 0.0


class StaticsSolver:
    """Solves one problem for rod-length commands, keeping the branch it is on."""

    def __init__(self, problem: StaticsProblem, options: SolverOptions | None = None):
        self.problem = problem
        self.options = options or SolverOptions()
        self._rest = None       # (r, factor) at rest: ``_rest_start``
        o = self.options
        # The accepted range of each rod's command, as floats (``check_lengths``).
        self._bounds = tuple(zip((o.min_length_ratio * problem.rest_lengths).tolist(),
                                 (o.max_length_ratio * problem.rest_lengths).tolist()))

    def warm_up(self) -> StaticResult:
        """
        Solve near rest twice, cold then warm, without a time budget; return the warm result.

        Numba loads each compiled kernel from its cache on the first call (tens of ms): this
        makes those calls before any solve that is timed or budgeted, the residual's alone
        included (only Python's Newton calls it, which converging solves near rest don't).
        """
        untimed = StaticsSolver(self.problem, replace(self.options, time_budget=0.0))
        first = untimed.solve(self.problem.rest_lengths * 1.002)
        self.problem.residual(np.zeros(self.problem.size), first.lengths)
        return untimed.solve(self.problem.rest_lengths * 1.001, first)

    def check_lengths(self, lengths) -> np.ndarray:
        """Return the command as an array; raise ValueError naming a rod out of range."""
        p = self.problem
        lengths = np.asarray(lengths, dtype=float).reshape(-1)
        if lengths.size != p.active_index.size:
            raise ValueError(
                f'rod_lengths: expected {p.active_index.size} values '
                f'({", ".join(p.rod_names)}), got {lengths.size}'
            )
        for i, (value, (low, high)) in enumerate(zip(lengths.tolist(), self._bounds)):
            if not low <= value <= high:
                value = f'{value!r} m' if math.isfinite(value) else 'not finite,'
                raise ValueError(
                    f'rod_lengths[{p.rod_names[i]}]: {value} outside the accepted '
                    f'range [{low:.6g}, {high:.6g}] m'
                )
        return lengths

    def solve(self, lengths, initial: StaticResult | None = None,
              guess: np.ndarray | None = None, deadline: float = np.inf) -> StaticResult:
        """
        Solve for rod lengths (m, actuated rods in order).

        ``guess``, an x of this problem near the wanted equilibrium (e.g. another
        discretisation's answer, enriched), is tried first when given.

        Warm-starts from ``initial`` when given and converged: when it solved
        this same problem, the first step reuses its factored Jacobian (a
        tangent predictor, no evaluation). Cold solves meet the lengths without
        loads first, then add the loads. On failure, steps the command (and the
        load) from the last good state, and finally from the straight, unloaded
        state. It gives up at its ``time_budget``, or at ``deadline`` (a ``time.perf_counter``
        time: the caller's own budget) if that comes first.
        """
        # Trial states far from any equilibrium overflow; the runs report non-finite residuals.
        with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
            return self._solve(lengths, initial, guess, deadline)

    def solve_from(self, lengths, x: np.ndarray, factor: Factor) -> StaticResult:
        """
        Solve for rod lengths near a state x, with a factorisation of R J C near x.

        For a state and a factorisation made elsewhere (another discretisation's answer and
        its error estimate's Newton step, ``strain_selection``): the warm path's chord and
        Broyden steps on it, compiled, then J at the solution for the warm solves to come;
        where they do not converge, ``solve`` with x as a guess.
        """
        p, start = self.problem, time.perf_counter()
        lengths = self.check_lengths(lengths)
        x = np.array(x, dtype=float).reshape(p.size)
        with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
            warm = WarmStart(p, p.load_version, lengths, x, p.residual(x, lengths), factor,
                             condition(factor))
            newton = Newton(p, self.options)
            run = self._compiled_warm(newton, warm, lengths)[0]
        if run is not None and run.converged:
            return self._result(newton, self._refactored(newton, run, lengths), lengths, 0,
                                time.perf_counter() - start, warm)
        return self.solve(lengths, guess=x)

    def _solve(self, lengths, initial: StaticResult | None, guess,
               deadline: float) -> StaticResult:
        start = time.perf_counter()
        lengths = self.check_lengths(lengths)
        budget = self.options.time_budget
        deadline = min(deadline, start + budget if budget > 0.0 else np.inf)
        newton = Newton(self.problem, self.options, deadline, max(0.0, deadline - start))
        steps = 0
        warm = initial.warm_start if self.options.warm_start and initial is not None else None
        if warm is not None and not warm.fits(self.problem):
            warm = None
        compiled, baseline, predicted = (self._compiled_warm(newton, warm, lengths)
                                         if guess is None else (None, 0, None))
        if compiled is not None and compiled.converged:
            return self._result(newton, compiled, lengths, 0, time.perf_counter() - start, warm,
                                baseline)
        starts = self._starts(lengths, warm, compiled, predicted)
        if guess is not None:
            starts.insert(0, _Start(x=np.array(guess, dtype=float).reshape(self.problem.size)))
        branch_end = None
        for origin in starts:
            run, n = self._attempt(newton, origin, lengths)
            steps += n
            if run.converged or newton.expired():
                break
            if not origin.cold and run.reason.startswith(BRANCH_ENDS):
                branch_end = run.limit_points[0]
        result = self._result(newton, run, lengths, steps, time.perf_counter() - start, warm)
        if branch_end is None or not result.converged:
            return result
        return replace(result, branch_end=branch_end)

    def _compiled_warm(self, newton: Newton, warm: WarmStart | None, lengths: np.ndarray
                       ) -> tuple[Run | None, int, np.ndarray | None]:
        """
        Run the warm start compiled (``StaticsProblem.warm_solve``): predictor, Broyden steps.

        For a warm start of this problem: after a load change (``WarmStart.current`` no
        longer), r at its x is evaluated anew under the new loads and its factorisation
        serves as well. Return the run (None without a warm start of this problem or without
        the compiled kernels; else converged or at the iterate where J wants refreshing), the
        factorisation's baseline (``WarmStart.baseline``) and the tangent predictor. A
        converged run at the same loads slower than the baseline by more than
        ``WARM_SLOWDOWN`` residuals comes with J refactored at its solution, and baseline 0
        (a load change needs more residuals whatever the factorisation, so it neither sets
        nor trips the baseline).
        """
        p, o = self.problem, self.options
        if warm is None or warm.problem is not p:
            return None, 0, None
        residual, evaluations = warm.residual, 0
        if not warm.current(p):
            residual, evaluations = p.residual(warm.x, warm.lengths), 1
        out = p.warm_solve(warm.x, residual, warm.lengths, lengths, warm.factor.lu,
                           warm.factor.piv, o.tolerance, o.max_step, o.max_iterations,
                           WARM_CONTRACTION, BROYDEN_GUARD)
        if out is None:
            return None, 0, None
        outcome, norm, x, r = out.outcome, out.norm, out.x, out.r
        evaluations += out.evaluations
        newton.iterations += evaluations - 1       # the predictor's is a start's evaluation
        if outcome == 'not finite' or not (math.isfinite(norm) and np.isfinite(x).all()):
            return Run(reason=NOT_FINITE, x=x), 0, out.predicted
        run = Run(reason=CONVERGED if outcome == 'converged' else STALE, x=x, norm=norm,
                  residual=r, factor=warm.factor)
        if not warm.current(p):         # a load change: not a measure of the factorisation
            return run, warm.baseline, out.predicted
        baseline = warm.baseline or evaluations
        if run.converged and evaluations > baseline + WARM_SLOWDOWN:   # J at the solution
            factor = factorise(p, p.evaluate(x, lengths)[1])
            newton.jacobians += 1
            if factor is not None:
                return run._replace(factor=factor), 0, out.predicted
        return run, baseline, out.predicted

    def _starts(self, lengths: np.ndarray, warm: WarmStart | None, compiled: Run | None,
                predicted: np.ndarray | None) -> list[_Start]:
        """
        List the starts: the warm state, then the straight, unloaded state.

        A warm state of this problem at its load version is solved: the command path from it
        (``_follow``) takes as its first step the warm start's own, the compiled run that gave
        up (Python's Newton goes on from its iterate) or, without the compiled kernels,
        Newton's chord steps from the tangent predictor. After a load change the compiled run's
        last iterate is a guess, then the warm state is met at its command under the new loads
        before the path. A compiled run that went non-finite leaves the path's first step to
        the path.
        """
        p = self.problem
        starts = []
        if warm is not None and warm.current(p):
            solved = Run(reason=CONVERGED, x=warm.x, norm=p.scaled_norm(warm.residual),
                         residual=warm.residual, factor=warm.factor)
            first = None
            if compiled is None:
                first = _Step(warm.predict(p, lengths), None, warm.factor)
            elif compiled.reason == STALE:
                first = _Step(predicted, compiled, None)
            starts.append(_Start(x=warm.x, lengths=warm.lengths, solved=solved, first=first))
        elif warm is not None:
            if compiled is not None and compiled.reason == STALE:
                starts.append(_Start(x=compiled.x))
            starts.append(_Start(x=warm.x, lengths=warm.lengths))
        starts.append(_Start(x=np.zeros(p.size), lengths=p.rest_lengths, load_scale=0.0))
        return starts

    def _attempt(self, newton: Newton, origin: _Start, lengths: np.ndarray) -> tuple[Run, int]:
        """
        Solve from a start: Newton from a guess; from a state, the path from it to the command.

        The straight, unloaded state meets the command without loads, then follows the load;
        where the unloaded stage fails, the path from rest to the command at the full load. A
        warm state follows the command path, met first at its own command if not solved there.
        """
        p = self.problem
        if origin.lengths is None:
            return newton.run(origin.x, lengths, 1.0), 0
        if origin.cold:
            # Cold: meet the lengths without loads (no kinematics), then follow the load.
            unloaded = self._compiled_unloaded(newton, lengths)
            if unloaded is not None and p.tree is None:
                return self._refactored(newton, unloaded, lengths), 0
            if unloaded is None:
                unloaded = newton.run(origin.x, lengths, 0.0)
            if unloaded.converged:
                if p.tree is None:
                    return unloaded, 0
                return self._follow(newton, unloaded, _Path(lengths, lengths, 0.0, 1.0))
            if newton.expired():
                return unloaded, 0
        solved = origin.solved
        if solved is None:
            solved = newton.run(origin.x, origin.lengths, origin.load_scale)
            if not solved.converged:
                return solved, 0
        if origin.load_scale == 1.0 and np.array_equal(origin.lengths, lengths):
            return solved, 0
        return self._follow(newton, solved, _Path(origin.lengths, lengths, origin.load_scale, 1.0),
                            origin.first)

    def _rest_start(self, newton: Newton) -> tuple[np.ndarray, Factor] | None:
        """
        Return r and the factorisation of R J C at rest (x = 0, rest lengths, no load).

        J there is [[K, B0], [B0^T, 0]]: no rod force, no load, so the same for every
        command; made on the first cold solve (and counted there). None if singular.
        """
        if self._rest is None:
            p = self.problem
            r, jac = p.evaluate(np.zeros(p.size), p.rest_lengths, 0.0)
            self._rest = (r, factorise(p, jac))
            newton.jacobians += 1
        return None if self._rest[1] is None else self._rest

    def _compiled_unloaded(self, newton: Newton, lengths: np.ndarray) -> Run | None:
        """
        Meet the command without loads in one compiled call, from rest (``_rest_start``).

        The predictor and Broyden steps on J at rest (``StaticsProblem.warm_solve``): the
        chord and Broyden steps Python's Newton takes from rest, which keep that factorisation
        while each step contracts well, none longer than ``max_step`` (Python's would be
        damped). None if not compiled or not converged (Python's Newton then runs).
        """
        p, o = self.problem, self.options
        rest = self._rest_start(newton) if p.compiled() else None
        if rest is None:
            return None
        r0, factor = rest
        r = r0.copy()
        r[p.dof:] += p.rest_lengths - lengths
        norm = p.scaled_norm(r)
        if norm <= o.tolerance:     # the command is the rest lengths
            return Run(reason=CONVERGED, x=np.zeros(p.size), norm=norm, residual=r, factor=factor)
        out = p.warm_solve(np.zeros(p.size), r0, p.rest_lengths, lengths, factor.lu,
                           factor.piv, o.tolerance, o.max_step, o.max_iterations,
                           WARM_CONTRACTION, BROYDEN_GUARD, load_scale=0.0,
                           predictor_cap=o.max_step)
        newton.iterations += out.evaluations
        if out.outcome != 'converged':
            return None
        return Run(reason=CONVERGED, x=out.x, norm=out.norm, residual=out.r, factor=factor)

    def _refactored(self, newton: Newton, run: Run, lengths: np.ndarray) -> Run:
        """Return the converged ``run`` with J at its solution (J at rest sees no rod force)."""
        factor = factorise(self.problem, self.problem.evaluate(run.x, lengths)[1])
        newton.jacobians += 1
        return run if factor is None else run._replace(factor=factor)

    def _at(self, newton: Newton, x: np.ndarray, lengths: np.ndarray, s: float
            ) -> tuple[np.ndarray, Factor] | None:
        """Return r and the factorisation of J at x (load scale s); None: singular, not finite."""
        p = self.problem
        r, jac = p.evaluate(x, lengths, s)
        newton.jacobians += 1
        factor = factorise(p, jac) if math.isfinite(p.scaled_norm(r)) else None
        return None if factor is None else (r, factor)

    def _compiled_corrector(self, newton: Newton, predicted: np.ndarray, lengths: np.ndarray,
                            s: float, at_prediction: tuple | None) -> Run | None:
        """
        Correct a load step's prediction at load scale s in one compiled call.

        From r and J's factorisation at the prediction (``at_prediction``, from ``_at``), the
        Newton step and Broyden steps on it (``StaticsProblem.warm_solve``), none longer than
        ``max_step`` (Python's would be damped), at most ``LOAD_STEP_ITERATIONS`` residuals.
        The run converged, or ``STALE`` at the iterate where J wants refreshing (a step damped
        or contracting too little), for Python's Newton to go on from; None where that is to
        start from the prediction (not compiled, the time budget used up, J singular, a
        residual not finite).
        """
        p, o = self.problem, self.options
        if not p.compiled() or newton.expired() or at_prediction is None:
            return None
        r, factor = at_prediction
        out = p.warm_solve(predicted, r, lengths, lengths, factor.lu, factor.piv, o.tolerance,
                           o.max_step, min(LOAD_STEP_ITERATIONS, o.max_iterations),
                           WARM_CONTRACTION, BROYDEN_GUARD, load_scale=s, predictor_cap=o.max_step)
        newton.iterations += out.evaluations
        if out.outcome == 'not finite' or not math.isfinite(out.norm):
            return None
        return Run(reason=CONVERGED if out.outcome == 'converged' else STALE, x=out.x,
                   norm=out.norm, residual=out.r, factor=factor)

    def _follow(self, newton: Newton, run: Run, path: _Path, first: _Step | None = None
                ) -> tuple[Run, int]:
        """
        Follow the branch of ``run``, solved at the path's start, to its end (t from 0 to 1).

        Each step predicts along the tangent dx/dt = -J^-1 dr/dt from the last factorisation,
        then corrects by Newton (compiled first, ``_compiled_corrector``; where that gives up,
        Python's goes on from its iterate); ``first`` is the first step as the warm start took
        it, whose Python part has a budget of its own (on a command path Python's Newton runs
        only there and at the smallest step, see below). A step is kept when the corrector
        converges within ``LOAD_STEP_ITERATIONS`` iterations and within ``LOAD_STEP_DRIFT``
        (largest coordinate change) of the prediction: a longer way means another branch.
        Otherwise the step halves; an easy step lets the next one double. Below
        2^-``continuation_depth`` the path turns back (or nearly): pseudo-arclength
        continuation takes over from the last solved state on the load path; a command path's
        branch cannot be followed further there (``BRANCH_ENDS``).
        """
        p = self.problem
        t, dt, steps = 0.0, 1.0, 0
        smallest = 0.5 ** self.options.continuation_depth
        load_path = path.name == 'load'
        behind = None       # (t, x) of the state solved before run's, on this path
        while t < 1.0:
            if newton.expired():
                return Run(reason=newton.budget_reason(), x=run.x), steps
            target = min(1.0, t + dt)
            lengths, s = path.at(target)
            before, warm_step = newton.iterations, first is not None
            if warm_step:
                (predicted, trial, factor), first = first, None
            else:
                predicted = self._predicted(run, path, t, target, behind)
                at_prediction = self._at(newton, predicted, lengths, s)
                if (load_path and dt > smallest and at_prediction is not None
                        and newton.damping(newton_step(p, at_prediction[1], at_prediction[0]))
                        < 1.0):
                    dt = 0.5 * dt       # Newton's first step would be damped: too far
                    continue
                trial = self._compiled_corrector(newton, predicted, lengths, s, at_prediction)
                factor = None if at_prediction is None else at_prediction[1]
            left = LOAD_STEP_ITERATIONS - (newton.iterations - before)
            # Python's Newton goes on where the compiled corrector gave up on the load path, on
            # the warm start's step and on a command step that cannot halve further; elsewhere
            # on a command path the step halves first, so a fold costs a compiled corrector a
            # halving.
            rescue = trial is None or (not trial.converged
                                       and (warm_step or load_path or dt <= smallest))
            if rescue and left > 0 and load_path and trial is not None and not warm_step:
                # J anew at the iterate, and Broyden steps on it, compiled as before.
                trial = self._compiled_corrector(
                    newton, trial.x, lengths, s, self._at(newton, trial.x, lengths, s)) or trial
                left = LOAD_STEP_ITERATIONS - (newton.iterations - before)
            if rescue and left > 0 and (trial is None or not trial.converged):
                start, factor = (predicted, factor) if trial is None else (trial.x, None)
                trial = newton.run(start, lengths, s, factor,
                                   limit=min(left, self.options.max_iterations))
            drift = float(np.max(np.abs(trial.x[:p.dof] - predicted[:p.dof])))
            if (trial.converged and newton.iterations - before <= LOAD_STEP_ITERATIONS
                    and drift <= LOAD_STEP_DRIFT):
                behind, run, t, steps = (t, run.x), trial, target, steps + 1
                if newton.iterations - before <= LOAD_STEP_EASY:
                    dt = 2.0 * dt
            elif dt > smallest:
                dt = 0.5 * dt
            elif not load_path:     # arc steps would follow the branch back, not on
                return Run(reason=f'{BRANCH_ENDS} at {t:.3g} of the {path.name}', x=run.x,
                           limit_points=(t,)), steps
            else:
                run, n = self._pass_limit_points(newton, run, path, t, dt)
                return run, steps + n
        return run, steps

    def _predicted(self, run: Run, path: _Path, t: float, target: float,
                   behind: tuple[float, np.ndarray] | None) -> np.ndarray:
        """
        Return the predicted state at ``target`` from ``run`` solved at t.

        Along the tangent x' (``_tangent``); with the state solved before (``behind``, at t0),
        the quadratic through it with that tangent at t: x + x' h + c h^2, c from x(t0).
        """
        tangent, h = self._tangent(run, path, t), target - t
        predicted = run.x + h * tangent
        if behind is not None:
            t0, x0 = behind
            back = t - t0
            predicted += (h / back) ** 2 * (x0 - run.x + back * tangent)
        return predicted

    def _tangent(self, run: Run, path: _Path, t: float) -> np.ndarray:
        """Return dx/dt = -J^-1 dr/dt at a solved state (``_Path.rate``)."""
        p = self.problem
        if run.factor is None:
            return np.zeros(p.size)
        return newton_step(p, run.factor, path.rate(p, run.x))

    def _pass_limit_points(self, newton: Newton, run: Run, path: _Path, t: float,
                           dt: float) -> tuple[Run, int]:
        """
        Follow the path from the state ``run`` solved at t by pseudo-arclength, to t = 1.

        In scaled coordinates z = (C^-1 x, t), each step predicts z + h v along the unit
        tangent v, then corrects orthogonally to v (``_arc_corrector``, the caps of a path
        step); h starts as the natural step that failed, halves on failure, down to
        2^-``continuation_depth`` of the first, and doubles after an easy step. Each new
        tangent solves [R J C, R dr/dt; v_prev^T] v = (0, 1), so the path keeps its
        orientation through folds; where the t component of v changes sign the path turned
        back (``_fold``). The step that crosses t = 1 is interpolated to t = 1 and solved
        there.
        """
        p = self.problem
        tangent = np.append(self._tangent(run, path, t) / p.col_scale, 1.0)
        h = dt * float(np.linalg.norm(tangent))
        tangent /= np.linalg.norm(tangent)
        smallest = h * 0.5 ** self.options.continuation_depth
        point, folds = np.append(run.x / p.col_scale, t), []
        for steps in range(ARC_STEPS):
            if newton.expired():
                return Run(reason=newton.budget_reason(), x=p.col_scale * point[:-1]), steps
            corrected = self._arc_corrector(newton, path, point + h * tangent, tangent, h)
            if corrected is not None and corrected[0][-1] >= 1.0:
                final = self._land(newton, path, point, corrected[0])
                if final is not None:
                    return final._replace(limit_points=tuple(folds)), steps + 1
                corrected = None
            if corrected is None:
                if h <= smallest:
                    return Run(reason=f'{LIMIT_POINT} near {point[-1]:.3g} of the {path.name}',
                               x=p.col_scale * point[:-1]), steps
                h *= 0.5
                continue
            new, following, easy = corrected
            if following[-1] * tangent[-1] < 0.0:
                folds.append(_fold(point, new, tangent[-1], following[-1]))
            point, tangent = new, following
            if easy:
                h *= 2.0
        return Run(reason=PATH_UNFINISHED, x=p.col_scale * point[:-1]), ARC_STEPS

    def _arc_corrector(self, newton: Newton, path: _Path, predicted: np.ndarray,
                       tangent: np.ndarray, h: float
                       ) -> tuple[np.ndarray, np.ndarray, bool] | None:
        """
        Solve (R r(C y, t), v . (z - z_pred)) = 0 by Newton from the prediction z_pred = (y, t).

        Return the solved z, the unit tangent there (oriented along ``tangent``) and whether
        the step was easy; None unless it converged within ``LOAD_STEP_ITERATIONS``, within
        ``LOAD_STEP_DRIFT`` of the prediction and within ``ARC_DISTANCE`` h of it in z (a
        longer way means another branch; h the step's length).
        """
        p, n = self.problem, self.problem.dof
        bordered = np.empty((p.size + 1, p.size + 1))
        bordered[-1] = tangent
        point = predicted.copy()
        for iteration in range(LOAD_STEP_ITERATIONS + 1):
            x = p.col_scale * point[:-1]
            r, jac = p.evaluate(x, *path.at(point[-1]))
            newton.jacobians += 1
            norm = p.scaled_norm(r)
            if not math.isfinite(norm) or newton.expired():
                return None
            bordered[:-1, :-1] = jac * p.jacobian_scale
            bordered[:-1, -1] = path.rate(p, x) / p.row_scale
            if norm <= self.options.tolerance:
                break
            step = _solve(bordered, np.append(-r / p.row_scale, tangent @ (predicted - point)))
            if iteration == LOAD_STEP_ITERATIONS or step is None:
                return None
            point += newton.damping(p.col_scale * step[:-1]) * step
            newton.iterations += 1
        unit = np.zeros(p.size + 1)
        unit[-1] = 1.0
        following = _solve(bordered, unit)
        if (following is None or np.max(np.abs(point[:n] - predicted[:n])) > LOAD_STEP_DRIFT
                or np.linalg.norm(point - predicted) > ARC_DISTANCE * h):
            return None
        return point, following / np.linalg.norm(following), iteration <= LOAD_STEP_EASY

    def _land(self, newton: Newton, path: _Path, before: np.ndarray,
              after: np.ndarray) -> Run | None:
        """
        Solve at t = 1 from the chord between path points either side of it.

        None if Newton fails or leaves the branch (the caps of a path step).
        """
        p = self.problem
        weight = (1.0 - before[-1]) / (after[-1] - before[-1])
        start = p.col_scale * (before[:-1] + weight * (after[:-1] - before[:-1]))
        iterations = newton.iterations
        final = newton.run(start, *path.at(1.0),
                           limit=min(LOAD_STEP_ITERATIONS, self.options.max_iterations))
        drift = float(np.max(np.abs(final.x[:p.dof] - start[:p.dof])))
        if (final.converged and newton.iterations - iterations <= LOAD_STEP_ITERATIONS
                and drift <= LOAD_STEP_DRIFT):
            return final
        return None

    def _result(self, newton: Newton, run: Run, lengths, steps, elapsed,
                kept: WarmStart | None = None, baseline: int = 0) -> StaticResult:
        """
        Return the result of a run.

        ``kept``: a warm start whose factorisation it may reuse (and its condition);
        ``baseline``: the warm start's (``WarmStart.baseline``) if it does.
        """
        r = run.residual
        unscaled = math.sqrt(float(r @ r)) if r is not None else float('inf')
        reason = run.reason
        if r is None and not run.converged:     # stopped on the way there
            reason = f'{run.reason} (the command was not reached; it may be infeasible)'
        elif not run.converged:
            residual = f'{run.norm:.3g}' if np.isfinite(run.norm) else 'not finite'
            reason = (
                f'{run.reason} (scaled residual {residual} > tolerance '
                f'{self.options.tolerance:g}; command may be infeasible)'
            )
        warm = None
        kept_factor = kept is not None and run.factor is kept.factor
        cond = kept.condition if kept_factor else condition(run.factor)
        if run.converged:
            warm = WarmStart(
                problem=self.problem,
                load_version=self.problem.load_version,
                lengths=lengths.copy(),
                x=run.x,  # the run's own arrays, shared with no one
                residual=run.residual,
                factor=run.factor,
                condition=cond,
                baseline=baseline if kept_factor else 0,
            )
        return StaticResult(
            converged=run.converged,
            reason=reason,
            iterations=newton.iterations,
            jacobian_evaluations=newton.jacobians,
            residual_norm=float(run.norm),
            residual_norm_unscaled=unscaled,
            condition=cond,
            solve_time_s=elapsed,
            continuation_steps=steps,
            lengths=lengths.copy(),
            x=run.x.copy() if run.converged else None,
            limit_points=run.limit_points,
            problem=self.problem,
            warm_start=warm,
            jacobian=run.factor.jacobian if warm is not None else None,
        )
