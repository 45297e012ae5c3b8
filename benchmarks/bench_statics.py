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
Solve-time benchmark of the statics core (prints figures; not a test).

18-DOF two-module robot, hanging under gravity with a 200 gf tip load:
- warm: a trajectory of 1 mm rod steps, each solve warm-started from the last;
- cold: random paper configurations, each solved from the straight state;
- baseline: the same problems with scipy.optimize.root(method='hybr') and a
  finite-difference Jacobian on the same residual (the paper's fsolve approach),
  warm- and cold-started alike. Ratios are of medians measured in this run.

Then what the load path and the ``auto`` strain preset cost (markdown tables):
- load path: a cold solve (the solver as is: meet the command unloaded, then follow the
  load) against one Newton run from the straight state at the full load (``Newton`` alone,
  no path), on the cold set above and on the hard cases (S and C, horizontal, 300 gf down,
  paper and full strains): times, and whether the one run reaches the same equilibrium;
- presets: warm, load-change, rod-step and cold solves on every rung of ``LADDER`` and on
  ``auto`` (with and without a decision, and its first solve), hanging with the 200 gf
  tip load along gravity and with 200 gf across it (+z).

Run on one core: ``taskset -c 0 python benchmarks/bench_statics.py``.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import time  # noqa: E402
from typing import NamedTuple  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import root  # noqa: E402

from rdsr_model.gvs import kinematics  # noqa: E402
from rdsr_model.gvs.checks import stability  # noqa: E402
from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs  # noqa: E402
from rdsr_model.gvs.description import load_description, RobotDescription  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402
from rdsr_model.gvs.sampling import ShapeSampler  # noqa: E402
from rdsr_model.gvs.scene import Scene  # noqa: E402
from rdsr_model.gvs.solver import Newton, SolverOptions, StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.gvs.strain_presets import FULL, LADDER, PAPER  # noqa: E402
from rdsr_model.gvs.strain_selection import (  # noqa: E402
    CHECK_LENGTH, RECHECK_LENGTH, RECHECK_LOAD, StrainSelector)
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402


def trajectory(model: RobotModel, steps: int, rng: np.random.Generator) -> np.ndarray:
    """Rod-length commands moving by at most 1 mm per rod per step."""
    start = arc_rod_lengths(model, random_arcs(model, rng))
    walk = np.cumsum(rng.uniform(-1e-3, 1e-3, size=(steps, start.size)), axis=0)
    return start + 0.03 * np.tanh(walk / 0.03)


def fd_solve(problem: StaticsProblem, lengths: np.ndarray, x0: np.ndarray, tol: float):
    scale = problem.row_scale

    def fun(x):
        return problem.residual(x, lengths) / scale

    return root(fun, x0, method='hybr', options={'xtol': tol})


def evaluation_bound(problem: StaticsProblem, lengths: np.ndarray, x: np.ndarray, warm: tuple,
                     cold: tuple) -> None:
    """
    Print the ratio over the FD baseline that the evaluation counts alone allow.

    Both solvers call the same compiled residual; ours calls the analytic Jacobian too. With
    no cost but those calls, ours takes (iterations + 1) residuals and its Jacobians, the
    baseline its ``nfev`` residuals: the ratio of those times bounds the speed-up.
    """
    def median_call(f) -> float:
        times = []
        for _ in range(300):
            t0 = time.perf_counter()
            f()
            times.append(time.perf_counter() - t0)
        return float(np.median(times))

    residual = median_call(lambda: problem.residual(x, lengths))
    jacobian = median_call(lambda: problem.evaluate(x, lengths))
    print(f'one residual {1e6 * residual:.1f} us, residual and Jacobian {1e6 * jacobian:.1f} us')
    for name, (iterations, jacobians, nfev) in (('warm', warm), ('cold', cold)):
        ours = np.mean(iterations) + 1.0, np.mean(jacobians)
        bound = np.mean(nfev) * residual / (ours[0] * residual + ours[1] * jacobian)
        print(f'{name}: ours {ours[0]:.2f} residuals and {ours[1]:.2f} Jacobians per solve, '
              f'the FD baseline {np.mean(nfev):.1f} residuals: at no other cost the ratio '
              f'would be {bound:.1f}x')


def stats(times: list[float]) -> tuple[float, float]:
    t = np.array(times) * 1e3
    return float(np.median(t)), float(np.percentile(t, 95))


S_COMMAND = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
C_COMMAND = np.array([0.160, 0.145, 0.160, 0.290, 0.290, 0.320])
HANGING = (9.81, 0.0, 0.0)
HORIZONTAL = (0.0, 0.0, -9.81)
LOAD_CHANGE = 1.2      # the tip load's change of a load event
ROD_STEP = 3e-3        # m: the largest rod change of a step event


def ms(times) -> float:
    """Return the median of times (s) in ms; nan if there are none."""
    return 1e3 * float(np.median(times)) if len(times) else float('nan')


def mean_ms(times) -> float:
    """Return the mean of times (s) in ms."""
    return 1e3 * float(np.mean(times))


def of(k: int, n: int) -> str:
    """Say 'k of n', or yes/no for a single case."""
    return ('yes' if k else 'no') if n == 1 else f'{k} of {n}'


def one_newton_run(problem: StaticsProblem, options: SolverOptions, lengths: np.ndarray):
    """Return one Newton run from the straight state at the full load: no load path."""
    with np.errstate(divide='ignore', over='ignore', invalid='ignore'):
        return Newton(problem, options).run(np.zeros(problem.size), lengths, 1.0)


def load_path_cost(problem: StaticsProblem, commands, repeats: int) -> dict:
    """Time cold solves (load path) and one Newton run (no path) on the same commands."""
    solver = StaticsSolver(problem)
    sampler = ShapeSampler(problem.model, 2)
    out = dict(path=[], run=[], steps=[], n=len(commands), converged=0, stable=0,
               path_stable=0, tip_mm=[])
    for lengths in commands:
        for _ in range(repeats):
            t0 = time.perf_counter()
            result = solver.solve(lengths)
            out['path'].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run = one_newton_run(problem, solver.options, lengths)
            out['run'].append(time.perf_counter() - t0)
        result.require()
        out['steps'].append(result.continuation_steps)
        out['path_stable'] += stability(problem, result.x, lengths).stable
        if run.converged:
            out['converged'] += 1
            out['stable'] += stability(problem, run.x, lengths).stable
            tip = sampler.poses(run.x[:problem.dof])[1][:3, 3] - sampler.poses(result.q)[1][:3, 3]
            out['tip_mm'].append(1e3 * float(np.linalg.norm(tip)))
    return out


def print_load_path(rows: list[tuple[str, int, dict]]) -> None:
    """Print the load path table."""
    print(
        '\n### Load path: cold solve against one Newton run at the full load\n\n'
        'Medians of this run. Cold solve: `StaticsSolver.solve` from straight (meet the command '
        'unloaded, then follow the load). Measured against: one `Newton(problem, options).run` '
        'from the straight state at the full load, no path, on the same commands.\n'
    )
    print('| case | DOF | cold solve, load path | load steps (median / max) | one Newton run, '
          'no path | ratio | no-path converged | no-path tip from the load path\'s (max) | '
          'stable: load path / no path |')
    print('|---|---|---|---|---|---|---|---|---|')
    for name, dof, c in rows:
        tip = f'{max(c["tip_mm"]):.3f} mm' if c['tip_mm'] else '-'
        print(
            f'| {name} | {dof} | {ms(c["path"]):.2f} ms | {np.median(c["steps"]):g} / '
            f'{max(c["steps"])} | {ms(c["run"]):.2f} ms | {ms(c["path"]) / ms(c["run"]):.1f}x | '
            f'{of(c["converged"], c["n"])} | {tip} | {of(c["path_stable"], c["n"])} / '
            f'{of(c["stable"], c["n"]) if c["converged"] else "-"} |'
        )


def load_path_tables(description: RobotDescription, cold_commands, repeats: int) -> None:
    """Measure the load path's cost on the benchmark's cold set and on the hard cases."""
    hanging = Scene(gravity=HANGING, tip_wrench=[200 * GRAM_FORCE, 0, 0, 0, 0, 0])
    horizontal = Scene(gravity=HORIZONTAL, tip_wrench=[0, 0, -300 * GRAM_FORCE, 0, 0, 0])
    paper = RobotModel(description)
    rows = [(f'benchmark\'s cold set: {len(cold_commands)} random configurations, hanging, '
             '200 gf along gravity', paper.dof,
             load_path_cost(StaticsProblem(paper, hanging), cold_commands, 1))]
    for strains in (PAPER, FULL):
        model = RobotModel(strains.apply(description))
        problem = StaticsProblem(model, horizontal)
        for name, lengths in (('S', S_COMMAND), ('C', C_COMMAND)):
            rows.append((f'{name}, horizontal, 300 gf down, {strains.name} strains '
                         f'({repeats} repeats)', model.dof,
                         load_path_cost(problem, [lengths], repeats)))
    print_load_path(rows)


class Solve(NamedTuple):
    """What the tables need of one timed solve (no arrays: the runs keep little memory)."""

    time: float
    decided: bool
    checked: bool
    rung: int
    strains: str
    decision_time: float


class Timed:
    """Solves of one kind, timed."""

    def __init__(self):
        self.solves: list[Solve] = []
        self.failed = 0

    @property
    def times(self) -> list[float]:
        """Return the time (s) of each solve."""
        return [solve.time for solve in self.solves]

    def solve(self, selector: StrainSelector, *args):
        """Time one solve; return its result if converged, else None."""
        t0 = time.perf_counter()
        selection = selector.solve(*args)
        elapsed = time.perf_counter() - t0
        self.solves.append(Solve(elapsed, selection.decided, selection.checked, selection.rung,
                                 selection.strains.name, selection.decision_time_s))
        self.failed += not selection.result.converged
        return selection.result if selection.result.converged else None


def drive(selector: StrainSelector, wrench, commands, events, cold_commands, fresh=None
          ) -> dict[str, Timed]:
    """
    Run the preset protocol on one selector; return the timed solves by kind.

    warm: each trajectory step from the last answer. load: the tip load times LOAD_CHANGE at an
    event's command; step: the rods moved by ``events``' steps from there (after the load is
    back). cold: each command from straight; from a fresh selector if ``fresh`` makes one.
    """
    kinds = {kind: Timed() for kind in ('warm', 'load', 'step', 'cold')}
    previous = selector.solve(commands[0], 'base', wrench).result.require()
    at = {int(k) for k, _ in events}
    answers = {0: previous}
    for k, lengths in enumerate(commands[1:], 1):
        previous = kinds['warm'].solve(selector, lengths, 'base', wrench, previous) or previous
        if k in at:
            answers[k] = previous
    for k, step in events:
        base = selector.solve(commands[k], 'base', wrench, answers[k]).result.require()
        kinds['load'].solve(selector, commands[k], 'base', LOAD_CHANGE * wrench, base)
        back = selector.solve(commands[k], 'base', wrench, base).result.require()
        kinds['step'].solve(selector, commands[k] + step, 'base', wrench, back)
    for lengths in cold_commands:
        kinds['cold'].solve(fresh() if fresh else selector, lengths, 'base', wrench)
    return kinds


def against(auto: Timed, fixed: list[dict[str, Timed]], kind: str, keep) -> tuple:
    """Return auto's solves of a kind that ``keep`` keeps, and the same solves on its rung."""
    mine, theirs, rungs, decision = [], [], {}, []
    for i, solve in enumerate(auto.solves):
        if keep(solve):
            mine.append(solve.time)
            theirs.append(fixed[solve.rung][kind].solves[i].time)
            rungs[solve.strains] = rungs.get(solve.strains, 0) + 1
            decision.append(solve.decision_time)
    used = ', '.join(f'{name} {n}' for name, n in sorted(
        rungs.items(), key=lambda item: [s.name for s in LADDER].index(item[0])))
    return mine, theirs, used, decision


def preset_table(description: RobotDescription, title: str, wrench: np.ndarray, commands,
                 events, cold_commands) -> None:
    """Measure and print the costs of every rung and of auto in one scene."""
    scene, options = Scene(gravity=HANGING), SolverOptions()
    fixed_selectors = [StrainSelector(description, scene, options, (s,)) for s in LADDER]
    auto = StrainSelector(description, scene, options, LADDER)
    for k in range(len(LADDER)):
        auto.rung(k)

    def fresh() -> StrainSelector:
        selector = StrainSelector(description, scene, options, LADDER)
        selector.rungs.update(auto.rungs)     # rungs already built
        return selector

    fixed = [drive(s, wrench, commands, events, cold_commands) for s in fixed_selectors]
    mine = drive(auto, wrench, commands, events, cold_commands, fresh)
    print(
        f'\n### Preset costs: {title}\n\nMedians of this run: {len(commands) - 1} warm 1 mm '
        f'steps (the warm trajectory\'s first), {len(events)} load events (tip load x'
        f'{LOAD_CHANGE:g} at a trajectory point) and rod steps ({1e3 * ROD_STEP:g} mm largest, '
        f'from there), {len(cold_commands)} cold solves (the cold set\'s first). Fixed presets '
        'are measured against paper.\n'
    )
    print(f'| preset | DOF | warm, 1 mm rod step | tip load x{LOAD_CHANGE:g} | '
          f'{1e3 * ROD_STEP:g} mm rod step | cold, from straight |')
    print('|---|---|---|---|---|---|')
    base = {kind: ms(fixed[0][kind].times) for kind in ('warm', 'load', 'step', 'cold')}
    for k, strains in enumerate(LADDER):
        cells = []
        for kind in ('warm', 'load', 'step', 'cold'):
            t = ms(fixed[k][kind].times)
            cells.append(f'{t:.2f} ms' + (f' ({t / base[kind]:.1f}x)' if k else ''))
        dof = auto.rung(k).model.dof
        print(f'| {strains.name} ({strains.label()}) | {dof} | ' + ' | '.join(cells) + ' |')
    rows = (
        ('warm 1 mm step, no check or decision (within the check distance and '
         f'{100 * RECHECK_LOAD:g} % of the load)', 'warm',
         lambda s: not (s.decided or s.checked), ms),
        ('warm 1 mm step that checks its rung (past the check distance, '
         f'{1e3 * RECHECK_LENGTH:g}-{1e3 * CHECK_LENGTH:g} mm, from the last check)', 'warm',
         lambda s: s.checked, ms),
        ('warm 1 mm step that decides (a check that failed)', 'warm', lambda s: s.decided, ms),
        ('every warm 1 mm step, decisions included: **mean**', 'warm', lambda s: True, mean_ms),
        (f'tip load x{LOAD_CHANGE:g} (decides)', 'load', lambda s: True, ms),
        (f'{1e3 * ROD_STEP:g} mm rod step (checks)', 'step', lambda s: True, ms),
        ('first solve, fresh selector with rungs built (decides)', 'cold', lambda s: True, ms),
    )
    print('\n| auto solve | solves | median | p95 | rungs used | of it, decision (median) | '
          'measured against: the same solves on the rung used (fixed preset) | ratio |')
    print('|---|---|---|---|---|---|---|---|')
    for name, kind, keep, stat in rows:
        t, ref, used, decision = against(mine[kind], fixed, kind, keep)
        if not t:
            print(f'| {name} | 0 | - | - | - | - | - | - |')
            continue
        what = 'cold solves' if kind == 'cold' else 'same steps'
        print(f'| {name} | {len(t)} | {stat(t):.2f} ms | {1e3 * np.percentile(t, 95):.2f} ms | '
              f'{used} | {stat(decision):.2f} ms | {stat(ref):.2f} ms ({what}) | '
              f'{stat(t) / stat(ref):.1f}x |')
    failed = sum(timed.failed for runs in fixed + [mine] for timed in runs.values())
    if failed:
        print(f'\n{failed} solves failed (their times are included).')


def warm_path_table(description: RobotDescription, steps: int, seed: int) -> None:
    """
    Time warm solves under each setting of the compiled warm path, per strain rung.

    ``WARM_CONTRACTION``: a Broyden step contracting |R r|_inf less hands over to the Python
    solver, which refreshes J; ``WARM_SLOWDOWN``: a solve taking more residual evaluations
    than the factorisation's first one plus this refreshes J at its solution. Each setting
    against the defaults, in the same run.
    """
    import rdsr_model.gvs.solver as solver_module
    defaults = {'WARM_CONTRACTION': solver_module.WARM_CONTRACTION,
                'WARM_SLOWDOWN': solver_module.WARM_SLOWDOWN}
    settings = [('WARM_CONTRACTION', c) for c in sorted({0.05, 0.1, 0.2, 0.5})]
    settings += [('WARM_SLOWDOWN', k) for k in (1, 2, 10**6)]
    scene = Scene(gravity=HANGING, tip_wrench=[200 * GRAM_FORCE, 0, 0, 0, 0, 0])
    print('\n### Warm path settings\n')
    print(f'Medians of {steps} warm 1 mm steps per rung, hanging, 200 gf; each setting (the '
          f'others at their defaults, {defaults}) against the defaults in this run '
          '(iterations, Jacobians per solve; a slowdown of 10^6 never refreshes).\n')
    print('| rung | DOF | ' + ' | '.join(f'{name.lower()} {value:g}' for name, value in settings)
          + ' |')
    print('|---|---|' + '---|' * len(settings))
    for rung in (PAPER, *[r for r in LADDER if r.name == 'medium'], FULL):
        model = RobotModel(rung.apply(description))
        problem = StaticsProblem(model, scene)
        commands = trajectory(model, steps + 1, np.random.default_rng(seed))
        cells = []
        for name, value in [(None, None)] + settings:
            if name is not None:
                setattr(solver_module, name, value)
            solver = StaticsSolver(problem)
            previous = solver.solve(commands[0]).require()
            times, iters, jacs = [], [], []
            for lengths in commands[1:]:
                t0 = time.perf_counter()
                previous = solver.solve(lengths, previous).require()
                times.append(time.perf_counter() - t0)
                iters.append(previous.iterations)
                jacs.append(previous.jacobian_evaluations)
            cells.append((ms(times), np.mean(iters), np.mean(jacs)))
            for key, default in defaults.items():
                setattr(solver_module, key, default)
        base = cells[0][0]
        print(f'| {rung.name} | {model.dof} | ' + ' | '.join(
            f'{t:.3f} ms ({t / base:.2f}x; {i:.1f} it, {j:.2f} J)' for t, i, j in cells[1:])
            + ' |')


def preset_tables(description: RobotDescription, commands, cold_commands, events: int,
                  rng: np.random.Generator) -> None:
    """Measure the presets' costs hanging with the tip load along gravity, and across it."""
    at = np.linspace(1, len(commands) - 1, events).astype(int)
    steps = rng.uniform(-1.0, 1.0, size=(events, commands.shape[1]))
    steps *= ROD_STEP / np.max(np.abs(steps), axis=1, keepdims=True)
    events = list(zip(at, steps))
    for title, wrench in (
        ('hanging (gravity along +x), 200 gf tip load along +x', [200 * GRAM_FORCE, 0, 0]),
        ('hanging (gravity along +x), 200 gf side load along +z', [0, 0, 200 * GRAM_FORCE]),
    ):
        preset_table(description, title, np.r_[wrench, 0, 0, 0], commands, events,
                     cold_commands)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--warm-steps', type=int, default=300)
    parser.add_argument('--cold', type=int, default=100)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--repeats', type=int, default=20, help='of each hard load-path case')
    parser.add_argument('--preset-steps', type=int, default=200, help='warm steps per preset')
    parser.add_argument('--preset-events', type=int, default=40,
                        help='load changes and rod steps per preset')
    parser.add_argument('--preset-cold', type=int, default=40, help='cold solves per preset')
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    description = load_description(config_path('rdsr_two_module.yaml'))
    model = RobotModel(description)
    scene = Scene(gravity=[9.81, 0.0, 0.0], tip_wrench=[200 * GRAM_FORCE, 0, 0, 0, 0, 0])
    problem = StaticsProblem(model, scene)
    solver = StaticsSolver(problem)
    tol = solver.options.tolerance
    kernel = 'numba' if kinematics.using_compiled() else 'numpy'
    print(
        f'rdsr_model statics benchmark: {model.dof} DOF, {problem.size} unknowns, '
        f'{problem.tree.size} stations, load kernel: {kernel}'
    )
    solver.solve(problem.rest_lengths + 1e-3)  # compile / warm caches

    commands = trajectory(model, args.warm_steps, rng)
    warm, warm_fd, iters, jacs, tip_diff, nfev = [], [], [], [], [], []
    previous = solver.solve(commands[0]).require()
    x_fd = previous.x.copy()
    for lengths in commands[1:]:
        t0 = time.perf_counter()
        result = solver.solve(lengths, previous).require()
        warm.append(time.perf_counter() - t0)
        iters.append(result.iterations)
        jacs.append(result.jacobian_evaluations)
        t0 = time.perf_counter()
        fd = fd_solve(problem, lengths, x_fd, tol)
        warm_fd.append(time.perf_counter() - t0)
        nfev.append(fd.nfev)
        tip_diff.append(np.max(np.abs(fd.x - result.x)))
        previous, x_fd = result, fd.x

    cold, cold_fd, cold_fail_fd, cold_commands = [], [], 0, []
    cold_iters, cold_jacs, cold_nfev = [], [], []
    for _ in range(args.cold):
        lengths = arc_rod_lengths(model, random_arcs(model, rng))
        cold_commands.append(lengths)
        t0 = time.perf_counter()
        result = solver.solve(lengths)
        cold.append(time.perf_counter() - t0)
        assert result.converged, result.reason
        cold_iters.append(result.iterations)
        cold_jacs.append(result.jacobian_evaluations)
        t0 = time.perf_counter()
        fd = fd_solve(problem, lengths, np.zeros(problem.size), tol)
        cold_fd.append(time.perf_counter() - t0)
        cold_fail_fd += int(not fd.success)
        cold_nfev.append(fd.nfev)

    wm, wp = stats(warm)
    fm, fp = stats(warm_fd)
    cm, cp = stats(cold)
    bm, bp = stats(cold_fd)
    print(
        f'warm ({len(warm)} solves, 1 mm steps): median {wm:.3f} ms, p95 {wp:.3f} ms, '
        f'mean {np.mean(iters):.2f} iterations, {np.mean(jacs):.2f} Jacobians   '
        '[target median <= 0.1 ms]'
    )
    print(
        f'cold ({len(cold)} solves from straight):  median {cm:.3f} ms, p95 {cp:.3f} ms   '
        f'[target <= 1 ms]'
    )
    print(
        f'FD baseline (root hybr) warm: median {fm:.3f} ms, p95 {fp:.3f} ms; '
        f'max |x_fd - x| = {np.max(tip_diff):.2e}'
    )
    print(
        f'FD baseline (root hybr) cold: median {bm:.3f} ms, p95 {bp:.3f} ms, '
        f'{cold_fail_fd} of {len(cold)} reported failure'
    )
    print(
        f'speed-up over the FD baseline: warm {fm / wm:.1f}x, cold {bm / cm:.1f}x   '
        '[target >= 10x]'
    )
    evaluation_bound(problem, commands[-1], previous.x, (iters, jacs, nfev),
                     (cold_iters, cold_jacs, cold_nfev))
    warm_path_table(description, args.preset_steps, args.seed)
    load_path_tables(description, cold_commands, args.repeats)
    preset_tables(description, commands[:args.preset_steps + 1], cold_commands[:args.preset_cold],
                  args.preset_events, rng)


if __name__ == '__main__':
    main()
