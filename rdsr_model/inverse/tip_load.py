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
Tip-load sensing: the tip wrench from the measured sensor lengths (the paper's future work).

The unknowns z are a subset of the tip wrench w = (fx, fy, fz, mx, my, mz), moments divided by
the body length L so that every unknown is a force (N) at the tip, and, unless
``modulus_std`` is 0, the logarithm of each soft link's body-modulus scale, e = ln(E / E_0): the
model's own stiffness, never exactly the robot's. For a rod command l, measured sensor lengths
s_m (standard deviation sigma_s each), tare offsets c and, optionally, measured rod forces f_m
(sigma_f), the estimate minimises

    |(s_m - c - s(q))/sigma_s|^2 + |(f_m - u)/sigma_f|^2 + |w/sigma_p|^2 + |(e - e_p)/sigma_e|^2

subject to the statics r(x; w, e) = 0 (eq. 12), x = (q, u), by Gauss-Newton on z, e_p the
prior scales' logarithms (1: the description's; ``modulus_prior``). A rod force depends on the
stiffness as much as on the load, so with e unknown it weighs as its sensitivity to both says,
and where the data cannot fix e it stays at e_p and widens the load's covariance instead of
biasing it. The sensitivities come from the implicit function theorem at the solved x:
dx/dz = -J^-1 dr/dz with dr/dw from ``StaticsProblem.tip_wrench_rate`` and dr/de from
``modulus_rate``, ds/dz = (ds/dq)(dq/dz), du/dz from the same dx/dz: no finite differences.
Each iteration solves the statics warm from the last: chord steps with the last solution's
factorisation of J (residuals only, to ``FIT_TOLERANCE``), then J once at the solution, for
exact sensitivities and the next solve's chord. Warm, the first step
takes its sensitivities from the last estimate's factorisation instead (a quasi-Newton step,
no J); the estimate's own are exact, and its state is polished to the solver's tolerance.
A line-search trial is solved without J; when the step was short (``LAST_STEP`` tolerances)
and the next step its rows give is within the tolerance, the trial is the estimate: solved at
the reported wrench, its covariance from the rows one short step back. Along a stream, an
estimate first tracks the last one: one step on the statics and the fit together from the last
solution, its factorisation and its dx/dz, then steps on the rows of J at that solution
(``_track``): one Jacobian and a few residuals an estimate.

With A the whitened sensitivities stacked on the prior's, the covariance of z is (A^T A)^-1;
the tip pose's follows to first order from the same dx/dz (``TipLoadEstimate.tip_covariance``).
Observability is read from the data, the modulus left free within its prior: the singular
values of the whitened measurement sensitivities to the load, the modulus eliminated (R_ww of
the QR factors of [A_e A_w] over the data and the modulus prior); along a right singular vector
v with singular value sv the data fix the load to 1 / sv (N), and a direction where that
exceeds ``weak_std`` is weakly observable, answered by the prior, not by noise. A modulus scale
is observable where the data at least halve its prior's spread (``MODULUS_RESOLVED``).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field, replace
from statistics import NormalDist
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dgeqrf, dgesdd, dgetrs

from ..gvs.checks import RodSprings
from ..gvs.model import RobotModel
from ..gvs.sampling import sensor_lengths
from ..gvs.scene import Scene
from ..gvs.solver import (BROYDEN_GUARD, CONVERGED as SOLVED, OUT_OF_TIME, Newton, Run,
                          SolverOptions, StaticResult, StaticsSolver, condition, factorise,
                          newton_step)
from ..gvs.statics import StaticsProblem
from ..gvs.strain_selection import TIP_TOLERANCE
from .statics import TipKinematics

WRENCH_NAMES = ('fx', 'fy', 'fz', 'mx', 'my', 'mz')
CONVERGED = 'converged'
LINE_SEARCH_TRIALS = 8
PLAUSIBLE_MISFIT = 3.0    # rms of the whitened residual beyond which a fit does not explain
#                           its data: another equilibrium, or a model or calibration that is off
CONSISTENCY_LEVEL = 1e-3  # a fit whose chi-square noise exceeds this rarely is inconsistent
CHORD_STEPS = 16            # chord steps a warm solve may take before the solver takes over
CHORD_CONTRACTION = 0.5     # each must shrink the scaled residual by this factor at least,
CHORD_FIRST = 0.9           # the first (the tangent predictor, where r is most nonlinear) this
LAST_STEP = 3.0             # a step this many tolerances long (a tenth of a std at the default
#                             relative_tolerance) may end the fit unrelinearised
TRACK_ITERATIONS = 4        # Gauss-Newton steps a tracked estimate may take on one J
TRACK_STEP = 33.0           # a further step of a tracked estimate may be this long (1 std at
#                             the default relative_tolerance) on the rows of its J
FIT_TOLERANCE = 1e-7        # scaled residual of the fit's own solves; the estimate is then
#                             polished to the solver's tolerance (1e-7 moves a sensor ~1e-9 m)
MODULUS_MAX_STEP = 0.5      # largest change of a modulus scale's logarithm on one step
MODULUS_RESOLVED = 0.5      # a modulus is observable where its std is this much of its prior's


