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

Decisions are taken when the load changes materially: the first command, a change of the
tip-load frame, or a tip force or moment that moved by more than ``RECHECK_LOAD`` of its size
(or ``RECHECK_FORCE``, ``RECHECK_MOMENT``). At a decision the current rung is estimated; while
it is not within the tolerances the next rung is solved and estimated: from the answer below,
enriched, when that was estimated within ``CARRY_LIMIT`` at the tip, else cold (on its load
path: from a worse answer, Newton landed on another equilibrium in 6 of 31 random bent, loaded
scenes, always from estimates above 40 mm). If the current rung was within the tolerances, the
rungs below are tried, from the answer above, while they are within ``DESCENT_MARGIN`` of them
(so that a rung near its tolerance is not left and taken again on alternate commands); a rung
found beyond that is not tried again while the load stays within the recheck thresholds of the
one it failed at and no rod is ``FAILED_LENGTH`` from where it did. A fresh start chooses the
lowest rung within the tolerances whose next lower rung is not: with estimates that fall along
the ladder, the cheapest.

Between decisions the rung stays, and a warm solve costs what that rung costs. When a rod is
more than the check distance from the command of the last check, the answer is checked: the
same estimate, its Newton step replaced by two chord steps on the top model's factorisation of
the last estimate (two residuals and two triangular solves, about a fifth of an estimate).
The second step's own move of the tip bounds what further steps would add: beyond
``STALE_SHARE`` of the tolerance, or beyond ``CHORD_RATE`` of the first step's (the
factorisation too far from J here), the estimate is made with J anew. Within the
tolerances the rung stays; beyond them, the check becomes a decision. Decisions estimate by
chord steps too, where they may. The check distance is ``RECHECK_LENGTH`` after a decision;
after a check, the rod travel at which the estimate, its share of the tolerances changing at
``CHECK_SAFETY`` times the rate of the last check, would reach them, within ``RECHECK_LENGTH``
and ``CHECK_LENGTH``. So the rung is checked every 2 mm of travel near its tolerances, every
10 mm far within them.

