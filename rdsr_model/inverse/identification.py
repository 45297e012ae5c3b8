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
Material identification: description parameters fitted to measured tips and sensor lengths.

The parameters p are dotted description keys as ``--set`` takes them, ``*`` over list items
(one value shared by every item that has the key). Only material keys are accepted (moduli,
Poisson ratios, densities, masses): they change the stiffness K and the loads Q_e of eq. (12)
but not the strain basis, so the measurements (tip position, sensor lengths, eq. 17) are
functions of q alone. They are fitted in theta = log p (log(1 + nu) for a Poisson ratio):
positive, and relative.

For every observation (command, tip load, gravity) the statics r(x; p) = 0 are solved and the
implicit function theorem gives dx/dtheta = -J^-1 dr/dtheta with the solver's LU factors of
J at x (as ``tip_load``). dr/dtheta is a difference of residuals at the same x of
models rebuilt with one parameter moved (r is linear in E through K and in the density through
Q_e, so the difference is exact for them); no solve is differenced. The whitened residuals
(predicted - measured) / sigma and their rows are minimised by Levenberg-Marquardt.

Identifiability is read from the singular values of the whitened sensitivity A: a direction
whose singular value is below ``rcond`` times the largest does not influence the data; the
steps never move along it, and the parameters in it are reported unidentifiable (no
interval). The covariance of theta is (A^T A)^+ over the rest, times the residual variance
|e|^2 / (m - rank) unless the noise is given (``noise_known``).
"""

from __future__ import annotations

import copy
import difflib
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg.lapack import dgetrs

from ..gvs.checks import RodSprings
from ..gvs.description import RobotDescription, parse_description
from ..gvs.kinematics import station_jacobians
from ..gvs.model import RobotModel
from ..gvs.sampling import ShapeSampler
from ..gvs.scene import Scene
from ..gvs.solver import SolverOptions, StaticResult, StaticsSolver, factorise
from ..gvs.statics import StaticsProblem
from ..gvs.strain_presets import FULL, StrainSet
from ..gvs.strain_selection import TIP_TOLERANCE
from ..gvs.yaml_config import ConfigError

MATERIAL_KEYS = ('youngs_modulus', 'poisson_ratio', 'density', 'mass')
RELATIVE_STEP = 1e-4     # of p, for the residual differences at fixed x
CONVERGED = 'converged'
UNIDENTIFIABLE_SHARE = 0.5   # a parameter this much in the null directions is unidentifiable


# -- parameters ----------------------------------------------------------------
@dataclass(frozen=True)
class Parameter:
    """One fitted value, written to every description key in ``paths``."""

    name: str                            # as given, e.g. robot.links.*.body.density
    paths: tuple[tuple[Any, ...], ...]   # keys and list indices into the description data
    keys: tuple[str, ...]                # the same as --set keys, list items by name

    @property
    def leaf(self) -> str:
        """Return the description key's last part, e.g. ``density``."""
        return str(self.paths[0][-1])

    def to_theta(self, value: float) -> float:
        """Return the fitted coordinate of a value: log p, or log(1 + nu)."""
        return math.log1p(value) if self.leaf == 'poisson_ratio' else math.log(value)

    def from_theta(self, theta: float) -> float:
        """Return the value of a fitted coordinate (inverse of ``to_theta``)."""
        return math.expm1(theta) if self.leaf == 'poisson_ratio' else math.exp(theta)

    @property
    def theta_high(self) -> float:
        """Return the largest coordinate: a Poisson ratio is at most 0.5 (the parser's range)."""
        return math.log1p(0.5) if self.leaf == 'poisson_ratio' else math.inf


def _label(node: list, index: int) -> str:
    item = node[index]
    return str(item['name']) if isinstance(item, dict) and 'name' in item else str(index)


