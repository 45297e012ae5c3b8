"""Newton solver for the statics, with line search, warm start and continuation."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .statics import StaticsProblem


class SolverError(RuntimeError):
    """A solve did not converge; the message says why."""


@dataclass(frozen=True)
class SolverOptions:
    tolerance: float = 1e-10       # on the scaled residual (rad, strain, relative length)
    max_iterations: int = 40       # per Newton run
    max_step: float = 0.5          # largest change of one coordinate per iteration
    continuation_depth: int = 6    # halvings of the command/load step on failure
    warm_start: bool = True

    def __post_init__(self):
        if not 0.0 < self.tolerance < 1e-2:
            raise ValueError(f'tolerance: {self.tolerance}; accepted range (0, 0.01)')
        if not 1 <= self.max_iterations <= 10000:
            raise ValueError(f'max_iterations: {self.max_iterations}; accepted range [1, 10000]')
        if not 0.0 < self.max_step <= 10.0:
            raise ValueError(f'max_step: {self.max_step}; accepted range (0, 10]')
        if not 0 <= self.continuation_depth <= 20:
            raise ValueError(f'continuation_depth: {self.continuation_depth}; accepted range [0, 20]')


@dataclass
class StaticResult:
    """Outcome of a solve. ``x`` is None unless converged: no shape without convergence."""

    converged: bool
    reason: str
    iterations: int
    residual_norm: float            # scaled, max norm
    residual_norm_unscaled: float   # 2-norm of the raw residual
    condition: float                # of the scaled Jacobian at the last iterate
    solve_time_s: float
    continuation_steps: int
    lengths: np.ndarray
    x: np.ndarray | None = None
    problem: StaticsProblem | None = field(default=None, repr=False)

    @property
    def q(self) -> np.ndarray:
        return self.require().x[:self.problem.dof]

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
    norm: float
    reason: str


class StaticsSolver:
    """Solves one problem for rod-length commands, keeping the branch it is on."""

    def __init__(self, problem: StaticsProblem, options: SolverOptions | None = None):
        self.problem = problem
        self.options = options or SolverOptions()

    def check_lengths(self, lengths) -> np.ndarray:
        p = self.problem
        lengths = np.asarray(lengths, dtype=float).reshape(-1)
        if lengths.size != p.active_index.size:
            raise ValueError(f'rod_lengths: expected {p.active_index.size} values '
                             f'({", ".join(p.rod_names)}), got {lengths.size}')
        bad = ~np.isfinite(lengths) | (lengths <= 0.0) | (lengths > 2.0 * p.rest_lengths)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f'rod_lengths[{p.rod_names[i]}]: {lengths[i]!r} m outside the accepted '
                             f'range (0, {2.0 * p.rest_lengths[i]:.6g}] m')
        return lengths

    def solve(self, lengths, initial: StaticResult | None = None) -> StaticResult:
        """Solve for rod lengths (m, actuated rods in order).

        Warm-starts from ``initial`` when given and converged; on failure steps
        the command (and the load) from the last good state, and finally from
        the straight, unloaded state.
        """
        start = time.perf_counter()
        p = self.problem
        lengths = self.check_lengths(lengths)
        straight = (np.zeros(p.size), p.rest_lengths.copy(), 0.0)
        attempts = []
        if (self.options.warm_start and initial is not None and initial.converged
                and initial.x is not None and initial.x.size == p.size):
            attempts.append((initial.x.copy(), initial.lengths.copy(), 1.0))
        attempts.append(straight)
        iterations, steps, run = 0, 0, None
        for x0, l0, s0 in attempts:
            run = self._newton(x0, lengths, 1.0)
            iterations += run.iterations
            if run.converged:
                break
            run, its, n = self._continue(x0, l0, s0, lengths, 1.0, self.options.continuation_depth)
            iterations += its
            steps += n
            if run.converged:
                break
        return self._result(run, lengths, iterations, steps, time.perf_counter() - start)

    def _continue(self, x0, l0, s0, l1, s1, depth) -> tuple[_Run, int, int]:
        """Reach (l1, s1) from the solved state x0 at (l0, s0) by halving the step."""
        if depth == 0:
            return _Run(x0, False, 0, np.inf, 'continuation exhausted'), 0, 0
        lm, sm = 0.5 * (l0 + l1), 0.5 * (s0 + s1)
        its, steps = 0, 0
        mid = self._newton(x0, lm, sm)
        its += mid.iterations
        if not mid.converged:
            mid, i, n = self._continue(x0, l0, s0, lm, sm, depth - 1)
            its, steps = its + i, steps + n
            if not mid.converged:
                return mid, its, steps
        end = self._newton(mid.x, l1, s1)
        its += end.iterations
        steps += 1
        if not end.converged:
            end, i, n = self._continue(mid.x, lm, sm, l1, s1, depth - 1)
            its, steps = its + i, steps + n
        return end, its, steps

    def _newton(self, x0: np.ndarray, lengths: np.ndarray, load_scale: float) -> _Run:
        p, opt = self.problem, self.options
        x = x0.copy()
        r, jac = p.evaluate(x, lengths, load_scale)
        norm = p.scaled_norm(r)
        for it in range(opt.max_iterations + 1):
            if not np.isfinite(norm):
                return _Run(x, False, it, norm, 'non-finite residual')
            if norm <= opt.tolerance:
                return _Run(x, True, it, norm, 'converged')
            if it == opt.max_iterations:
                break
            try:
                dx = np.linalg.solve(jac, -r)
            except np.linalg.LinAlgError:
                return _Run(x, False, it, norm, 'singular Jacobian')
            if not np.all(np.isfinite(dx)):
                return _Run(x, False, it, norm, 'singular Jacobian')
            biggest = np.max(np.abs(dx[:p.dof])) if p.dof else 0.0
            alpha = min(1.0, opt.max_step / biggest) if biggest > 0 else 1.0
            merit = p.merit(r)
            for _ in range(12):
                trial = x + alpha * dx
                r_t = p.residual(trial, lengths, load_scale)
                merit_t = p.merit(r_t)
                if np.isfinite(merit_t) and merit_t <= (1.0 - 1e-4 * alpha) * merit:
                    break
                if p.scaled_norm(r_t) <= opt.tolerance:
                    break
                alpha *= 0.5
            else:
                return _Run(x, False, it + 1, norm, 'line search failed to reduce the residual')
            x = trial
            r, jac = p.evaluate(x, lengths, load_scale)
            norm = p.scaled_norm(r)
        return _Run(x, False, opt.max_iterations, norm,
                    f'no convergence in {opt.max_iterations} iterations')

    def _result(self, run: _Run, lengths, iterations, steps, elapsed) -> StaticResult:
        p = self.problem
        r, jac = p.evaluate(run.x, lengths) if np.all(np.isfinite(run.x)) else (None, None)
        if jac is not None and np.all(np.isfinite(jac)):
            scaled = jac / p.row_scale[:, None] * p.col_scale[None, :]
            condition = float(np.linalg.cond(scaled))
            unscaled = float(np.linalg.norm(r))
        else:
            condition, unscaled = float('inf'), float('inf')
        reason = run.reason
        if not run.converged:
            reason = (f'{run.reason} (scaled residual {run.norm:.3g} > tolerance '
                      f'{self.options.tolerance:g}; command may be infeasible)')
        return StaticResult(
            converged=run.converged, reason=reason, iterations=iterations,
            residual_norm=float(run.norm), residual_norm_unscaled=unscaled, condition=condition,
            solve_time_s=elapsed, continuation_steps=steps, lengths=lengths.copy(),
            x=run.x.copy() if run.converged else None, problem=p)
