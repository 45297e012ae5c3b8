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

"""Newton solver for the statics, with line search, warm start and continuation."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg.lapack import dgecon, dgetrf, dgetrs

from .statics import StaticsProblem

REFRESH_RATIO = 0.05  # refresh the Jacobian after a step that contracts the residual less


class SolverError(RuntimeError):
    """A solve did not converge; the message says why."""


@dataclass(frozen=True)
class SolverOptions:
    tolerance: float = 1e-10  # on the scaled residual (rad, strain, relative length)
    max_iterations: int = 40  # per Newton run
    max_step: float = 0.5  # largest change of one coordinate per iteration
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


@dataclass
class StaticResult:
    """Outcome of a solve. ``x`` is None unless converged: no shape without convergence."""

    converged: bool
    reason: str
    iterations: int  # Newton steps (each one residual evaluation)
    jacobian_evaluations: int
    residual_norm: float  # scaled, max norm
    residual_norm_unscaled: float  # 2-norm of the raw residual
    condition: float  # 1-norm estimate, scaled Jacobian at the last iterate
    solve_time_s: float
    continuation_steps: int
    lengths: np.ndarray
    x: np.ndarray | None = None
    problem: StaticsProblem | None = field(default=None, repr=False)
    _factor: tuple | None = field(default=None, repr=False)  # LU of the scaled Jacobian at x
    _residual: np.ndarray | None = field(default=None, repr=False)
    _load_version: int = field(default=0, repr=False)

    @property
    def q(self) -> np.ndarray:
        return self.require().x[: self.problem.dof]

    @property
    def rod_forces(self) -> np.ndarray:
        """Force of every rod (N, positive pulls; zero for free rods)."""
        return self.problem.split(self.require().x)[1]

    def require(self) -> 'StaticResult':
        if not self.converged:
            raise SolverError(self.reason)
        return self


@dataclass
class _Run:
    x: np.ndarray
    converged: bool
    iterations: int
    jacobians: int
    norm: float
    reason: str
    residual: np.ndarray | None = None
    factor: tuple | None = None


class StaticsSolver:
    """Solves one problem for rod-length commands, keeping the branch it is on."""

    def __init__(self, problem: StaticsProblem, options: SolverOptions | None = None):
        self.problem = problem
        self.options = options or SolverOptions()
        self._deadline = np.inf  # perf_counter time at which the current solve gives up

    def check_lengths(self, lengths) -> np.ndarray:
        p = self.problem
        lengths = np.asarray(lengths, dtype=float).reshape(-1)
        if lengths.size != p.active_index.size:
            raise ValueError(
                f'rod_lengths: expected {p.active_index.size} values '
                f'({", ".join(p.rod_names)}), got {lengths.size}'
            )
        low = self.options.min_length_ratio * p.rest_lengths
        high = self.options.max_length_ratio * p.rest_lengths
        bad = ~((lengths >= low) & (lengths <= high))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            value = f'{float(lengths[i])!r} m' if np.isfinite(lengths[i]) else 'not finite,'
            raise ValueError(
                f'rod_lengths[{p.rod_names[i]}]: {value} outside the accepted '
                f'range [{low[i]:.6g}, {high[i]:.6g}] m'
            )
        return lengths

    def solve(self, lengths, initial: StaticResult | None = None) -> StaticResult:
        """
        Solve for rod lengths (m, actuated rods in order).

        Warm-starts from ``initial`` when given and converged: when it solved
        this same problem, the first step reuses its factored Jacobian (a
        tangent predictor, no evaluation). Cold solves meet the lengths without
        loads first, then add the loads. On failure, steps the command (and the
        load) from the last good state, and finally from the straight, unloaded
        state.
        """
        # Trial states far from any equilibrium overflow; the runs report non-finite residuals.
        with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
            return self._solve(lengths, initial)

    def _solve(self, lengths, initial: StaticResult | None) -> StaticResult:
        start = time.perf_counter()
        p = self.problem
        lengths = self.check_lengths(lengths)
        budget = self.options.time_budget
        self._deadline = start + budget if budget > 0.0 else np.inf
        attempts = []
        warm = (
            self.options.warm_start
            and initial is not None
            and initial.converged
            and initial.x is not None
            and initial.x.size == p.size
        )
        if (
            warm
            and initial.problem is p
            and initial._load_version == p.load_version
            and initial._factor is not None
        ):
            r0 = initial._residual.copy()
            r0[p.dof:] += initial.lengths - lengths
            attempts.append((initial.x + self._step(initial._factor, r0), None, None))
        if warm:
            attempts.append((initial.x.copy(), initial.lengths.copy(), 1.0))
        attempts.append((np.zeros(p.size), p.rest_lengths.copy(), 0.0))
        self._counts = [0, 0]
        steps = 0
        for x0, l0, s0 in attempts:
            if l0 is not None and s0 == 0.0 and p.tree is not None:
                # Cold: meet the lengths without loads (no kinematics), then load.
                unloaded = self._newton(x0, lengths, 0.0)
                if unloaded.converged:
                    x0, l0 = unloaded.x, lengths
            run = self._newton(x0, lengths, 1.0)
            if run.converged or self._expired():
                break
            if l0 is None:
                continue
            run, n = self._continue(x0, l0, s0, lengths, 1.0, self.options.continuation_depth)
            steps += n
            if run.converged or self._expired():
                break
        return self._result(run, lengths, steps, time.perf_counter() - start)

    def _expired(self) -> bool:
        """Tell whether this solve has used up its time budget."""
        return time.perf_counter() > self._deadline

    def _continue(self, x0, l0, s0, l1, s1, depth) -> tuple[_Run, int]:
        """Reach (l1, s1) from the solved state x0 at (l0, s0) by halving the step."""
        if self._expired():
            return _Run(x0, False, 0, 0, np.inf, self._budget_reason()), 0
        if depth == 0:
            return _Run(x0, False, 0, 0, np.inf, 'continuation exhausted'), 0
        lm, sm = 0.5 * (l0 + l1), 0.5 * (s0 + s1)
        steps = 0
        mid = self._newton(x0, lm, sm)
        if not mid.converged:
            mid, n = self._continue(x0, l0, s0, lm, sm, depth - 1)
            steps += n
            if not mid.converged:
                return mid, steps
        end = self._newton(mid.x, l1, s1)
        steps += 1
        if not end.converged:
            end, n = self._continue(mid.x, lm, sm, l1, s1, depth - 1)
            steps += n
        return end, steps

    def _budget_reason(self) -> str:
        return f'gave up at the time budget of {1e3 * self.options.time_budget:g} ms'

    def _factor(self, jac: np.ndarray) -> tuple | None:
        """
        Factor the scaled Jacobian R J C; None if singular or not finite.

        Rows are scaled by the residual scales, columns by the unknowns'; returns the LU
        factors and the 1-norm.
        """
        p = self.problem
        scaled = jac * p.jacobian_scale
        lu, piv, info = dgetrf(scaled)
        if info != 0 or not np.isfinite(lu).all():
            return None
        return lu, piv, np.abs(scaled).sum(axis=0).max()

    def _step(self, factor: tuple, r: np.ndarray) -> np.ndarray:
        lu, piv, _ = factor
        y, _ = dgetrs(lu, piv, -r / self.problem.row_scale)
        return self.problem.col_scale * y

    def _newton(self, x0: np.ndarray, lengths: np.ndarray, load_scale: float) -> _Run:
        """
        Newton with Jacobian reuse and a backtracking line search on the scaled residual.

        Far from the solution (a damped step, or the last step contracted the
        residual by less than ``REFRESH_RATIO``) trials are evaluated with their
        Jacobian; near it, trials are evaluated without one and the steps reuse
        the last factorisation.
        """
        run = self._newton_run(x0, lengths, load_scale)
        self._counts[0] += run.iterations
        self._counts[1] += run.jacobians
        return run

    def _newton_run(self, x0: np.ndarray, lengths: np.ndarray, load_scale: float) -> _Run:
        p, opt = self.problem, self.options
        x = x0.copy()
        r, jac = p.evaluate(x, lengths, load_scale)
        norm = p.scaled_norm(r)
        factor = self._factor(jac) if np.isfinite(norm) else None
        fresh, slow, steps, jacobians = True, False, 0, 1
        while True:
            if not np.isfinite(norm):
                return _Run(x, False, steps, jacobians, norm, 'non-finite residual', r)
            if factor is None:
                return _Run(x, False, steps, jacobians, norm, 'singular Jacobian', r)
            if norm <= opt.tolerance:
                return _Run(x, True, steps, jacobians, norm, 'converged', r, factor)
            if self._expired():
                return _Run(x, False, steps, jacobians, norm, self._budget_reason(), r, factor)
            if steps >= opt.max_iterations:
                return _Run(
                    x,
                    False,
                    steps,
                    jacobians,
                    norm,
                    f'no convergence in {opt.max_iterations} iterations',
                    r,
                    factor,
                )
            dx = self._step(factor, r)
            biggest = np.max(np.abs(dx[: p.dof])) if p.dof else 0.0
            alpha = min(1.0, opt.max_step / biggest) if biggest > 0 else 1.0
            merit = p.merit(r)
            accepted = False
            for _ in range(12):
                want_jacobian = alpha < 1.0 or slow
                trial = x + alpha * dx
                r_t, jac_t = p.evaluate(trial, lengths, load_scale, jacobian=want_jacobian)
                steps += 1
                jacobians += want_jacobian
                merit_t = p.merit(r_t)
                if np.isfinite(merit_t) and (
                    merit_t <= (1.0 - 1e-4 * alpha) * merit or p.scaled_norm(r_t) <= opt.tolerance
                ):
                    accepted = True
                    break
                if not fresh:
                    break
                alpha *= 0.5
            if accepted:
                norm_t = p.scaled_norm(r_t)
                slow = norm_t > REFRESH_RATIO * norm
                x, r, norm = trial, r_t, norm_t
                if jac_t is not None:
                    factor, fresh = self._factor(jac_t), True
                    continue
                fresh = False
                if not slow or norm <= opt.tolerance:
                    continue
            elif fresh:
                return _Run(
                    x,
                    False,
                    steps,
                    jacobians,
                    norm,
                    'line search failed to reduce the residual',
                    r,
                    factor,
                )
            # Refresh the Jacobian at x (after a slow step, or to retry a failed stale step).
            r, jac = p.evaluate(x, lengths, load_scale)
            jacobians += 1
            norm = p.scaled_norm(r)
            factor, fresh = (self._factor(jac), True) if np.isfinite(norm) else (None, False)

    def _result(self, run: _Run, lengths, steps, elapsed) -> StaticResult:
        iterations, jacobians = self._counts
        condition = float('inf')
        if run.factor is not None:
            lu, _, anorm = run.factor
            rcond, info = dgecon(lu, anorm, norm='1')
            condition = 1.0 / rcond if info == 0 and rcond > 0 else float('inf')
        unscaled = (
            float(np.linalg.norm(run.residual)) if run.residual is not None else float('inf')
        )
        reason = run.reason
        if not run.converged and self._expired():
            reason = self._budget_reason()
        if not run.converged:
            residual = f'{run.norm:.3g}' if np.isfinite(run.norm) else 'not finite'
            reason = (
                f'{run.reason} (scaled residual {residual} > tolerance '
                f'{self.options.tolerance:g}; command may be infeasible)'
            )
        return StaticResult(
            converged=run.converged,
            reason=reason,
            iterations=iterations,
            jacobian_evaluations=jacobians,
            residual_norm=float(run.norm),
            residual_norm_unscaled=unscaled,
            condition=condition,
            solve_time_s=elapsed,
            continuation_steps=steps,
            lengths=lengths.copy(),
            x=run.x.copy() if run.converged else None,
            problem=self.problem,
            _factor=run.factor if run.converged else None,
            _residual=run.residual.copy() if run.converged else None,
            _load_version=self.problem.load_version,
        )