def known_keys(data: Any, prefix: str = '') -> list[str]:
    """Return every material key of a description mapping, list items by name and by ``*``."""
    out: list[str] = []
    if isinstance(data, dict):
        for key, value in data.items():
            where = f'{prefix}.{key}' if prefix else str(key)
            if key in MATERIAL_KEYS and isinstance(value, (int, float)) \
                    and not isinstance(value, bool):
                out.append(where)
            else:
                out += known_keys(value, where)
    elif isinstance(data, list):
        for i in range(len(data)):
            out += known_keys(data[i], f'{prefix}.{_label(data, i)}')
        starred = [k for k in known_keys(data[0] if data else None, f'{prefix}.*')]
        for i in range(1, len(data)):
            starred += known_keys(data[i], f'{prefix}.*')
        out += list(dict.fromkeys(starred))
    return out


def resolve_parameter(data: dict, name: str) -> Parameter:
    """
    Return the parameter of a dotted key; ConfigError naming the nearest known key.

    ``*`` stands for every list item that has the rest of the key (at least one must).
    """
    parts = name.strip().split('.')
    found: list[tuple[tuple[Any, ...], tuple[str, ...]]] = []

    def walk(node, depth, path, labels):
        if depth == len(parts):
            found.append((path, labels))
            return
        part = parts[depth]
        if isinstance(node, dict):
            if part in node:
                walk(node[part], depth + 1, path + (part,), labels + (part,))
        elif isinstance(node, list):
            names = [_label(node, i) for i in range(len(node))]
            if part == '*':
                indices = range(len(node))
            elif part.isdigit() and int(part) < len(node):
                indices = [int(part)]
            else:
                indices = [names.index(part)] if part in names else []
            for i in indices:
                walk(node[i], depth + 1, path + (i,), labels + (names[i],))

    walk(data, 0, (), ())
    if not found or parts[-1] not in MATERIAL_KEYS:
        near = difflib.get_close_matches(name, known_keys(data), 1, 0.0)
        what = ('not a material key (accepted leaves: ' + ', '.join(MATERIAL_KEYS) + ')'
                if found else 'unknown key')
        raise ConfigError(f'--params {name}: {what}; nearest known key: '
                          f'{near[0] if near else "none"}')
    for path, _ in found:
        value = _get(data, path)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f'--params {name}: {".".join(map(str, path))} is not a number')
        low = -1.0 if parts[-1] == 'poisson_ratio' else 0.0
        if not value > low:
            raise ConfigError(f'--params {name}: start value {value} at {".".join(map(str, path))}'
                              f' must be above {low:g} (fitted in log space); set a start '
                              f'with --set')
    return Parameter(name.strip(), tuple(p for p, _ in found),
                     tuple('.'.join(labels) for _, labels in found))


def _get(data, path):
    for part in path:
        data = data[part]
    return data


def with_values(data: dict, parameters: list[Parameter], values) -> dict:
    """Return a copy of the description mapping with each parameter's value written in."""
    out = copy.deepcopy(data)
    for parameter, value in zip(parameters, values):
        for path in parameter.paths:
            _get(out, path[:-1])[path[-1]] = float(value)
    return out


def start_values(data: dict, parameters: list[Parameter]) -> np.ndarray:
    """Return each parameter's start: its value (shared keys: their values' geometric mean)."""
    out = []
    for parameter in parameters:
        given = [float(_get(data, path)) for path in parameter.paths]
        theta = [parameter.to_theta(value) for value in given]
        out.append(given[0] if len(set(given)) == 1 else parameter.from_theta(np.mean(theta)))
    return np.array(out)


# -- data and options ----------------------------------------------------------
@dataclass(frozen=True)
class Observation:
    """One measured equilibrium: a command, the tip load, and what was measured (SI units)."""

    rods: np.ndarray             # lengths of the actuated rods (m); empty for a free-rod rig
    tip_wrench: np.ndarray       # fx, fy, fz, mx, my, mz at the tip, base axes (N, N m)
    tip: np.ndarray              # measured tip position (m); NaN: that axis not measured
    sensors: np.ndarray | None = None   # measured sensor lengths S1..Sn (m); NaN: not measured
    load_gf: float = 0.0         # load level, for the report per load