Rod compliance is decided at each decision and each check, first, on any ladder: where the
rods are inextensible, it estimates how far their stretch would move the tip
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
RECHECK_LENGTH = 2e-3     # m, on any rod: the shortest check distance
CHECK_LENGTH = 10e-3      # m, the longest check distance
CHECK_SAFETY = 3.0        # the rate a check distance allows for, over the last one seen
CARRY_LIMIT = 10e-3       # m: a richer rung starts from a poorer one's answer within this
FAILED_LENGTH = 10e-3     # m: a rung beyond the tolerances is tried again this far from there
FAILED_SCENES = 8         # the scenes remembered per rung where it was beyond the tolerances
DESCENT_MARGIN = 0.8      # of the tolerances: a lower rung is taken only within this
STALE_SHARE = 0.1         # of the tip tolerance: a check's second step beyond it re-decides
CHORD_RATE = 0.5          # or beyond this share of its first step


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
    decision_time_s: float      # spent on estimates, checks and other rungs' solves
    compliance_effect: float | None = None  # m, the rods' stretch at the tip, when decided
    checked: bool = False       # whether this solve checked its rung (and kept it)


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
        self.rods = RodSprings(scene.rod_compliance, tolerance)
        self._embeddings: dict[tuple, tuple] = {}   # ``_carry``'s, by the models' ids
        self.forget()

    def forget(self) -> None:
        """Forget the decisions, the checks' factorisation and the failed rungs (not the rods)."""
        self.current, self.estimate = 0, None      # the rung, its estimate (Estimate | None)
        self._decided_at: tuple | None = None   # (frame, wrench) of the last decision
        self._checked_at: list | None = None    # the lengths of the last decision or check
        self._check_distance = RECHECK_LENGTH   # m: rod travel from there to the next check
        self._factor: tuple | None = None       # ``_estimated``'s last (problem, Factor, x)
        self._failed: dict[int, list] = {}      # rung -> [(lengths, frame, wrench) beyond]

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
        change = self._change(lengths, frame, wrench) if result.converged else None
        if change is None:
            return Selection(result, self.current, self.ladder[self.current], self.estimate,
                             False, 0.0, self.rods.effect)
        started = time.perf_counter()
        result = self._decide_compliance(result, lengths, frame, wrench)
        travel = _travel(lengths, self._checked_at)
        self._checked_at, self._check_distance = lengths.tolist(), RECHECK_LENGTH
        if not (self.adaptive and result.converged):
            if change == 'load':
                self._decided_at = (frame, None if wrench is None else wrench.copy())
            return Selection(result, self.current, self.ladder[self.current], self.estimate,
                             change == 'load', time.perf_counter() - started, self.rods.effect,
                             change == 'rods')
        checked = None
        if change == 'rods':
            checked = self._estimated(self.current, result, lengths, frame, wrench, self._factor)
            if self.within(checked[0]):
                self._check_distance = self._next_check(self.estimate, checked[0], travel)
                self.estimate, self._factor = checked
                return Selection(result, self.current, self.ladder[self.current], checked[0],
                                 False, time.perf_counter() - started, self.rods.effect, True)
        k, result = self._decide(result, lengths, frame, wrench, checked)
        self._decided_at = (frame, None if wrench is None else wrench.copy())
        return Selection(result, k, self.ladder[k], self.estimate, True,
                         time.perf_counter() - started, self.rods.effect)

    def _decide(self, result: StaticResult, lengths, frame, wrench,
                estimated: tuple | None = None) -> tuple[int, StaticResult]:
        """
        Choose the rung for this command (module docstring); return it and its answer.

        ``estimated``: the current rung's ``_estimated`` of ``result``, if known.
        """
        k = self.current
        estimate, factor = estimated or self._estimated(k, result, lengths, frame, wrench,
                                                        self._factor)
        within = self.within(estimate)
        top = len(self.ladder) - 1
        while not self.within(estimate) and k + 1 < len(self.ladder):
            self._remember_failed(k, lengths, frame, wrench)
            near = estimate.tip <= CARRY_LIMIT
            if near and k + 1 == top and factor is not None:   # from the estimate's step
                climbed = self.rung(top).solver(frame, wrench).solve_from(lengths, factor[2],
                                                                          factor[1])
            else:
                climbed = self._solve(k + 1, lengths, frame, wrench, result if near else None)
            if not climbed.converged:
                break
            k, result = k + 1, climbed
            estimate, factor = self._estimated(k, result, lengths, frame, wrench, factor)
        while within and k > 0 and not self._failed_here(k - 1, lengths, frame, wrench):
            lower = self._solve(k - 1, lengths, frame, wrench, result)
            if not lower.converged:
                break
            lower_estimate, lower_factor = self._estimated(k - 1, lower, lengths, frame, wrench,
                                                           factor)
            if not self.within(Estimate(lower_estimate.tip / DESCENT_MARGIN,
                                        lower_estimate.sensors / DESCENT_MARGIN)):
                self._remember_failed(k - 1, lengths, frame, wrench)
                break
            k, result, estimate, factor = k - 1, lower, lower_estimate, lower_factor
        self.current, self.estimate, self._factor = k, estimate, factor
        return k, result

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

    def _carry(self, previous: StaticResult, model: RobotModel) -> np.ndarray:
        """Return ``previous``'s x as a state of ``model``: enriched with zeros, or truncated."""
        source = previous.problem.model
        key = (id(source), id(model))
        if key not in self._embeddings:     # the models kept with it: their ids stay theirs
            richer = model.dof >= source.dof
            self._embeddings[key] = (source, model, richer, embedding(source, model) if richer
                                     else embedding(model, source))
        richer, index = self._embeddings[key][2:]
        x = np.zeros(model.dof + previous.x.size - source.dof)
        x[model.dof:] = previous.x[source.dof:]
        if richer:
            x[index] = previous.q
        else:
            x[:model.dof] = previous.q[index]
        return x

    def _estimate(self, k: int, result: StaticResult, lengths, frame, wrench) -> Estimate:
        """Return the estimated tip and sensor errors of rung k's answer against the top rung."""
        return self._estimated(k, result, lengths, frame, wrench)[0]

    def _estimated(self, k: int, result: StaticResult, lengths, frame, wrench,
                   factor: tuple | None = None) -> tuple[Estimate, tuple | None]:
        """
        Return ``_estimate`` and (top problem, Factor, the state stepped to), or None.

        With ``factor``, of the top problem's J near here: two chord steps on it, where the
        second moves the tip little (``STALE_SHARE``, ``CHORD_RATE``: module docstring).
        Else, or where it is stale, the Newton step on J at E x_k.
        """
        top = len(self.ladder) - 1
        if k == top:
            return EXACT, None
        reference = self.rung(top)
        problem, n = reference.solver(frame, wrench).problem, reference.model.dof
        x = self._carry(result, problem.model)
        if factor is not None and factor[0] is problem:
            first = x + newton_step(problem, factor[1], problem.residual(x, lengths))
            second = first + newton_step(problem, factor[1], problem.residual(first, lengths))
            tips = [reference.tip(y[:n]) for y in (x, first, second)]
            moves = np.linalg.norm(np.diff(tips, axis=0), axis=1)
            if moves[1] <= min(STALE_SHARE * self.tolerance, CHORD_RATE * moves[0]):
                return self._compared(k, result, second, tips[2]), (problem, factor[1], second)
        r, jac = problem.evaluate(x, lengths)
        fresh = factorise(problem, jac)
        if fresh is None:
            return UNKNOWN, None
        stepped = x + newton_step(problem, fresh, r)
        return self._compared(k, result, stepped), (problem, fresh, stepped)

    def _compared(self, k: int, result: StaticResult, stepped: np.ndarray,
                  stepped_tip: np.ndarray | None = None) -> Estimate:
        """Return the tip and sensor differences of rung k's answer and a top-model state."""
        reference, own, q = self.rung(len(self.ladder) - 1), self.rung(k), result.q
        stepped = stepped[:reference.model.dof]
        if stepped_tip is None:
            stepped_tip = reference.tip(stepped)
        tip = float(np.linalg.norm(stepped_tip - own.tip(q)))
        sensors = np.abs(sensor_lengths(reference.model, stepped) - sensor_lengths(own.model, q))
        estimate = Estimate(tip, float(sensors.max(initial=0.0)))
        return estimate if all(map(math.isfinite, estimate)) else UNKNOWN

    def _change(self, lengths, frame, wrench) -> str | None:
        """
        Return what moved materially: 'load' (or the first command), 'rods', or None.

        The load against the last decision's, the rods against the last check's.
        """
        if self._decided_at is None:
            return 'load'
        if not _same_load(frame, wrench, *self._decided_at):
            return 'load'
        if _travel(lengths, self._checked_at) > self._check_distance:
            return 'rods'
        return None

    def _next_check(self, before: Estimate | None, now: Estimate, travel: float) -> float:
        """Return the rod travel to the next check (module docstring)."""
        share_now, share_before = self._share(now), self._share(before)
        rate = CHECK_SAFETY * abs(share_now - share_before) / travel
        if not math.isfinite(rate):
            return RECHECK_LENGTH
        reach = (1.0 - share_now) / rate if rate > 0.0 else CHECK_LENGTH
        return min(max(reach, RECHECK_LENGTH), CHECK_LENGTH)

    def _share(self, estimate: Estimate | None) -> float:
        """Return an estimate's largest share of its tolerances (inf: none)."""
        if estimate is None:
            return math.inf
        sensors = estimate.sensors / self.sensor_tolerance if self.sensor_tolerance else 0.0
        return max(estimate.tip / self.tolerance, sensors)

    def _failed_here(self, k: int, lengths, frame, wrench) -> bool:
        """Tell whether rung k was found beyond the tolerances at about this scene."""
        return any(_same_load(frame, wrench, old_frame, old_wrench)
                   and _travel(lengths, old_lengths) <= FAILED_LENGTH
                   for old_lengths, old_frame, old_wrench in self._failed.get(k, ()))

    def _remember_failed(self, k: int, lengths, frame, wrench) -> None:
        """Remember that rung k is beyond the tolerances here (the last ``FAILED_SCENES``)."""
        scenes = self._failed.setdefault(k, [])
        scenes.append((lengths.tolist(), frame, None if wrench is None else wrench.copy()))
        del scenes[:-FAILED_SCENES]


def _travel(lengths: np.ndarray, old: list | None) -> float:
    """Return the largest rod travel (m) from old lengths (inf: none)."""
    if old is None:
        return math.inf
    return max(abs(new - was) for new, was in zip(lengths.tolist(), old))


def _same_load(frame, wrench, old_frame, old_wrench) -> bool:
    """Tell whether a tip load is within the recheck thresholds of another (None: no load)."""
    if frame != old_frame:
        return False
    if wrench is None or old_wrench is None:
        return (wrench is None) == (old_wrench is None)
    new, old = wrench.tolist(), old_wrench.tolist()
    for part, floor in ((slice(0, 3), RECHECK_FORCE), (slice(3, 6), RECHECK_MOMENT)):
        change = math.dist(new[part], old[part])
        size = max(math.hypot(*new[part]), math.hypot(*old[part]))
        if change > max(RECHECK_LOAD * size, floor):
            return False
    return True