@dataclass(frozen=True)
class EstimatorOptions:
    """What is estimated, the noise and the prior; checked on construction."""

    unknowns: tuple[str, ...] = ('fx', 'fy', 'fz')
    sensor_noise: float | tuple[float, ...] = 1e-4   # m, std of a measured length, or per sensor
    rod_force_noise: float = 0.05    # N, of a measured rod force
    prior_std: float = 10.0          # N (moments / L); inf: no prior
    modulus_std: float = 0.2         # of ln(modulus scale), each soft link; 0: not estimated
    weak_std: float = 0.5            # N: a direction the data fix less well is weakly observable
    max_iterations: int = 20
    step_tolerance: float = 1e-5     # N: converged when no unknown would move more,
    relative_tolerance: float = 3e-2  # or more than this of its standard deviation
    max_step: float = 1.0            # N, largest change of an unknown on one step
    time_budget: float = 0.0         # s an estimate may take, its solves included; 0: no limit

    def __post_init__(self):
        unknown = [u for u in self.unknowns if u not in WRENCH_NAMES]
        if unknown or not self.unknowns or len(set(self.unknowns)) != len(self.unknowns):
            raise ValueError(f'unknowns: {list(self.unknowns)}; accepted: distinct names of '
                             f'{", ".join(WRENCH_NAMES)}')
        for name in ('sensor_noise', 'rod_force_noise', 'weak_std', 'step_tolerance',
                     'relative_tolerance', 'max_step'):
            value = getattr(self, name)
            if not np.all((0.0 < np.asarray(value)) & (np.asarray(value) < math.inf)):
                raise ValueError(f'{name}: {value}; accepted range (0, inf)')
        if not 0.0 < self.prior_std <= math.inf:
            raise ValueError(f'prior_std: {self.prior_std}; accepted range (0, inf]')
        if not 0.0 <= self.modulus_std <= 1.0:
            raise ValueError(f'modulus_std: {self.modulus_std}; accepted range [0, 1]')
        if not 0.0 <= self.time_budget < math.inf:
            raise ValueError(f'time_budget: {self.time_budget}; accepted: 0 (no limit) or more')
        if not 1 <= self.max_iterations <= 1000:
            raise ValueError(f'max_iterations: {self.max_iterations}; accepted range [1, 1000]')

    @property
    def index(self) -> np.ndarray:
        """Return the indices of the unknowns in (fx, fy, fz, mx, my, mz)."""
        return np.array([WRENCH_NAMES.index(u) for u in self.unknowns])


@dataclass(frozen=True)
class Observability:
    """Singular values (1/N) of the whitened load sensitivities and the weak directions."""

    singular_values: np.ndarray
    directions: np.ndarray          # rows: right singular vectors over the load unknowns
    weak: tuple[str, ...]           # e.g. '0.99 mx + 0.12 fz', or 'modulus of module_1'
    # per soft link, the modulus scale's std after the fit over its prior's (1: not estimated)
    modulus_resolution: np.ndarray = field(default_factory=lambda: np.zeros(0))


class GaussNewton(NamedTuple):
    """A Gauss-Newton step of the whitened system A dz = -b: A^+ and (A^T A)^+ with it."""

    target: np.ndarray          # b
    step: np.ndarray            # -A^+ b
    small: np.ndarray           # per unknown, the step within which z is the estimate
    pinv: np.ndarray            # A^+
    covariance: np.ndarray      # (A^T A)^+, of z

    @property
    def converged(self) -> bool:
        """Tell whether the step is within the tolerance: z is the estimate."""
        return bool(np.all(np.abs(self.step) <= self.small))


@dataclass(frozen=True)
class TipLoadEstimate:
    """An estimate of the tip wrench, with its covariance and the shape it causes."""

    converged: bool
    reason: str
    wrench: np.ndarray               # fx, fy, fz (N), mx, my, mz (N m); not estimated: 0
    covariance: np.ndarray           # 6 x 6 in N and N m; rows of what is not estimated: 0
    observability: Observability
    iterations: int
    sensor_residual_rms: float       # m, measured minus predicted after the fit
    solve_time_s: float
    result: StaticResult | None = field(default=None, repr=False)   # the shape, when converged
    misfit: float = math.nan         # rms of the whitened data residual: about 1 when it fits
    # The consistency check: chi-square of the whitened data and prior residuals over its
    # degrees of freedom (data and prior rows less unknowns): about 1 when the model fits,
    # and whether noise alone would exceed it with probability CONSISTENCY_LEVEL at least.
    normalised_misfit: float = math.nan
    consistent: bool = False
    chi_square: float = math.nan     # of the whitened data and prior residuals
    # d(tip position (m), rotation vector (rad)) / d(fx .. mz, e), base axes, 6 x (6 + soft
    # links estimated) (columns of what is not estimated: 0), from the fit's dx/dz; None unless
    # converged.
    tip_sensitivity: np.ndarray | None = field(default=None, repr=False)
    modulus_scale: np.ndarray | None = None     # E / E_0 per soft link: estimated or the prior
    # of e = ln(modulus_scale) over the links estimated (0 x 0: none), and the joint covariance
    # of (fx .. mz, e), the wrench block ``covariance``
    modulus_covariance: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    joint_covariance: np.ndarray | None = field(default=None, repr=False)
    state_sensitivity: np.ndarray | None = field(default=None, repr=False)  # dx/dz of the rows

    @property
    def plausible(self) -> bool:
        """Tell whether the fit explains its data at all (misfit within bounds): its branch."""
        return self.misfit <= PLAUSIBLE_MISFIT

    @property
    def tip_covariance(self) -> np.ndarray:
        """
        Return the tip pose's 6 x 6 covariance, x y z rx ry rz (m, rad; base axes).

        Propagated to first order from the wrench's and the modulus scales': S C S^T, S the
        tip sensitivity, C the joint covariance.
        """
        return self.tip_sensitivity @ self.joint_covariance @ self.tip_sensitivity.T

    def modulus_interval(self, level: float = 0.95) -> np.ndarray:
        """Return the modulus scales' two-sided ``level`` interval, (soft links estimated, 2)."""
        spread = NormalDist().inv_cdf(0.5 + level / 2.0) * np.sqrt(
            np.diag(self.modulus_covariance))
        scale = self.modulus_scale[:spread.size]
        return np.stack([scale * np.exp(-spread), scale * np.exp(spread)], axis=1)