@dataclass(frozen=True)
class IdentificationOptions:
    """Strains, noise and limits of a fit; checked on construction."""

    strains: StrainSet = FULL
    tip_noise: float = 1.5e-3       # m, standard deviation of a measured tip coordinate
    sensor_noise: float = 1e-4      # m, of a measured sensor length
    noise_known: bool = False       # False: scale the covariance by the residual variance
    rcond: float = 1e-6             # relative singular value below which data do not inform
    max_iterations: int = 30
    step_tolerance: float = 1e-7    # converged when no log-parameter would move more
    solver: SolverOptions = field(default_factory=SolverOptions)
    rod_compliance: bool | None = None  # None: springs where their stretch matters at the start

    def __post_init__(self):
        for name in ('tip_noise', 'sensor_noise', 'rcond', 'step_tolerance'):
            value = getattr(self, name)
            if not 0.0 < value < math.inf:
                raise ValueError(f'{name}: {value}; accepted range (0, inf)')
        if not 1 <= self.max_iterations <= 1000:
            raise ValueError(f'max_iterations: {self.max_iterations}; accepted range [1, 1000]')


@dataclass(frozen=True)
class Fit:
    """The outcome of an identification; values and intervals in the parameters' units."""

    converged: bool
    reason: str
    names: tuple[str, ...]
    start: np.ndarray
    values: np.ndarray
    std: np.ndarray                  # delta-method standard errors; inf: unidentifiable
    interval: np.ndarray             # (k, 2) 95 % intervals (from log space, within the
    #                                  description's range); NaN: none
    correlation: np.ndarray          # (k, k), NaN rows for unidentifiable parameters
    singular_values: np.ndarray      # of the whitened sensitivity, in log parameters
    unidentifiable: tuple[str, ...]
    at_bound: tuple[str, ...]        # at the description's limit (a Poisson ratio of 0.5)
    noise: str                       # 'given' or 'estimated from the residuals'
    noise_scale: float               # rms of the whitened residual (1 when the noise fits)
    iterations: int
    time_s: float
    rms_per_load: dict               # load gf -> {'tip_m', 'sensors_m', 'count'}
    tip_rms_m: float
    sensor_rms_m: float
    predicted_tips: np.ndarray       # (N, 3) at the fit
    predicted_sensors: np.ndarray | None = None

    @property
    def identifiable(self) -> np.ndarray:
        """Return a mask of the parameters the data fix."""
        return np.array([n not in self.unidentifiable for n in self.names])


# -- the model at one parameter value ---------------------------------------------
class _Evaluation:
    """The model at one parameter vector, with a statics problem per distinct tip load."""

    def __init__(self, data: dict, parameters, values, strains: StrainSet, gravity,
                 solver_options: SolverOptions, rod_compliance: bool | None = None):
        description = parse_description(with_values(data, parameters, values))
        self.rod_compliance = rod_compliance
        self.description: RobotDescription = description
        self.model = RobotModel(strains.apply(description))
        self.gravity = np.asarray(gravity, dtype=float)
        self.options = solver_options
        self.solvers: dict[tuple, StaticsSolver] = {}

    def solver(self, wrench: np.ndarray) -> StaticsSolver:
        key = tuple(np.asarray(wrench, dtype=float).tolist())
        if key not in self.solvers:
            scene = Scene(gravity=self.gravity, rod_compliance=self.rod_compliance,
                          tip_wrench=wrench if np.any(wrench != 0.0) else None)
            self.solvers[key] = StaticsSolver(StaticsProblem(self.model, scene), self.options)
        return self.solvers[key]


