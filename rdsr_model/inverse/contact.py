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
Contact sensing: one point force at an unknown place along the body, and the place.

A contact can press anywhere on the body. At each candidate place s_k (arc length from the
base, every ``spacing`` along the soft links, to their distal ends) the force there is fitted
as the tip load is (``TipLoadEstimator`` with ``contact``: the force in base axes, the moduli,
the same data, noise and priors). The cost of each fit, C_k, the chi-square of its whitened
data and prior residuals, is the profile of the place: the fits share their data, so the
place is the minimum of the parabola through the best candidate and its neighbours, and its
standard deviation follows from the parabola's curvature, sigma_s^2 = 2 / C'' (where the cost
rises by 1). The force is fitted again there (cold, on a problem with the contact at that
place), its covariance that fit's.

The place is observable where the profile has one clear minimum: its parabola curves upward,
sigma_s is at most ``place_std``, and no candidate beyond the neighbours explains the data
nearly as well (within ``AMBIGUITY`` of the best cost). A small force, or one along the
backbone, bends too little to be placed: its place is reported unobservable, not guessed. The
force is observable where its spread (the square root of its covariance's trace) is at most
``FORCE_RESOLVED`` of its size: from the sensors alone a bend tells f / E, so with the modulus
free within its prior the force rarely is; measured rod forces tell the two apart.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..gvs.checks import RodSprings
from ..gvs.model import RobotModel
from ..gvs.sampling import ShapeSampler
from ..gvs.solver import SolverOptions
from ..gvs.strain_selection import TIP_TOLERANCE
from .tip_load import EstimatorOptions, TipLoadEstimate, TipLoadEstimator

AMBIGUITY = 4.0      # a second place within this chi-square of the best: two places fit
FORCE_RESOLVED = 0.05   # a force known to this share of its size is observable


@dataclass(frozen=True)
class ContactEstimate:
    """A point contact's place and force, with their spreads and the profile they come from."""

    converged: bool
    reason: str
    arc_length: float           # m from the base along the body
    arc_length_std: float       # m; inf where the profile has no curved minimum
    observable: bool            # the place: one clear minimum, within ``place_std``
    force_observable: bool      # the force: its spread within FORCE_RESOLVED of its size
    force: np.ndarray           # N, base axes
    covariance: np.ndarray      # 3 x 3, N^2: of the fit at the place
    point: np.ndarray           # m, the contact's backbone point in the base frame
    candidates: np.ndarray      # m, arc lengths tried
    costs: np.ndarray           # chi-square of each candidate's fit (inf: failed)
    fit: TipLoadEstimate | None = field(default=None, repr=False)   # the best candidate's
    solve_time_s: float = 0.0
    fits: tuple = field(default=(), repr=False)     # every candidate's, for the next warm start


class ContactEstimator:
    """Estimates one point contact along the body: where, and how hard; warm from the last."""

    def __init__(self, model: RobotModel, gravity=(0.0, 0.0, 0.0),
                 solver_options: SolverOptions | None = None,
                 options: EstimatorOptions | None = None, spacing: float = 0.01,
                 place_std: float = 0.005, rod_compliance: bool | None = None):
        if not 0.001 <= spacing <= 0.1:
            raise ValueError(f'spacing: {spacing} m; accepted range [0.001, 0.1]')
        if not 0.0 < place_std < math.inf:
            raise ValueError(f'place_std: {place_std} m; accepted range (0, inf)')
        options = options or EstimatorOptions()
        self.model, self.spacing, self.place_std = model, spacing, place_std
        self.gravity, self.solver_options, self.options = gravity, solver_options, options
        places = []
        for i in model.bases:                       # the soft links
            link = model.links[i]
            for x in np.arange(link.length, 0.0, -spacing)[::-1]:
                places.append((link.name, float(x), float(model.link_start[i] + x)))
        self.places = places
        self.candidates = np.array([s for _, _, s in places])
        # The rods as springs: rod_compliance, or (None) decided on the best place's fit, for
        # every place at once, so that the places' fits stay comparable.
        self.rods = RodSprings(rod_compliance, TIP_TOLERANCE)
        self.estimators = self._estimators()
        self.sampler = ShapeSampler(model, self.candidates)

    def _estimators(self) -> list[TipLoadEstimator]:
        return [TipLoadEstimator(self.model, self.gravity, 'base', self.solver_options,
                                 self.options, (name, x), self.rods.springs)
                for name, x, _ in self.places]

    def estimate(self, lengths, measured, rod_forces=None, offsets=None,
                 previous: ContactEstimate | None = None, modulus_prior=None
                 ) -> ContactEstimate:
        """Estimate the contact for a rod command and measured sensor lengths, as ``estimate``."""
        found = self._estimate(lengths, measured, rod_forces, offsets, previous, modulus_prior)
        fit = found.fit
        if not (found.converged and fit is not None and fit.plausible
                and self.rods.decide(fit.result.problem, fit.result.x, fit.result.lengths)):
            return found
        self.estimators = self._estimators()
        return self._estimate(lengths, measured, rod_forces, offsets, None, modulus_prior)

    def _estimate(self, lengths, measured, rod_forces, offsets, previous: ContactEstimate | None,
                  modulus_prior) -> ContactEstimate:
        started = time.perf_counter()
        last = previous.fits if previous is not None and previous.fits else (
            (None,) * len(self.estimators))
        fits = [e.estimate(lengths, measured, rod_forces, offsets, warm, modulus_prior)
                for e, warm in zip(self.estimators, last)]
        costs = np.array([_cost(f) for f in fits])
        if not np.any(np.isfinite(costs)):
            nan = np.full(3, np.nan)
            return ContactEstimate(False, f'no candidate place converged: {fits[0].reason}',
                                   math.nan, math.inf, False, False, nan,
                                   np.full((3, 3), np.nan),
                                   nan, self.candidates, costs,
                                   solve_time_s=time.perf_counter() - started)
        best = int(np.argmin(costs))
        place, spread = self._vertex(best, costs)
        far = np.abs(np.arange(costs.size) - best) > 1
        ambiguous = bool(np.any(costs[far] - costs[best] < AMBIGUITY))
        fit = fits[best]
        if math.isfinite(spread):
            link, x = self.model.locate(place)
            there = TipLoadEstimator(self.model, self.gravity, 'base', self.solver_options,
                                     self.options, (self.model.links[link].name, x),
                                     self.rods.springs)
            refit = there.estimate(lengths, measured, rod_forces, offsets, None, modulus_prior)
            if refit.converged and refit.chi_square <= fit.chi_square:
                fit = refit
        poses = self.sampler.poses(fit.result.q)[0][:, :3, 3]
        point = np.array([np.interp(place, self.candidates, poses[:, k]) for k in range(3)])
        force, covariance = fit.wrench[:3].copy(), fit.covariance[:3, :3].copy()
        return ContactEstimate(
            True, 'converged', place, spread, spread <= self.place_std and not ambiguous,
            math.sqrt(np.trace(covariance)) <= FORCE_RESOLVED * np.linalg.norm(force),
            force, covariance, point, self.candidates,
            costs, fit, time.perf_counter() - started,
            tuple(f if f.converged else None for f in fits))

    def _vertex(self, best: int, costs: np.ndarray) -> tuple[float, float]:
        """
        Return the place of the profile's minimum and its std, from the best three candidates.

        At an end of the body (the tip, most often) the three are the end and the next two
        inward; the vertex is kept within them. A profile that does not curve upward there
        gives the std from its slope at the end (where the cost has risen by 1).
        """
        first = min(max(best - 1, 0), costs.size - 3)
        s, c = self.candidates[first:first + 3], costs[first:first + 3]
        if not np.all(np.isfinite(c)):
            return float(self.candidates[best]), math.inf
        a, b, _ = np.polyfit(s, c, 2)
        if a > 0.0:
            return float(np.clip(-b / (2 * a), s[0], s[2])), float(math.sqrt(1.0 / a))
        if best in (0, costs.size - 1):
            inward = 1 if best == 0 else -1
            rise = costs[best + inward] - costs[best]
            step = abs(self.candidates[best + inward] - self.candidates[best])
            return float(self.candidates[best]), float(step / rise) if rise > 0 else math.inf
        return float(self.candidates[best]), math.inf


def _cost(fit: TipLoadEstimate) -> float:
    """Return a fit's chi-square (data and prior): inf unless it converged."""
    if not fit.converged:
        return math.inf
    return fit.chi_square
