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
The strains a scene calls for: solve on the cheapest rung of a ladder that is accurate enough.

A ladder of nested strain sets runs from the cheapest to the reference (``LADDER``: the
paper's strains up to ``FULL``). The tip error of rung k against the top is estimated a
posteriori: rung k's answer x_k is a state of the top model (``embedding``), x^ = E x_k, and
one Newton step of the top model's equilibrium (12) from it,

    x^+ = x^ - J_top(x^)^-1 r_top(x^),

is quadratically close to the top's equilibrium when x^ is close. The estimates are the distance
between the tips of x^+ (top model) and x_k (rung k), and the largest difference of their
sensor lengths. A rung is within the tolerances when its tip estimate is at most ``tolerance``
(default 0.5 mm) and, unless ``sensor_tolerance`` is 0, its sensor estimate at most that
(default 0.1 mm, about the sensors' noise: the paper's strains miss the stretch gradient of a
hanging body by 0.26 mm of sensor length). An estimate costs one residual, one analytic
Jacobian and one LU of the top model (about 0.9 ms on the two-module robot).

Decisions are taken when the scene changes materially: the first command, a change of the
tip-load frame, a tip force or moment that moved by more than ``RECHECK_LOAD`` of its size (or
``RECHECK_FORCE``, ``RECHECK_MOMENT``), or a rod more than ``RECHECK_LENGTH`` from the command
of the last decision. Between decisions the rung stays, and a warm solve costs what that rung
costs. At a decision the current rung is estimated; while it is not within the tolerances
the next rung is solved and estimated: from the answer below, enriched, when that was
estimated within ``CARRY_LIMIT`` at the tip, else cold (on its load path: from a worse
answer, Newton landed on another equilibrium in 6 of 31 random bent, loaded scenes, always
from estimates above 40 mm). If the current rung was within the tolerances, the rungs below
are tried, from the answer above, while they are. The rung chosen is the lowest within the
tolerances whose next lower rung is not, wherever the search started: with estimates that
fall along the ladder, that is the cheapest, and the same as a fresh start would choose.

Rod compliance is decided at the same moments, first, on any ladder: where the rods are
inextensible, a decision estimates how far their stretch would move the tip
(``checks.RodSprings``: one linear solve with the answer's Jacobian). Where the scene leaves
it to the selector (``Scene.rod_compliance`` None) and that is beyond ``tolerance``, every
rung's rods become axial springs, the command is solved again from the answer, and they stay
springs for the selector's life. Where the scene keeps them inextensible (False),
``rods.warning`` says so.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .description import RobotDescription
from .model import RobotModel
from .sampling import ShapeSampler, sensor_lengths
from .scene import Scene
from .checks import RodSprings
from .solver import SolverOptions, StaticResult, StaticsSolver, factorise, newton_step
from .statics import StaticsProblem
from .strain_presets import StrainSet, embedding

TIP_TOLERANCE = 5e-4      # m, the default
SENSOR_TOLERANCE = 1e-4   # m, the default; about the PSS' noise
RECHECK_LOAD = 0.1        # relative change of the tip force or moment
RECHECK_FORCE = 0.02      # N
RECHECK_MOMENT = 0.002    # N m
RECHECK_LENGTH = 2e-3     # m, on any rod
CARRY_LIMIT = 10e-3       # m: a richer rung starts from a poorer one's answer within this


class Rung:
    """One discretisation of the robot: its model and a solver per tip-load frame."""

    def __init__(self, strains: StrainSet, description: RobotDescription, scene: Scene,
                 options: SolverOptions):
        self.strains = strains
        self.model = RobotModel(strains.apply(description))
        self.scene = scene
        self.options = options
        self.tip_sampler = ShapeSampler(self.model, 2)
        self.solvers: dict[str | None, StaticsSolver] = {}

    def with_springs(self) -> None:
        """Make the rods axial springs from now on (the model stays; the solvers are new)."""
        self.scene = self.scene.with_changes(rod_compliance=True)
        self.solvers = {}

    def solver(self, frame: str | None, wrench: np.ndarray | None) -> StaticsSolver:
        """Return the solver for a tip load in 'base' or 'tip' axes, or none (frame None)."""
        solver = self.solvers.get(frame)
        if solver is None:
            scene = (self.scene if frame is None
                     else self.scene.with_changes(tip_wrench=wrench, tip_frame=frame))
            solver = self.solvers[frame] = StaticsSolver(StaticsProblem(self.model, scene),
                                                         self.options)
        elif frame is not None and not np.array_equal(solver.problem.scene.tip_wrench, wrench):
            solver.problem.set_tip_wrench(wrench)
        return solver

    def tip(self, q: np.ndarray) -> np.ndarray:
        """Return the tip position (m) of q."""
        return self.tip_sampler.poses(q)[1][:3, 3]


class Estimate(NamedTuple):
    """Estimated errors of a rung's answer against the top rung's (m)."""

    tip: float
    sensors: float   # the largest over the sensors' lengths; 0 without sensors


EXACT = Estimate(0.0, 0.0)
UNKNOWN = Estimate(math.inf, math.inf)


@dataclass(frozen=True)
class Selection:
    """A solve on one rung, with the estimate that chose it."""

    result: StaticResult
    rung: int
    strains: StrainSet
    estimate: Estimate | None   # against the top rung, at the last decision; None: not taken
    decided: bool               # whether this solve took a decision
    decision_time_s: float      # spent on estimates and on other rungs' solves
    compliance_effect: float | None = None  # m, the rods' stretch at the tip, when decided


class StrainSelector:
    """
    Solves each command on a rung of ``ladder``, chosen as the module docstring says.

    A ladder of one strain set is a fixed preset: no estimates, no decisions.
    """

    def __init__(self, description: RobotDescription, scene: Scene, options: SolverOptions,
                 ladder: tuple[StrainSet, ...], tolerance: float = TIP_TOLERANCE,
                 sensor_tolerance: float = SENSOR_TOLERANCE):
        if not ladder:
            raise ValueError('strains: the ladder is empty')
        if not 0.0 < tolerance < math.inf:
            raise ValueError(f'strain_tolerance: {tolerance}; accepted range (0, inf) m')
        if not 0.0 <= sensor_tolerance < math.inf:
            raise ValueError(f'strain_sensor_tolerance: {sensor_tolerance}; accepted: 0 (not '
                             'used) or more, m')
        self.description = description
        self.scene = scene
        self.options = options
        self.ladder = tuple(ladder)
        self.tolerance = tolerance
        self.sensor_tolerance = sensor_tolerance
        self.rungs: dict[int, Rung] = {}
        self.current = 0
        self.estimate: Estimate | None = None
        self.rods = RodSprings(scene.rod_compliance, tolerance)
        self._decided_at: tuple | None = None   # (lengths, frame, wrench) of the last decision

    @property
    def adaptive(self) -> bool:
        """Tell whether the selector chooses among several rungs."""
        return len(self.ladder) > 1

    def rung(self, k: int) -> Rung:
        """Return rung k, built on first use."""
        if k not in self.rungs:
            self.rungs[k] = Rung(self.ladder[k], self.description, self.scene, self.options)
        return self.rungs[k]

    def solve(self, lengths: np.ndarray, frame: str | None = None,
              wrench: np.ndarray | None = None,
              previous: StaticResult | None = None) -> Selection:
        """
        Solve a command on the current rung, first deciding the rung if the scene changed.

        ``frame`` is 'base' or 'tip' for a ``wrench`` (fx, fy, fz, mx, my, mz), None for none.
        ``previous``, the last good answer (of any rung), warm-starts the solve. A failed
        solve comes back as it is, with no decision taken.
        """
        lengths = np.asarray(lengths, dtype=float)
        if wrench is not None and not any(wrench.tolist()):
            frame, wrench = None, None      # no tip load: the problem without one
        result = self._solve(self.current, lengths, frame, wrench, previous)
        if not (result.converged and self._material(lengths, frame, wrench)):
            return Selection(result, self.current, self.ladder[self.current], self.estimate,
                             False, 0.0, self.rods.effect)
        started = time.perf_counter()
        result = self._decide_compliance(result, lengths, frame, wrench)
        if not (self.adaptive and result.converged):
            self._decided_at = (lengths.tolist(), frame, None if wrench is None else wrench.copy())
            return Selection(result, self.current, self.ladder[self.current], self.estimate,
                             True, time.perf_counter() - started, self.rods.effect)
        k, estimate = self.current, self._estimate(self.current, result, lengths, frame, wrench)
        within = self.within(estimate)
        while not self.within(estimate) and k + 1 < len(self.ladder):
            start = result if estimate.tip <= CARRY_LIMIT else None
            climbed = self._solve(k + 1, lengths, frame, wrench, start)
            if not climbed.converged:
                break
            k, result = k + 1, climbed
            estimate = self._estimate(k, result, lengths, frame, wrench)
        while within and k > 0:
            lower = self._solve(k - 1, lengths, frame, wrench, result)
            if not lower.converged:
                break
            lower_estimate = self._estimate(k - 1, lower, lengths, frame, wrench)
            if not self.within(lower_estimate):
                break
            k, result, estimate = k - 1, lower, lower_estimate
        self.current, self.estimate = k, estimate
        self._decided_at = (lengths.tolist(), frame, None if wrench is None else wrench.copy())
        return Selection(result, k, self.ladder[k], estimate, True,
                         time.perf_counter() - started, self.rods.effect)

    def _decide_compliance(self, result: StaticResult, lengths, frame, wrench) -> StaticResult:
        """Make the rods springs where their stretch moves the tip beyond the tolerance."""
        if not self.rods.decide(result.problem, result.x, lengths, result.jacobian):
            return result
        self.scene = self.scene.with_changes(rod_compliance=True)
        for rung in self.rungs.values():
            rung.with_springs()
        springs = self.rung(self.current).solver(frame, wrench).solve(lengths, guess=result.x)
        return springs if springs.converged else result

    def within(self, estimate: Estimate) -> bool:
        """Tell whether an estimate meets the tip tolerance, and the sensors' if one is set."""
        return estimate.tip <= self.tolerance and (
            self.sensor_tolerance == 0.0 or estimate.sensors <= self.sensor_tolerance)

    def beyond_tolerance(self, estimate: Estimate | None) -> str | None:
        """Return a warning that an estimate misses the tolerances, saying by how much; or None."""
        if estimate is None or self.within(estimate):
            return None
        return (f'strains: estimated errors against the full strain model, tip '
                f'{1e3 * estimate.tip:.3g} mm and sensors {1e3 * estimate.sensors:.3g} mm, '
                f'beyond strain_tolerance {1e3 * self.tolerance:.3g} mm or '
                f'strain_sensor_tolerance {1e3 * self.sensor_tolerance:.3g} mm')

    def _solve(self, k: int, lengths, frame, wrench, previous: StaticResult | None
               ) -> StaticResult:
        """Solve on rung k: warm from ``previous`` if it is this rung's, else from its state."""
        rung = self.rung(k)
        solver = rung.solver(frame, wrench)
        if previous is None or not previous.converged or not self.options.warm_start:
            return solver.solve(lengths)
        if previous.problem.model is rung.model:
            return solver.solve(lengths, previous)
        return solver.solve(lengths, guess=self._carry(previous, rung.model))

    @staticmethod
    def _carry(previous: StaticResult, model: RobotModel) -> np.ndarray:
        """Return ``previous``'s x as a state of ``model``: enriched with zeros, or truncated."""
        source = previous.problem.model
        x = np.zeros(model.dof + previous.x.size - source.dof)
        x[model.dof:] = previous.x[source.dof:]
        if model.dof >= source.dof:
            x[embedding(source, model)] = previous.q
        else:
            x[:model.dof] = previous.q[embedding(model, source)]
        return x

    def _estimate(self, k: int, result: StaticResult, lengths, frame, wrench) -> Estimate:
        """Return the estimated tip and sensor errors of rung k's answer against the top rung."""
        top = len(self.ladder) - 1
        if k == top:
            return EXACT
        reference = self.rung(top)
        problem = reference.solver(frame, wrench).problem
        x = self._carry(result, reference.model)
        r, jac = problem.evaluate(x, lengths)
        factor = factorise(problem, jac)
        if factor is None:
            return UNKNOWN
        stepped = (x + newton_step(problem, factor, r))[:reference.model.dof]
        own, q = self.rung(k), result.q
        tip = float(np.linalg.norm(reference.tip(stepped) - own.tip(q)))
        sensors = np.abs(sensor_lengths(reference.model, stepped) - sensor_lengths(own.model, q))
        estimate = Estimate(tip, float(sensors.max(initial=0.0)))
        return estimate if all(map(math.isfinite, estimate)) else UNKNOWN

    def _material(self, lengths, frame, wrench) -> bool:
        """Tell whether the scene moved materially since the last decision."""
        if self._decided_at is None:
            return True
        old_lengths, old_frame, old_wrench = self._decided_at
        if frame != old_frame or any(abs(new - old) > RECHECK_LENGTH
                                     for new, old in zip(lengths.tolist(), old_lengths)):
            return True
        if wrench is None or old_wrench is None:
            return (wrench is None) != (old_wrench is None)
        new, old = wrench.tolist(), old_wrench.tolist()
        for part, floor in ((slice(0, 3), RECHECK_FORCE), (slice(3, 6), RECHECK_MOMENT)):
            change = math.dist(new[part], old[part])
            size = max(math.hypot(*new[part]), math.hypot(*old[part]))
            if change > max(RECHECK_LOAD * size, floor):
                return True
        return False