class Identification:
    """
    Levenberg-Marquardt on log-parameters: ``init``, then ``step`` until ``terminate``.

    ``run`` does all and returns a ``Fit``. ``progress``, when given, is called with a line
    after each iteration (the CLI prints it on stderr).
    """

    def __init__(self, data: dict, parameters: list[Parameter], observations: list[Observation],
                 gravity=(0.0, 0.0, 0.0), options: IdentificationOptions | None = None,
                 progress=None):
        if not parameters:
            raise ValueError('--params: expected at least one parameter')
        if not observations:
            raise ValueError('data: no observations to fit')
        self.data = data
        self.parameters = list(parameters)
        self.observations = list(observations)
        self.gravity = np.asarray(gravity, dtype=float)
        self.options = options or IdentificationOptions()
        # The rods as springs: the options' setting, or decided on the start values' solves
        self.rods = RodSprings(self.options.rod_compliance, TIP_TOLERANCE)
        self.progress = progress
        self.names = tuple(p.name for p in self.parameters)
        self._check_sizes()

    def _check_sizes(self) -> None:
        model = _Evaluation(self.data, self.parameters, start_values(self.data, self.parameters),
                            self.options.strains, self.gravity, self.options.solver).model
        # The materials do not change the strain basis: one tip tree serves every model.
        self._sampler = ShapeSampler(model, 2)
        n_sensors = len(model.sensors)
        for i, obs in enumerate(self.observations):
            if obs.sensors is not None and np.size(obs.sensors) != n_sensors:
                raise ValueError(f'data[{i}].sensors: {np.size(obs.sensors)} lengths; the robot '
                                 f'has {n_sensors} sensors')
            if np.size(obs.tip) != 3:
                raise ValueError(f'data[{i}].tip: expected 3 coordinates (NaN: not measured)')

    # -- the pieces ------------------------------------------------------------
    def theta_of(self, values) -> np.ndarray:
        """Return the log-parameters of values."""
        return np.array([p.to_theta(v) for p, v in zip(self.parameters, values)])

    def values_of(self, theta) -> np.ndarray:
        """Return the values of log-parameters."""
        return np.array([p.from_theta(t) for p, t in zip(self.parameters, theta)])

    def evaluate(self, theta: np.ndarray, previous: list | None = None, rows: bool = True):
        """
        Solve every observation at theta; return (results, whitened residual, rows or None).

        ``previous`` (results of an earlier theta) warm-starts each solve. Raises SolverError
        naming the observation when a solve fails.
        """
        ev, results = self._solve(theta, previous)
        residual = np.concatenate([self._residual(ev.model, obs, r.q)
                                   for obs, r in zip(self.observations, results)])
        if not rows:
            return results, residual, None
        design = np.vstack([self._rows(ev.model, obs, r, dx[:ev.model.dof])
                            for obs, r, dx in zip(self.observations, results,
                                                  self._state_rates(ev, theta, results))])
        return results, residual, design

    def decide_rods(self, theta: np.ndarray) -> None:
        """Make the rods springs for the fit where their stretch matters in a solve at theta."""
        if self.rods.springs or self.rods.setting is not None:
            return
        _, results = self._solve(theta, None)
        for result in results:
            if self.rods.decide(result.problem, result.x, result.lengths, result.jacobian):
                return

    def state_sensitivities(self, theta: np.ndarray, previous: list | None = None):
        """Return the results at theta and dx/dtheta (size, k) of each observation (IFT)."""
        ev, results = self._solve(theta, previous)
        return results, self._state_rates(ev, theta, results)

    def _state_rates(self, ev, theta: np.ndarray, results: list) -> list:
        return [self.state_rates(result, rate)
                for result, rate in zip(results, self._residual_rates(ev, theta, results))]

    def _solve(self, theta: np.ndarray, previous: list | None):
        """Return the model at theta and the solved statics of every observation."""
        values = self.values_of(theta)
        ev = _Evaluation(self.data, self.parameters, values, self.options.strains, self.gravity,
                         self.options.solver, self.rods.scene_setting)
        results = []
        for i, obs in enumerate(self.observations):
            solver = ev.solver(obs.tip_wrench)
            last = previous[i] if previous is not None else None
            result = solver.solve(obs.rods, last)
            if not result.converged:
                raise RuntimeError(f'data[{i}] ({obs.load_gf:g} gf): the statics failed at '
                                   f'{dict(zip(self.names, values.tolist()))}: {result.reason}')
            results.append(result)
        return ev, results

    def _tip(self, q: np.ndarray, jacobian: bool = False):
        """Return the tip position (3,) and, with ``jacobian``, d tip / dq (3, n)."""
        sampler = self._sampler
        if not jacobian:
            return sampler.poses(q)[1][:3, 3], None
        poses, body = station_jacobians(sampler.tree, q, sampler.model.base)
        tip = poses[sampler.tip_station]
        # Body twist (angular, linear) in tip axes: the position moves by R v.
        return tip[:3, 3], tip[:3, :3] @ body[sampler.tip_station, 3:6]

    def _measured(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        tip = ~np.isnan(obs.tip)
        sensors = (np.zeros(0, dtype=bool) if obs.sensors is None
                   else ~np.isnan(obs.sensors))
        return tip, sensors

    def _residual(self, model: RobotModel, obs: Observation, q: np.ndarray) -> np.ndarray:
        """Return (predicted - measured) / sigma of the measured tip axes and sensors."""
        tip_used, sensors_used = self._measured(obs)
        tip = self._tip(q)[0]
        out = [(tip[tip_used] - obs.tip[tip_used]) / self.options.tip_noise]
        if sensors_used.any():
            lengths = model.sensor_paths.lengths(q)
            out.append((lengths[sensors_used] - obs.sensors[sensors_used])
                       / self.options.sensor_noise)
        return np.concatenate(out)

    def _residual_rates(self, ev: _Evaluation, theta: np.ndarray, results: list) -> list:
        """
        Return dr/dtheta (size, k) of each observation's statics at its solved x.

        Column j is (r(x; p_j+) - r(x; p_j-)) / (p_j+ - p_j-) * dp_j/dtheta_j, from models
        rebuilt with p_j moved by ``RELATIVE_STEP``: exact where r is linear in p_j.
        """
        values = self.values_of(theta)
        rates = [np.zeros((r.problem.size, len(self.parameters))) for r in results]
        for j, parameter in enumerate(self.parameters):
            h = RELATIVE_STEP * max(abs(values[j]), 1e-3)
            moved = []
            for sign in (1.0, -1.0):
                shifted = values.copy()
                shifted[j] += sign * h
                if parameter.leaf == 'poisson_ratio':
                    shifted[j] = min(shifted[j], 0.5)
                moved.append((shifted[j], _Evaluation(
                    self.data, self.parameters, shifted, self.options.strains, self.gravity,
                    self.options.solver, self.rods.scene_setting)))
            (p_up, up), (p_down, down) = moved
            slope = parameter.from_theta(theta[j]) + (1.0 if parameter.leaf == 'poisson_ratio'
                                                      else 0.0)   # dp/dtheta
            for i, (obs, result) in enumerate(zip(self.observations, results)):
                r_up = up.solver(obs.tip_wrench).problem.residual(result.x, obs.rods)
                r_down = down.solver(obs.tip_wrench).problem.residual(result.x, obs.rods)
                rates[i][:, j] = (r_up - r_down) / (p_up - p_down) * slope
        return rates

    def state_rates(self, result: StaticResult, rate: np.ndarray) -> np.ndarray:
        """
        Return dx/dtheta = -J^-1 dr/dtheta (implicit function theorem) at a solved x.

        J is factored at x once, scaled as the solver's steps are: (R J C) y = R dr, dx = -C y.
        """
        problem = result.problem
        factor = factorise(problem, problem.evaluate(result.x, result.lengths)[1])
        if factor is None:
            raise RuntimeError('singular statics Jacobian at a solution: dx/dp does not exist')
        y = dgetrs(factor.lu, factor.piv, rate / problem.row_scale[:, None])[0]
        return -problem.col_scale[:, None] * y

    def _rows(self, model: RobotModel, obs: Observation, result: StaticResult,
              dq: np.ndarray) -> np.ndarray:
        """Return d(whitened residual)/dtheta of one observation from dq/dtheta."""
        tip_used, sensors_used = self._measured(obs)
        d_tip = self._tip(result.q, jacobian=True)[1]
        rows = [(d_tip @ dq)[tip_used] / self.options.tip_noise]
        if sensors_used.any():
            ds_dq = model.sensor_paths.lengths_and_jacobian(result.q)[1]
            rows.append((ds_dq @ dq)[sensors_used] / self.options.sensor_noise)
        return np.vstack(rows)

    # -- the solver --------------------------------------------------------------
    def init(self, values=None) -> dict:
        """Return the state at the start values (default: the description's)."""
        start = start_values(self.data, self.parameters) if values is None else values
        theta = self.theta_of(start)
        self.decide_rods(theta)
        results, residual, design = self.evaluate(theta)
        return {'theta': theta, 'start': np.asarray(start, dtype=float), 'results': results,
                'residual': residual, 'design': design, 'cost': float(residual @ residual),
                'damping': 0.0, 'iteration': 0, 'reason': None, 'began': time.perf_counter(),
                'step': np.full(theta.size, np.inf)}

    def _split(self, design: np.ndarray):
        """Return the SVD of the design and the mask of the informative directions."""
        _, values, directions = np.linalg.svd(design, full_matrices=True)
        values = np.concatenate([values, np.zeros(directions.shape[0] - values.size)])
        keep = values > self.options.rcond * values.max() if values.max() > 0 else \
            np.zeros(values.size, dtype=bool)
        return values, directions, keep

    def _direction(self, s: dict, free: np.ndarray) -> np.ndarray:
        """Return the damped Gauss-Newton step over the ``free`` parameters (others: 0)."""
        step = np.zeros(s['theta'].size)
        if not free.any():
            return step
        u, values, directions = np.linalg.svd(s['design'][:, free], full_matrices=False)
        keep = values > self.options.rcond * s['scale']
        gain = values[keep] / (values[keep] ** 2 + s['damping'])
        step[free] = -directions[keep].T @ (gain * (u.T @ s['residual'])[keep])
        return step

    def step(self, s: dict) -> None:
        """
        Take one damped Gauss-Newton step within the informative directions.

        A Poisson ratio at its bound (0.5) that the step would push beyond stays there, and
        the step is taken over the others (an active set).
        """
        s['iteration'] += 1
        s['scale'] = float(np.linalg.svd(s['design'], compute_uv=False).max(initial=0.0))
        high = np.array([p.theta_high for p in self.parameters])
        for _ in range(12):
            free = np.ones(s['theta'].size, dtype=bool)
            step = self._direction(s, free)
            while np.any(pushed := free & (s['theta'] >= high) & (step > 0.0)):
                free &= ~pushed
                step = self._direction(s, free)
            trial = np.minimum(s['theta'] + step, high)
            step = trial - s['theta']
            if np.max(np.abs(step), initial=0.0) <= self.options.step_tolerance:
                s['step'] = step
                return
            try:
                results, residual, design = self.evaluate(trial, s['results'])
                cost = float(residual @ residual)
            except RuntimeError:
                cost = math.inf
            if cost < s['cost']:
                s.update(theta=trial, results=results, residual=residual, design=design,
                         cost=cost, step=step, damping=s['damping'] / 10.0)
                return
            s['damping'] = max(10.0 * s['damping'], 1e-4 * s['scale'] ** 2)
        s['reason'] = 'no step lowers the cost'

    def terminate(self, s: dict) -> str | None:
        """Return why the fit ends (None: it goes on)."""
        if s['reason'] is not None:
            return s['reason']
        if np.max(np.abs(s['step']), initial=0.0) <= self.options.step_tolerance:
            return CONVERGED
        if s['iteration'] >= self.options.max_iterations:
            return f'no convergence in {self.options.max_iterations} iterations'
        return None

    def run(self, values=None) -> Fit:
        """Fit from ``values`` (default: the description's) and return the ``Fit``."""
        s = self.init(values)
        while (reason := self.terminate(s)) is None:
            self.step(s)
            if self.progress is not None:
                rms = math.sqrt(s['cost'] / max(s['residual'].size, 1))
                self.progress(f"iteration {s['iteration']}: whitened rms {rms:.4g}, "
                              + ', '.join(f'{n}={v:.6g}' for n, v in
                                          zip(self.names, self.values_of(s['theta']))))
        return self._fit(s, reason)

    def _fit(self, s: dict, reason: str) -> Fit:
        values, directions, keep = self._split(s['design'])
        m, k = s['residual'].size, s['theta'].size
        rank = int(keep.sum())
        informative, null = directions[keep], directions[~keep]
        share = np.sum(null**2, axis=0) if null.size else np.zeros(k)
        unidentifiable = tuple(n for n, w in zip(self.names, share) if w > UNIDENTIFIABLE_SHARE)
        cov = informative.T @ np.diag(1.0 / values[keep] ** 2) @ informative
        dof = m - rank
        scale2 = 1.0 if self.options.noise_known else (s['cost'] / dof if dof > 0 else math.nan)
        cov = cov * scale2
        std_theta = np.sqrt(np.diag(cov))
        bad = np.array([n in unidentifiable for n in self.names])
        std_theta[bad] = math.inf
        if self.options.noise_known or dof <= 0:
            quantile = 1.959963984540054
        else:
            from scipy.stats import t as student_t      # 0.4 s to import: here, not at start-up
            quantile = float(student_t.ppf(0.975, dof))
        theta = s['theta']
        value = self.values_of(theta)
        slope = np.array([p.from_theta(t) + (1.0 if p.leaf == 'poisson_ratio' else 0.0)
                          for p, t in zip(self.parameters, theta)])
        high = np.array([p.theta_high for p in self.parameters])
        interval = np.column_stack([self.values_of(theta - quantile * std_theta),
                                    self.values_of(np.minimum(theta + quantile * std_theta,
                                                              high))])
        interval[bad] = math.nan
        with np.errstate(invalid='ignore', divide='ignore'):
            correlation = cov / np.outer(std_theta, std_theta)
        correlation[bad, :] = math.nan
        correlation[:, bad] = math.nan
        per_load, tips, sensors, tip_all, sensor_all = self._report(s['results'], value)
        return Fit(
            converged=reason == CONVERGED, reason=reason, names=self.names, start=s['start'],
            values=value, std=slope * std_theta, interval=interval, correlation=correlation,
            singular_values=values, unidentifiable=unidentifiable,
            at_bound=tuple(n for n, t, h in zip(self.names, theta, high) if t >= h),
            noise='given' if self.options.noise_known else 'estimated from the residuals',
            noise_scale=math.sqrt(s['cost'] / m) if m else math.nan,
            iterations=s['iteration'], time_s=time.perf_counter() - s['began'],
            rms_per_load=per_load, tip_rms_m=_rms(tip_all), sensor_rms_m=_rms(sensor_all),
            predicted_tips=tips, predicted_sensors=sensors)

    def _report(self, results: list, values: np.ndarray):
        """Return the rms per load, predicted tips and sensors, and every residual (m)."""
        model = results[0].problem.model
        tips, sensors, groups = [], [], {}
        tip_all, sensor_all = [], []
        for obs, result in zip(self.observations, results):
            tip_used, sensors_used = self._measured(obs)
            tip = self._tip(result.q)[0]
            tips.append(tip)
            lengths = model.sensor_paths.lengths(result.q) if model.sensor_paths else np.zeros(0)
            sensors.append(lengths)
            group = groups.setdefault(float(obs.load_gf), {'tip': [], 'sensors': [], 'count': 0})
            group['count'] += 1
            group['tip'] += list(tip[tip_used] - obs.tip[tip_used])
            tip_all += list(tip[tip_used] - obs.tip[tip_used])
            if sensors_used.any():
                gap = list(lengths[sensors_used] - obs.sensors[sensors_used])
                group['sensors'] += gap
                sensor_all += gap
        per_load = {load: {'tip_m': _rms(g['tip']), 'sensors_m': _rms(g['sensors']),
                           'count': g['count']} for load, g in sorted(groups.items())}
        return per_load, np.array(tips), np.array(sensors), tip_all, sensor_all


def _rms(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values**2))) if values.size else math.nan


def forward_tips(data: dict, parameters: list[Parameter], values, observations, gravity,
                 strains: StrainSet = FULL,
                 solver_options: SolverOptions | None = None) -> np.ndarray:
    """Return the model's tip (N, 3) for each observation at the parameter values."""
    fit = Identification(data, parameters, observations, gravity,
                         IdentificationOptions(strains=strains,
                                               solver=solver_options or SolverOptions()))
    theta = fit.theta_of(values)
    fit.decide_rods(theta)
    results = fit.evaluate(theta, rows=False)[0]
    return np.array([fit._tip(r.q)[0] for r in results])