class TipLoadEstimator:
    """
    Estimates the tip wrench of one robot, in 'base' or 'tip' axes, warm from the last.

    ``contact``: (link name, local abscissa in m): the force of a point contact there
    instead (base axes; force unknowns only), as ``inverse/contact.py`` fits at each place.
    """

    def __init__(self, model: RobotModel, gravity=(0.0, 0.0, 0.0), frame: str = 'base',
                 solver_options: SolverOptions | None = None,
                 options: EstimatorOptions | None = None,
                 contact: tuple[str, float] | None = None, rod_compliance: bool | None = None):
        if model.sensor_paths is None:
            raise ValueError(f'{model.description.name}: no sensors to estimate a load from')
        self.model = model
        self.options = options or EstimatorOptions()
        self.contact = contact
        if contact is not None and (frame != 'base' or np.any(self.options.index >= 3)):
            raise ValueError(f'contact: a force in base axes; unknowns {self.options.unknowns} '
                             f'and frame {frame!r} given')
        noise = np.asarray(self.options.sensor_noise, dtype=float).reshape(-1)
        n = len(model.sensors)
        if noise.size not in (1, n):
            raise ValueError(f'sensor_noise: {noise.size} values; accepted: one, or one per '
                             f'sensor ({n})')
        self.sensor_noise = np.broadcast_to(noise, (n,))     # m, per sensor
        # The rods as springs: rod_compliance, or (None) where their stretch matters
        self.rods = RodSprings(rod_compliance, TIP_TOLERANCE)
        self.problem = StaticsProblem(model, Scene(gravity=gravity, tip_frame=frame,
                                                   rod_compliance=rod_compliance),
                                      tip_load=contact is None, contact=contact)
        self.solver = StaticsSolver(self.problem, solver_options)
        self.kinematics = TipKinematics.of(model)
        self.unit = np.array([1.0, 1.0, 1.0] + [model.total_length] * 3)  # w = unit * z
        self.modulus_names = tuple(model.links[i].name for i in self.problem.modulus_links)
        self.index = self.options.index                 # of the load's unknowns in w
        self.loads = self.index.size                    # z = (load, e): sizes
        self.moduli = len(self.modulus_names) if self.options.modulus_std > 0.0 else 0
        self._deadline = math.inf       # of the estimate under way (``time_budget``)
        self._unknowns_of = {}          # ``_unknowns`` by the number of moduli estimated

    def warm_up(self) -> TipLoadEstimate | None:
        """
        Estimate near rest twice, cold then warm, without a time budget; return the warm one.

        So every compiled kernel an estimate calls is loaded before one that is timed or
        budgeted (``StaticsSolver.warm_up``). On an estimator of its own, so this one's
        problem keeps its load. None if the robot has no equilibrium near rest to measure.
        """
        scene = self.problem.scene
        untimed = TipLoadEstimator(self.model, scene.gravity, scene.tip_frame,
                                   replace(self.solver.options, time_budget=0.0),
                                   replace(self.options, time_budget=0.0), self.contact,
                                   self.rods.scene_setting)
        lengths = self.problem.rest_lengths * 1.002
        near_rest = untimed.solver.solve(lengths)
        if not near_rest.converged:
            return None
        measured = sensor_lengths(self.model, near_rest.q)
        first = untimed.estimate(lengths, measured)
        return untimed.estimate(lengths, measured, previous=first)

    def estimate(self, lengths, measured, rod_forces=None, offsets=None,
                 previous: TipLoadEstimate | None = None,
                 modulus_prior=None) -> TipLoadEstimate:
        """
        Estimate the tip wrench for a rod command and measured sensor lengths (m, S1..Sn).

        A length that is NaN was not measured: that sensor is left out of the fit. ``rod_forces``
        (N, the actuated rods), when measured, join the data; ``offsets`` (m) are the tare
        offsets, subtracted from the measurements; ``previous`` warm-starts; ``modulus_prior``
        (one per soft link, default 1) scales the description's moduli: the prior's mean, or
        the moduli used where they are not estimated. Past ``time_budget`` the work left is
        skipped, and the reason says what: the fit's further iterations (the estimate fails),
        the fresh fit after an implausible warm one, or the moduli's fit after the load's.
        Where the rods' stretch at a plausible estimate matters (``rods``), they become springs
        and the estimate is made again, fresh.
        """
        found = self._estimate(lengths, measured, rod_forces, offsets, previous, modulus_prior)
        if not (found.converged and found.plausible
                and self.rods.decide(self.problem, found.result.x, found.result.lengths,
                                     found.result.jacobian)):
            return found
        self._make_springs()
        return self._estimate(lengths, measured, rod_forces, offsets, None, modulus_prior)

    def _make_springs(self) -> None:
        """Estimate with the rods as axial springs from now on."""
        self.problem = StaticsProblem(
            self.model, self.problem.scene.with_changes(rod_compliance=True),
            tip_load=self.contact is None, contact=self.contact)
        self.solver = StaticsSolver(self.problem, self.solver.options)

    def _estimate(self, lengths, measured, rod_forces, offsets, previous: TipLoadEstimate | None,
                  modulus_prior) -> TipLoadEstimate:
        started = time.perf_counter()
        budget = self.options.time_budget
        self._deadline = started + budget if budget > 0.0 else math.inf
        index = self.index
        lengths = self.solver.check_lengths(lengths)
        data = self._data(measured, rod_forces, offsets, modulus_prior)
        if previous is None or not previous.converged:
            return self._cold(lengths, data, started)
        warm = np.r_[previous.wrench[index] / self.unit[index],
                     np.log(previous.modulus_scale[:self.moduli])]
        first = self._track(lengths, data, previous, warm, started)
        if first is None:
            first = self._fit(lengths, data, warm, previous.result, started)
        if first.converged and first.plausible:
            return first
        if self._out_of_time():
            return replace(first, reason=f'{first.reason}; the fresh fit from no load skipped: '
                                         f'{self._budget_reason()}')
        # From the last estimate the statics can land on another equilibrium (a load far
        # from the last one): fresh, from no load and the straight robot, on the load path.
        again = self._cold(lengths, data, started)
        if again.converged and (not first.converged or again.misfit < first.misfit):
            return again
        return first

    def _cold(self, lengths, data: dict, started: float) -> TipLoadEstimate:
        """
        Fit from no load and the straight robot, on the load path.

        With moduli to estimate, the load first, the moduli at their prior, then both from
        there: load and stiffness trade off (a deflection scales as f / E), and Gauss-Newton
        on both from no load wanders. Where both do not converge (data far from any shape of
        the model), the load's fit is the answer, its reason saying the moduli stayed.
        """
        if not data['moduli']:
            return self._fit(lengths, data, data['prior_mean'], None, started)
        frozen = self._with_moduli(data, 0)
        load = self._fit(lengths, frozen, frozen['prior_mean'], None, started)
        if not load.converged:
            return load
        if self._out_of_time():
            return replace(load, reason=f'{CONVERGED} with the moduli at their prior; their fit '
                                        f'skipped: {self._budget_reason()}')
        index = self.index
        z = np.r_[load.wrench[index] / self.unit[index], data['prior_mean'][self.loads:]]
        both = self._fit(lengths, data, z, load.result, started)
        if both.converged:
            return both
        return replace(load, reason=f'{CONVERGED} with the moduli at their prior; with them '
                                    f'estimated, {both.reason}',
                       solve_time_s=time.perf_counter() - started)

    def _fit(self, lengths, data: dict, z: np.ndarray, last: StaticResult | None,
             started: float) -> TipLoadEstimate:
        """Fit from the load z (scaled unknowns) and the statics state ``last`` (None: cold)."""
        opts = self.options
        # Warm, the first rows come from the last solution's factorisation (a quasi-Newton
        # step: no Jacobian); every later one, and the estimate's, from J at the state.
        exact = last is None
        linear = self._linearise(z, lengths, data, last, exact=exact)
        if linear[0] is None:
            return self._failed(f'statics failed at the first load: {linear[2]}', 0, started)
        for iteration in range(1, opts.max_iterations + 1):
            if iteration > 1 and self._out_of_time():
                done = iteration - 1
                return self._failed(f'{self._budget_reason()} after {done} iteration'
                                    + 's' * (done != 1), done, started)
            gn = self._gauss_newton(z, linear, data)
            if not exact and gn.converged:
                linear, exact = self._linearise_solved(linear[0], lengths, data), True
                if linear[0] is None:
                    return self._failed(f'statics failed at the first load: {linear[2]}', 0,
                                        started)
                gn = self._gauss_newton(z, linear, data)
            if gn.converged:
                break                   # z is the estimate, linearised where it is
            result, rows, cost = linear[0], linear[1], float(gn.target @ gn.target)
            step = gn.step / max(1.0, np.max(np.abs(gn.step) / data['max_step']))
            for _ in range(LINE_SEARCH_TRIALS):     # a shorter step until the cost falls
                trial = self._linearise(z + step, lengths, data, result, rows=False)
                if trial[0] is not None:
                    trial_target = self._system(z + step, rows, trial[2], data)[1]
                    if trial_target @ trial_target <= cost:
                        break
                step *= 0.5
            else:
                if trial[0] is None:
                    return self._failed(f'statics failed at the trial load: {trial[2]}',
                                        iteration, started)
                break       # no shorter step lowers the cost: z is the minimum found
            z = z + step
            if exact and np.all(np.abs(step) <= LAST_STEP * gn.small):
                # A short step: these rows hold at z (to ~|step| / N), so the next step they
                # give is the next Gauss-Newton step; within the tolerance, z is the estimate,
                # solved where it is, without the Jacobian and rows there.
                if np.all(np.abs(gn.pinv @ trial_target) <= gn.small):
                    linear = trial[0], rows, trial[2], linear[3]
                    break
            linear, exact = self._linearise_solved(trial[0], lengths, data), True
            if linear[0] is None:
                return self._failed(f'statics failed at the trial load: {linear[2]}',
                                    iteration, started)
        else:
            return self._failed(f'no convergence in {opts.max_iterations} iterations',
                                opts.max_iterations, started)
        covariance = gn.covariance      # of the rows the fit ended on
        if not exact:           # the line search ended the fit on the first, inexact rows
            self._set_load(z, data)
            linear, covariance = self._linearise_solved(linear[0], lengths, data), None
            if linear[0] is None:
                return self._failed(f'statics failed at the estimate: {linear[2]}', iteration,
                                    started)
        return self._finish(z, linear, lengths, data, iteration, started, covariance)

    def _track(self, lengths, data: dict, previous: TipLoadEstimate, z: np.ndarray,
               started: float) -> TipLoadEstimate | None:
        """
        Gauss-Newton steps on the statics and the fit together from the last estimate, one J.

        Linearised at the last solution x0 (load z, its factorisation of J and its dx/dz): for
        the new command the state is x0 - J^-1 (r(x0) + R dz) = x_l + (dx/dz) dz, x_l the
        chord step of the command, so the data are predicted linear in dz: one least-squares
        step, the statics solved there by chord steps from the predicted state, J once at the
        solution for exact rows. Each further step (at most ``TRACK_ITERATIONS`` in all, each
        within ``TRACK_STEP`` tolerances) is solved by chord steps on that J from the state
        dx/dz predicts, its rows from the load rates and the sensors' Jacobian at the new
        state and that J corrected for the moduli's change (``_measure``): within about 2 %
        of J's own there after a step of a third of a std. The first step within the
        tolerance ends it: that is the estimate, its spreads from those rows; after a short
        step (``LAST_STEP`` tolerances), the next step the same rows give from the new
        residual decides it, and ends it on them. Else the fit goes on from there. None
        where there is nothing to track from or the chord steps to the first step do not
        converge.
        """
        p, n, result = self.problem, self.problem.dof, previous.result
        warm, dx = result.warm_start, previous.state_sensitivity
        if warm is None or warm.problem is not p or dx is None or dx.shape[1] != z.size:
            return None
        self._set_load(z, data)
        with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
            moved = warm.x + newton_step(p, warm.factor, p.residual(warm.x, lengths))
        predicted, ds_dq = self.model.sensor_paths.lengths_and_jacobian(moved[:n])[:2]
        used, sigma = data['used'], data['sigma']
        rows = [ds_dq[used] @ dx[:n] / sigma[:, None]]
        residual = [(predicted[used] - data['sensors']) / sigma]
        if data['rod_forces'] is not None:
            rows.append(dx[n:] / self.options.rod_force_noise)
            residual.append((moved[n:] - data['rod_forces']) / self.options.rod_force_noise)
        design, target = self._system(z, np.vstack(rows), np.concatenate(residual), data)
        step = -_pseudo_inverse(design)[0] @ target
        step /= max(1.0, np.max(np.abs(step) / data['max_step']))
        z = z + step
        self._set_load(z, data)
        newton, tolerance = Newton(p, self.solver.options), self.solver.options.tolerance
        with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
            run = self._chord(newton, moved + dx @ step, warm.factor, lengths,
                              max(tolerance, FIT_TOLERANCE))
        if run is None:
            return None
        factor = factorise(p, p.evaluate(run.x, lengths)[1])
        if factor is None:
            return None
        factored_at = p.modulus_scale.copy()
        newton.jacobians += 1
        solved = self.solver._result(newton, run._replace(factor=factor), lengths, 0,
                                     time.perf_counter() - started, warm)
        linear = self._measure(solved, data, True)
        gn = self._gauss_newton(z, linear, data)
        for iteration in range(1, TRACK_ITERATIONS + 1):
            if gn.converged:
                return self._finish(z, linear, lengths, data, iteration, started, gn.covariance)
            if iteration == TRACK_ITERATIONS or np.any(np.abs(gn.step) > TRACK_STEP * gn.small):
                break
            # dx/dz at the solution: the next state is predicted to first order, as above.
            self._set_load(z + gn.step, data)
            with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
                run = self._chord(Newton(p, self.solver.options),
                                  solved.x + linear[3] @ gn.step, factor, lengths, tolerance)
            if run is None:
                break
            z = z + gn.step
            solved = self.solver._result(newton, run._replace(factor=factor), lengths, 0,
                                         time.perf_counter() - started, solved.warm_start)
            if np.all(np.abs(gn.step) <= LAST_STEP * gn.small):
                # A short step: these rows hold at z, so the next step they give is the next
                # Gauss-Newton step; within the tolerance, z is the estimate (as in ``_fit``).
                residual = self._measure(solved, data, False)[2]
                target = self._system(z, linear[1], residual, data)[1]
                if np.all(np.abs(gn.pinv @ target) <= gn.small):
                    return self._finish(z, (solved, linear[1], residual, linear[3]), lengths,
                                        data, iteration + 1, started, gn.covariance)
            linear = self._measure(solved, data, True, factored_at)
            gn = self._gauss_newton(z, linear, data)
        return self._fit(lengths, data, z, solved, started)

    def _finish(self, z: np.ndarray, linear: tuple, lengths, data: dict, iteration: int,
                started: float, covariance: np.ndarray | None = None) -> TipLoadEstimate:
        """
        Return the estimate at z, its statics polished, its spreads from the rows.

        ``covariance``: of z, (A^T A)^+ of the rows, if known.
        """
        index = self.index
        solved, rows, residual, dx = linear
        result = self._polished(solved, z, lengths, data)
        if not result.converged:
            return self._failed(f'statics failed at the estimate: {result.reason}', iteration,
                                started)
        if result is not solved:                # polished: the residual where it is now
            residual = self._measure(result, data, False)[2]
        design, target = self._system(z, rows, residual, data)
        # The joint covariance over (fx .. mz, e): w = unit * z, e as it is.
        moduli, scale, where = data['moduli'], data['unknown_scale'], data['unknown_index']
        joint = np.zeros((6 + moduli,) * 2)
        if covariance is None:
            covariance = _pseudo_inverse(design)[1]
        joint[np.ix_(where, where)] = scale[:, None] * covariance * scale[None, :]
        wrench = np.zeros(6)
        wrench[index] = scale[:self.loads] * z[:self.loads]
        # The tip moves by [R J_v; R J_w] dq (``TipKinematics``), dq = (dq/dz) dz.
        tip_jacobian = self.kinematics.pose_and_jacobian(result.q)[1]
        sensitivity = np.zeros((6, 6 + moduli))
        sensitivity[:, where] = (np.vstack([tip_jacobian[3:], tip_jacobian[:3]])
                                 @ dx[:self.problem.dof] / scale)
        n_sensors = data['sensors'].size
        fitted = residual[:n_sensors] * data['sigma']
        misfit = float(np.sqrt(np.mean(residual**2)))
        freedom = max(1, target.size - z.size)
        chi_square = float(target @ target)
        normalised = chi_square / freedom
        return TipLoadEstimate(
            converged=True, reason=CONVERGED, wrench=wrench, covariance=joint[:6, :6],
            observability=self._observability(rows, joint, moduli), iterations=iteration,
            sensor_residual_rms=float(np.sqrt(np.mean(fitted**2))),
            solve_time_s=time.perf_counter() - started, result=result, misfit=misfit,
            normalised_misfit=normalised, chi_square=chi_square,
            consistent=normalised <= _consistency_limit(freedom),
            tip_sensitivity=sensitivity, modulus_scale=self.problem.modulus_scale.copy(),
            modulus_covariance=joint[6:, 6:], joint_covariance=joint, state_sensitivity=dx)

    def tare(self, lengths, measured, modulus_prior=None) -> np.ndarray:
        """
        Return per-sensor offsets (m), measured minus predicted, unloaded; NaN: not measured.

        The prediction is at the ``modulus_prior`` scales (default 1), as ``estimate``'s.
        """
        self._apply(np.zeros(6))
        self.problem.set_modulus_scale(self._modulus_prior(modulus_prior))
        result = self.solver.solve(lengths).require()
        return np.asarray(measured, dtype=float) - sensor_lengths(self.model, result.q)

    # -- steps --------------------------------------------------------------
    def _data(self, measured, rod_forces, offsets, modulus_prior) -> dict:
        """Check and gather the measurements and the prior; ValueError names the field."""
        n = len(self.model.sensors)
        measured = np.asarray(measured, dtype=float).reshape(-1)
        used = ~np.isnan(measured)
        if measured.size != n or np.any(np.isinf(measured)) or not np.any(used):
            raise ValueError(f'sensors: expected {n} lengths in m (S1..S{n}; NaN: not measured, '
                             f'at least one measured), got {measured.size}')
        offsets = np.zeros(n) if offsets is None else np.asarray(offsets, dtype=float)
        if offsets.shape != (n,) or not np.all(np.isfinite(offsets)):
            raise ValueError(f'offsets: expected {n} finite values in m')
        rods = self.problem.active_index.size
        if rod_forces is not None:
            rod_forces = np.asarray(rod_forces, dtype=float).reshape(-1)
            if rod_forces.size != rods or not np.all(np.isfinite(rod_forces)):
                raise ValueError(f'rod_forces: expected {rods} finite forces in N '
                                 f'({", ".join(self.problem.rod_names)})')
        data = {'sensors': (measured - offsets)[used], 'used': used, 'rod_forces': rod_forces,
                'sigma': self.sensor_noise[used],
                'log_prior': np.log(self._modulus_prior(modulus_prior))}
        return self._with_moduli(data, self.moduli)

    def _with_moduli(self, data: dict, moduli: int) -> dict:
        """Return the data with the first ``moduli`` soft links' moduli unknown, the rest fixed."""
        return {**data, **self._unknowns(moduli),
                'prior_mean': np.r_[np.zeros(self.loads), data['log_prior'][:moduli]]}

    def _unknowns(self, moduli: int) -> dict:
        """Return the prior's spreads and rows, the step limits and the places of z's unknowns."""
        if moduli in self._unknowns_of:
            return self._unknowns_of[moduli]
        opts, index = self.options, self.index
        std = np.r_[np.full(self.loads, opts.prior_std), np.full(moduli, opts.modulus_std)]
        finite = np.isfinite(std)               # prior_std inf: no prior on the load
        return self._unknowns_of.setdefault(moduli, {
            'moduli': moduli, 'prior_std': std, 'prior_finite': finite,
            'prior_rows': np.eye(std.size)[finite] / std[finite, None],
            'max_step': np.r_[np.full(self.loads, opts.max_step),
                              np.full(moduli, MODULUS_MAX_STEP)],
            # of the unknowns in (fx .. mz, e): their places and w = unit * z
            'unknown_index': np.r_[index, 6 + np.arange(moduli)],
            'unknown_scale': np.r_[self.unit[index], np.ones(moduli)]})

    def _modulus_prior(self, modulus_prior) -> np.ndarray:
        """Return the prior modulus scales (default 1); ValueError unless one positive per link."""
        n = len(self.modulus_names)
        if modulus_prior is None:
            return np.ones(n)
        prior = np.asarray(modulus_prior, dtype=float).reshape(-1)
        if prior.size != n or not np.all((prior > 0.0) & (prior < math.inf)):
            raise ValueError(f'modulus_prior: expected {n} scales in (0, inf) '
                             f'({", ".join(self.modulus_names)})')
        return prior

    def _linearise(self, z: np.ndarray, lengths, data: dict, last: StaticResult | None,
                   rows: bool = True, exact: bool = True):
        """
        Solve the statics at z; return the result, the whitened rows d(residual)/dz, residual.

        The residual is (predicted - measured) / sigma, so a Gauss-Newton step solves
        rows dz = -residual (with the prior's rows below). ``rows`` False: the solve and the
        residual alone (rows None). ``exact`` False: the rows from the factorisation the solve
        ended with, which may be of J elsewhere (the last solution's).
        """
        self._set_load(z, data)
        result = self._solve(lengths, last, exact=rows and exact)
        if not result.converged:
            return None, None, result.reason, None
        return self._measure(result, data, rows)

    def _set_load(self, z: np.ndarray, data: dict) -> None:
        """Set the problem's tip wrench and modulus scales to those of z (or the prior's)."""
        wrench = np.zeros(6)
        index = self.index
        wrench[index] = self.unit[index] * z[:self.loads]
        self._apply(wrench)
        scale = np.exp(np.concatenate([z[self.loads:], data['log_prior'][data['moduli']:]]))
        if not np.array_equal(scale, self.problem.modulus_scale):
            self.problem.set_modulus_scale(scale)

    def _out_of_time(self) -> bool:
        return time.perf_counter() > self._deadline

    def _budget_reason(self) -> str:
        return f'{OUT_OF_TIME} of the estimate, {1e3 * self.options.time_budget:g} ms'

    def _apply(self, wrench: np.ndarray) -> None:
        """Set the estimated load, the tip wrench or the contact's force, unless it is set."""
        p = self.problem
        if self.contact is None:
            if not np.array_equal(p.scene.tip_wrench, wrench):
                p.set_tip_wrench(wrench)
        elif not np.array_equal(p.contact_force, wrench[:3]):
            p.set_contact_force(wrench[:3])

    def _linearise_solved(self, result: StaticResult, lengths, data: dict):
        """Return ``_linearise`` of a result solved at the load set, J refactored at its x."""
        result = self._refactored(result, lengths)
        if not result.converged:
            return None, None, result.reason, None
        return self._measure(result, data, True)

    def _measure(self, result: StaticResult, data: dict, rows: bool,
                 factored_at: np.ndarray | None = None):
        """
        Return the result, the rows (None unless ``rows``; J factored at x), residual and dx/dz.

        dx/dz (the state's sensitivity to the unknowns) is None unless ``rows``. With
        ``factored_at``, the modulus scales at which J was factored near x, the rows are of J
        corrected for the moduli since: (J + dK)^-1 = J^-1 - J^-1 dK J^-1 to first order, dK
        exact (``StaticsProblem.stiffness_change``).
        """
        opts, p, index = self.options, self.problem, self.index
        x, n, used, paths = result.x, p.dof, data['used'], self.model.sensor_paths
        if rows:
            predicted, ds_dq = paths.lengths_and_jacobian(x[:n])[:2]
            ds_dq = ds_dq[used]
        else:
            predicted = paths.lengths(x[:n])
        residual = [(predicted[used] - data['sensors']) / data['sigma']]
        if data['rod_forces'] is not None:
            residual.append((x[n:] - data['rod_forces']) / opts.rod_force_noise)
        if not rows:
            return result, None, np.concatenate(residual), None
        factor = result.warm_start.factor       # of R J C at x (``_solve``)
        if self.contact is None:                                            # dr/dz
            rate = p.tip_wrench_rate(x, index) * self.unit[index]
        else:
            rate = p.contact_force_rate(x)[:, index] * self.unit[index]
        if data['moduli']:              # dr/de = s dr/ds
            rate = np.hstack([rate, p.modulus_rate(x) * p.modulus_scale])
        # dx/dz = -J^-1 dr/dz, solved as (R J C) y = R dr/dz, dx = -C y (the solver's scaling).
        dx = -p.col_scale[:, None] * dgetrs(factor.lu, factor.piv, rate / p.row_scale[:, None])[0]
        if factored_at is not None:
            change = np.zeros_like(dx)
            change[:n] = p.stiffness_change(factored_at) @ dx[:n]
            dx -= p.col_scale[:, None] * dgetrs(factor.lu, factor.piv,
                                                change / p.row_scale[:, None])[0]
        rows = [ds_dq @ dx[:n] / data['sigma'][:, None]]
        if data['rod_forces'] is not None:
            rows.append(dx[n:] / opts.rod_force_noise)
        return result, np.vstack(rows), np.concatenate(residual), dx

    def _solve(self, lengths: np.ndarray, last: StaticResult | None,
               exact: bool = True) -> StaticResult:
        """
        Solve the statics at the load set; ``exact``: the result's factorisation is of J at x.

        From a solution of this problem (``last``, whatever its load), whose factorisation is
        of J at or near its x: chord steps with that factorisation, the residual alone
        evaluated (``_chord``); a small change of the load or of the command costs a few
        residuals where a Newton step costs a Jacobian. Failing that, the solver (its starts,
        continuation). Then, when ``exact``, J at the solution, once: the sensitivities need
        it exact, and the next solve starts from it.
        """
        p, options = self.problem, self.solver.options
        started = time.perf_counter()
        warm = last.warm_start if last is not None and options.warm_start else None
        if warm is not None and warm.problem is p and warm.fits(p):
            newton = Newton(p, options)
            with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
                run = self._chord(newton, warm.x, warm.factor, lengths,
                                  max(options.tolerance, FIT_TOLERANCE))
            if run is not None:
                factor = warm.factor
                if exact:
                    factor = factorise(p, p.evaluate(run.x, lengths)[1])
                    newton.jacobians += 1
                if factor is not None:
                    return self.solver._result(newton, run._replace(factor=factor), lengths, 0,
                                               time.perf_counter() - started, warm)
        result = self.solver.solve(lengths, last, deadline=self._deadline)
        return self._refactored(result, lengths) if exact else result

    def _refactored(self, result: StaticResult, lengths: np.ndarray) -> StaticResult:
        """Return a converged result with its factorisation of J at its x (one evaluation)."""
        if not result.converged:
            return result
        factor = factorise(self.problem, self.problem.evaluate(result.x, lengths)[1])
        if factor is None:
            return replace(result, converged=False, x=None, warm_start=None, jacobian=None,
                           reason='singular Jacobian at the solution')
        cond = condition(factor)
        warm = replace(result.warm_start, factor=factor, condition=cond)
        return replace(result, warm_start=warm,
                       jacobian=factor.jacobian, condition=cond,
                       jacobian_evaluations=result.jacobian_evaluations + 1)

    def _polished(self, result: StaticResult, z: np.ndarray, lengths: np.ndarray, data: dict
                  ) -> StaticResult:
        """Return the result solved at z to the solver's tolerance, by chord steps if they do."""
        self._set_load(z, data)
        if result.residual_norm <= self.solver.options.tolerance:
            return result
        started = time.perf_counter()
        newton = Newton(self.problem, self.solver.options)
        with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
            run = self._chord(newton, result.x, result.warm_start.factor, lengths,
                              self.solver.options.tolerance)
        if run is None:
            return self.solver.solve(lengths, result, deadline=self._deadline)
        return self.solver._result(newton, run._replace(factor=result.warm_start.factor),
                                   lengths, 0, time.perf_counter() - started, result.warm_start)

    def _chord(self, newton: Newton, x: np.ndarray, factor, lengths: np.ndarray,
               tolerance: float, r: np.ndarray | None = None) -> Run | None:
        """
        Solve r(x) = 0 to ``tolerance`` by chord steps dx = -J0^-1 r(x), J0 ``factor``'s LU.

        From x (``r``: r(x), if known). Converges linearly, at the rate of J's change since J0
        (~0.1 per step for a 1 mm rod or a 0.1 N tip change); None, to leave it to the solver,
        unless every step contracts the scaled residual by ``CHORD_CONTRACTION`` (the first,
        the tangent predictor, by ``CHORD_FIRST``), stays within the solver's ``max_step``, and
        the tolerance is met within ``CHORD_STEPS``. On the compiled kernels, in one call,
        J0 updated by Broyden's steps (``StaticsProblem.warm_solve``, at an unchanged command:
        its predictor is the first chord step, its refresh ratio ``CHORD_CONTRACTION``).
        """
        p, max_step = self.problem, self.solver.options.max_step
        r = p.residual(x, lengths) if r is None else r
        norm = p.scaled_norm(r)
        if norm <= tolerance:
            return Run(reason=SOLVED, x=x.copy(), norm=norm, residual=r)
        compiled = p.warm_solve(x, r, lengths, lengths, factor.lu, factor.piv, tolerance,
                                max_step, CHORD_STEPS, CHORD_CONTRACTION, BROYDEN_GUARD,
                                predictor_cap=max_step)
        if compiled is not None:
            newton.iterations += compiled.evaluations
            if compiled.outcome != SOLVED:
                return None
            return Run(reason=SOLVED, x=compiled.x, norm=compiled.norm, residual=compiled.r)
        for _ in range(CHORD_STEPS):
            dx = newton_step(p, factor, r)
            if newton.damping(dx) < 1.0:
                return None
            x = x + dx
            r = p.residual(x, lengths)
            newton.iterations += 1
            last, norm = norm, p.scaled_norm(r)
            if not norm <= (CHORD_FIRST if newton.iterations == 1 else CHORD_CONTRACTION) * last:
                return None
            if norm <= tolerance:
                return Run(reason=SOLVED, x=x, norm=norm, residual=r)
        return None

    def _gauss_newton(self, z: np.ndarray, linear: tuple, data: dict) -> GaussNewton:
        """Return the Gauss-Newton step of the rows and residual of ``linear``."""
        design, target = self._system(z, linear[1], linear[2], data)
        pinv, covariance = _pseudo_inverse(design)
        small = np.maximum(self.options.step_tolerance,
                           self.options.relative_tolerance * np.sqrt(np.diag(covariance)))
        return GaussNewton(target, -pinv @ target, small, pinv, covariance)

    def _system(self, z: np.ndarray, rows: np.ndarray, residual: np.ndarray, data: dict
                ) -> tuple[np.ndarray, np.ndarray]:
        """Return the whitened rows and residual of the data with the prior's below."""
        std, finite = data['prior_std'], data['prior_finite']
        return (np.vstack([rows, data['prior_rows']]),
                np.concatenate([residual, (z - data['prior_mean'])[finite] / std[finite]]))

    def _observability(self, rows: np.ndarray, joint: np.ndarray, moduli: int
                       ) -> Observability:
        """Return the load's observability, the moduli free within their prior, and theirs."""
        k, opts = self.loads, self.options
        if moduli:          # R_ww of the QR factors of [A_e A_w; I / sigma_e 0]: e eliminated
            prior = np.hstack([np.eye(moduli) / opts.modulus_std, np.zeros((moduli, k))])
            stacked = np.vstack([np.hstack([rows[:, k:], rows[:, :k]]), prior])
            rows = np.triu(dgeqrf(stacked)[0][:moduli + k])[moduli:, moduli:]
        values, directions = _svd(rows)[1:]
        values = np.concatenate([values, np.zeros(k - values.size)])
        if directions.shape[0] < k:       # fewer data than unknowns: complete the basis
            directions = np.linalg.svd(np.vstack([rows, np.zeros((k, k))]))[2]
        weak = [self._describe(v) for sv, v in zip(values, directions)
                if sv == 0.0 or 1.0 / sv > opts.weak_std]
        resolution = np.ones(len(self.modulus_names))
        if moduli:
            resolution = np.sqrt(np.diag(joint)[6:]) / opts.modulus_std
            weak += [f'modulus of {name}' for name, ratio in zip(self.modulus_names, resolution)
                     if ratio > MODULUS_RESOLVED]
        return Observability(values, directions, tuple(weak), resolution)

    def _describe(self, direction: np.ndarray) -> str:
        """Return a direction over the unknowns as words: '0.99 mx + 0.12 fz'."""
        order = np.argsort(-np.abs(direction))
        sign = 1.0 if direction[order[0]] >= 0 else -1.0
        terms = [f'{sign * direction[i]:+.2f} {self.options.unknowns[i]}' for i in order
                 if abs(direction[i]) >= 0.1]
        return ' '.join(terms).lstrip('+').replace(' +', ' + ').replace(' -', ' - ')

    def _failed(self, reason: str, iterations: int, started: float) -> TipLoadEstimate:
        k = self.loads
        return TipLoadEstimate(
            converged=False, reason=reason, wrench=np.full(6, np.nan),
            covariance=np.full((6, 6), np.nan),
            observability=Observability(np.full(k, np.nan), np.full((k, k), np.nan), (),
                                        np.full(len(self.modulus_names), np.nan)),
            iterations=iterations, sensor_residual_rms=math.nan,
            solve_time_s=time.perf_counter() - started)


def _pseudo_inverse(design: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return A^+ and (A^T A)^+ of the whitened system A, by one SVD.

    Singular values below lstsq's cut (eps max(shape) of the largest) count as zero.
    """
    u, values, vt = _svd(design)
    kept = values > np.finfo(float).eps * max(design.shape) * values[0]
    scaled = vt[kept].T / values[kept]
    return scaled @ u[:, kept].T, scaled @ scaled.T


def _svd(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return u, s, vt of the thin SVD (LAPACK's dgesdd, as numpy's, without its wrapping)."""
    u, values, vt, info = dgesdd(matrix, full_matrices=0)
    if info != 0:
        raise np.linalg.LinAlgError('SVD did not converge')
    return u, values, vt


@functools.lru_cache(maxsize=256)
def _consistency_limit(freedom: int) -> float:
    """Return the normalised chi-square noise exceeds with probability CONSISTENCY_LEVEL."""
    from scipy.stats import chi2
    return float(chi2.isf(CONSISTENCY_LEVEL, freedom)) / freedom
