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
What accuracy costs in time: strain sets and discretisations against a converged reference.

The reference has all six strains, converged (torsion 6, bending 8, stretch 6, shear 6, 16
intervals, tolerance 1e-12). Scenes (named groups of cases): hanging (gravity along +x)
unloaded and with 300 gf axial; hanging with 200-300 gf side loads (y, z) on the straight robot
and on bent ones (S, C, random paper configurations); horizontal (gravity along -z) with 0 and
300 gf down; bent configurations with an oblique 300 gf load. Every case is solved cold (on the
load path from the unloaded state) and warm (a 1 mm rod step from the solution).

Tables: the discretisation sweep (largest tip error over all cases, median and p95 times);
per scene, what the paper's strains, ``FULL``, ``FULL`` without shear, without torsion, with
stretch order 0 and the ``auto`` preset cost in millimetres and in time; auto's rungs, its
estimate against its actual error, and the ratios between consecutive rungs' errors; and the
time each effect (gravity, tip load, rod stiffness, the rods' axial compliance) costs on the
default preset (auto), and how far it moves the tip. The strain comparisons keep the rods
inextensible, as the reference has them; the compliance row lets ``auto`` make them springs
where their stretch moves the tip beyond the strain tolerance, as the nodes do, and times the
solves that follow (the switch itself, once, re-solves the command and builds the springs'
problems).

Usage: ``taskset -c 0 python benchmarks/study.py --out study [--update-docs]``
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402
from dataclasses import dataclass, replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from rdsr_model.gvs.checks import stability  # noqa: E402
from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs  # noqa: E402
from rdsr_model.gvs.description import load_description  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.gvs.sampling import ShapeSampler, sensor_lengths  # noqa: E402
from rdsr_model.gvs.scene import Scene  # noqa: E402
from rdsr_model.gvs.solver import SolverOptions, StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.gvs.strain_presets import FULL, LADDER, PAPER, StrainSet  # noqa: E402
from rdsr_model.gvs.strain_selection import (  # noqa: E402
    SENSOR_TOLERANCE, TIP_TOLERANCE, StrainSelector)
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402

DESCRIPTION = load_description(config_path('rdsr_two_module.yaml'))
HANGING = (9.81, 0.0, 0.0)
HORIZONTAL = (0.0, 0.0, -9.81)
S_COMMAND = np.array([150, 160, 180, 310, 310, 340]) / 1000
C_COMMAND = np.array([160, 145, 160, 290, 290, 320]) / 1000
STUDY_BEGIN, STUDY_END = '<!-- study:begin -->', '<!-- study:end -->'   # in doc/performance.md


def strains(name: str = '', tw: int = -1, b: int = 3, e: int = 0, sh: int = -1, n: int = 4,
            z: int = 4) -> StrainSet:
    """Return a strain set: orders of torsion, bending, stretch, shear; intervals; Zanna."""
    return StrainSet.of(name, n, z, torsion=tw, bend_y=b, bend_z=b, stretch=e,
                        shear_y=sh, shear_z=sh)


FULL_ORDERS = dict(tw=FULL.strains['torsion'], b=FULL.strains['bend_y'],
                   e=FULL.strains['stretch'], sh=FULL.strains['shear_y'], n=FULL.intervals)


def full_with(name: str = '', **change: int) -> StrainSet:
    """Return ``FULL`` with some orders (tw, b, e, sh; -1: none) or n, z changed."""
    return strains(name, **{**FULL_ORDERS, **change})


def around(order: int) -> tuple[int, ...]:
    """Return the orders a sweep tries around ``FULL``'s: down to 0, and one above."""
    return tuple(k for k in range(order + 2) if k != order)


@dataclass(frozen=True)
class Setting:
    """A strain set, a solver tolerance and the effects a solve includes."""

    strains: StrainSet = PAPER
    tolerance: float = 1e-10
    gravity: bool = True
    tip_load: bool = True
    rod_stiffness: bool = True
    rod_compliance: bool | None = False     # None: auto decides (springs where they matter)

    def label(self) -> str:
        return (f'{self.strains.label()} z{self.strains.zanna_order} '
                f'tol{self.tolerance:.0e}')

    def model(self) -> RobotModel:
        return RobotModel(self.strains.apply(DESCRIPTION))


@dataclass(frozen=True)
class Case:
    """One command in one scene: gravity (m/s^2) and a tip force (N, base axes) or none."""

    scene: str
    name: str
    lengths: np.ndarray
    gravity: tuple
    force: tuple | None

    def wrench(self) -> np.ndarray | None:
        return None if self.force is None else np.array(list(self.force) + [0.0, 0.0, 0.0])


PAPER_SET = Setting(PAPER)
FULL_SET = Setting(FULL)
REFERENCE = Setting(strains('reference', tw=6, b=8, e=6, sh=6, n=16), tolerance=1e-12)
# A second rich model: where it and the reference differ by more than AMBIGUOUS, the load path
# ends on different equilibria per discretisation, and the case is listed, not compared.
CHECK = Setting(strains('check', tw=5, b=7, e=5, sh=5, n=12), tolerance=1e-12)
AMBIGUOUS = 1e-3   # m
VARIANTS = (   # the per-scene table's columns: (heading, setting)
    ('paper', PAPER_SET),
    ('full', FULL_SET),
    ('full, no shear', Setting(full_with('no shear', sh=-1))),
    ('full, no torsion', Setting(full_with('no torsion', tw=-1))),
    ('full, stretch order 0', Setting(full_with('stretch 0', e=0))),
)


def gf(grams: float, direction) -> tuple:
    """Return a force of ``grams`` gf along ``direction`` (normalised), in N."""
    d = np.asarray(direction, dtype=float)
    return tuple(float(v) for v in grams * GRAM_FORCE * d / np.linalg.norm(d))


def cases(seed: int, count: int) -> list[Case]:
    """List the study's cases, scene by scene (see the module docstring)."""
    model = PAPER_SET.model()
    rng = np.random.default_rng(seed)
    straight = ('straight', model.rod_paths.lengths(np.zeros(model.dof)))
    bent = [('S', S_COMMAND), ('C', C_COMMAND)]
    bent += [(f'random {i}', arc_rod_lengths(model, random_arcs(model, rng)))
             for i in range(count)]
    every = [straight] + bent
    side = [('200 gf +y', gf(200, (0, 1, 0))), ('300 gf +z', gf(300, (0, 0, 1)))]
    out = [Case('hanging, unloaded', n, q, HANGING, None) for n, q in every]
    out += [Case('hanging, 300 gf axial', n, q, HANGING, gf(300, (1, 0, 0))) for n, q in every]
    out += [Case('hanging, side load, straight', f'straight, {load}', straight[1], HANGING, f)
            for load, f in side + [('300 gf +y', gf(300, (0, 1, 0))),
                                   ('200 gf +z', gf(200, (0, 0, 1)))]]
    out += [Case('hanging, side load, bent', f'{n}, {load}', q, HANGING, f)
            for n, q in bent for load, f in side]
    out += [Case('horizontal, unloaded', n, q, HORIZONTAL, None) for n, q in every]
    out += [Case('horizontal, 300 gf down', n, q, HORIZONTAL, gf(300, (0, 0, -1)))
            for n, q in every]
    out += [Case('hanging, bent, oblique 300 gf', n, q, HANGING,
                 gf(300, rng.normal(size=3))) for n, q in bent]
    return out


def scenes_of(problems: list[Case]) -> list[str]:
    return list(dict.fromkeys(c.scene for c in problems))


def step_of(lengths: np.ndarray, size: float = 1e-3) -> np.ndarray:
    """Return the command stepped by ``size`` on every rod (alternating signs)."""
    return lengths + size * np.sign(np.sin(np.arange(lengths.size) + 1.0))


def scene_of(setting: Setting, case: Case, with_load: bool = True) -> Scene:
    wrench = case.wrench() if setting.tip_load and with_load else None
    return Scene(gravity=case.gravity if setting.gravity else (0.0, 0.0, 0.0),
                 tip_wrench=wrench, rod_stiffness=setting.rod_stiffness,
                 rod_compliance=setting.rod_compliance)


def solve_all(setting: Setting, problems: list[Case], repeats: int = 2,
              check_stability: bool = False) -> dict:
    """Solve every case cold and warm; times in ms, tips, sensor lengths (and stability)."""
    model = setting.model()
    sampler = ShapeSampler(model, 2)
    options = SolverOptions(tolerance=setting.tolerance)
    solvers = {}
    cold, warm, tips, sensors, stable = [], [], [], [], []
    for case in problems:
        scene = scene_of(setting, case)
        key = (tuple(scene.gravity), None if scene.tip_wrench is None
               else tuple(scene.tip_wrench))
        if key not in solvers:
            solvers[key] = StaticsSolver(StaticsProblem(model, scene), options)
        solver = solvers[key]
        result = solver.solve(case.lengths)     # first solve: caches and compiled kernels
        best_cold, best_warm = np.inf, np.inf
        for _ in range(repeats if result.converged else 0):
            t0 = time.perf_counter()
            result = solver.solve(case.lengths)
            best_cold = min(best_cold, time.perf_counter() - t0)
            t0 = time.perf_counter()
            stepped = solver.solve(step_of(case.lengths), result)
            best_warm = min(best_warm, time.perf_counter() - t0)
            if not stepped.converged:
                best_warm = np.nan
        if check_stability:
            stable.append(result.converged and stability(
                solver.problem, result.x, case.lengths).stable)
        if not result.converged:
            cold.append(np.nan)
            warm.append(np.nan)
            tips.append(np.full(3, np.nan))
            sensors.append(np.full(len(model.sensors), np.nan))
            continue
        cold.append(1e3 * best_cold)
        warm.append(1e3 * best_warm)
        tips.append(sampler.poses(result.q)[1][:3, 3])
        sensors.append(sensor_lengths(model, result.q))
    return {'cold_ms': np.array(cold), 'warm_ms': np.array(warm), 'tips': np.array(tips),
            'sensors': np.array(sensors), 'dof': model.dof,
            'stable': np.array(stable) if check_stability else None}


def tip_errors(data: dict, reference: dict) -> np.ndarray:
    """
    Return the tip error (m) per case; inf where the setting failed.

    NaN where the case is not compared: the reference and ``CHECK`` end on different
    equilibria there (see ``AMBIGUOUS``), so a difference is no discretisation error.
    """
    error = np.linalg.norm(data['tips'] - reference['tips'], axis=1)
    error = np.where(np.isfinite(error), error, np.inf)
    return np.where(reference['compared'], error, np.nan)


def row(setting: Setting, data: dict, reference: dict, group: str) -> dict:
    tip_error = tip_errors(data, reference)
    sensor_error = np.abs(data['sensors'] - reference['sensors']).max(axis=1)
    sensor_error = np.where(reference['compared'], sensor_error, np.nan)
    cold, warm = data['cold_ms'], data['warm_ms']
    return {
        'group': group, 'setting': setting.label(), 'dof': data['dof'],
        'failed': int(np.sum(np.isinf(tip_error))),
        'cold_median_ms': float(np.nanmedian(cold)),
        'cold_p95_ms': float(np.nanpercentile(cold, 95)),
        'warm_median_ms': float(np.nanmedian(warm)),
        'warm_p95_ms': float(np.nanpercentile(warm, 95)),
        'tip_error_max_mm': float(1e3 * np.nanmax(tip_error)),
        'tip_error_median_mm': float(1e3 * np.nanmedian(tip_error)),
        'sensor_error_max_mm': float(1e3 * np.nanmax(sensor_error)),
    }


def per_scene(data: dict, reference: dict, problems: list[Case]) -> dict:
    """Return, per scene, the largest tip error (mm) and the median cold/warm times (ms)."""
    error = tip_errors(data, reference)
    out = {}
    for scene in scenes_of(problems):
        mask = np.array([c.scene == scene for c in problems])
        out[scene] = {'error_mm': float(1e3 * np.nanmax(error[mask])),
                      'cold_ms': float(np.nanmedian(data['cold_ms'][mask])),
                      'warm_ms': float(np.nanmedian(data['warm_ms'][mask]))}
    return out


def sweep() -> list[tuple[str, Setting]]:
    """List the discretisation settings: the paper's family, then six-strain sets."""
    out = [('paper (no shear, no torsion)', PAPER_SET)]
    out += [('paper: bending order', Setting(strains(b=b))) for b in (1, 2, 5)]
    out += [('paper: stretch order', Setting(strains(e=e))) for e in (1, 2, 3)]
    out += [('paper: intervals x Zanna order', Setting(strains(n=n, z=z)))
            for n, z in ((2, 4), (8, 4), (4, 2), (2, 2))]
    out += [('paper: stretch x bending x intervals', Setting(strains(b=b, e=e, n=n)))
            for b, e, n in ((3, 3, 8), (4, 3, 8), (5, 5, 16))]
    out += [(f'full ({FULL.label()})', FULL_SET)]
    out += [('auto ladder', Setting(rung)) for rung in LADDER[1:3]]
    out += [('full: omitted strain', s) for _, s in VARIANTS[2:]]
    o = FULL_ORDERS
    out += [('full: torsion order', Setting(full_with(tw=t))) for t in around(o['tw'])]
    out += [('full: bending order', Setting(full_with(b=b))) for b in around(o['b'])[2:]]
    out += [('full: stretch order', Setting(full_with(e=e))) for e in around(o['e'])[1:]]
    out += [('full: shear order', Setting(full_with(sh=s))) for s in around(o['sh'])]
    out += [('full: intervals x Zanna order', Setting(full_with(n=n, z=z)))
            for n, z in ((4, 4), (12, 4), (8, 2))]
    out += [('full: tolerance', replace(FULL_SET, tolerance=t)) for t in (1e-6, 1e-8, 1e-12)]
    out += [('six strains, cheaper', Setting(strains(tw=t, b=b, e=e, sh=s, n=n)))
            for t, b, e, s, n in ((1, 3, 1, 1, 4), (2, 3, 2, 1, 4), (2, 4, 2, 2, 8),
                                  (3, 4, 3, 2, 6), (2, 4, 3, 2, 4))]
    return out


def effects() -> list[tuple[str, Setting]]:
    """List the effect settings of the default preset (auto): all effects, and without each."""
    return [
        ('all effects (default)', Setting()),
        ('without gravity', Setting(gravity=False)),
        ('without the tip load', Setting(tip_load=False)),
        ('without any load (no kinematics)', Setting(gravity=False, tip_load=False)),
        ('without rod stiffness', Setting(rod_stiffness=False)),
        ('rods as springs where they matter (rod_compliance auto)',
         Setting(rod_compliance=None)),
    ]


def fresh(selector: StrainSelector) -> None:
    """
    Forget the selector's strain decisions (its built models and solvers stay).

    Rods made springs stay springs, as in a node: the times are those of solves with springs.
    """
    selector.forget()


def solve_auto(setting: Setting, problems: list[Case], ladder_check: bool = False,
               repeats: int = 2) -> dict:
    """
    Solve every case with the auto preset: a fresh selector per case.

    Times: the first, deciding solve (cold, from no previous answer), a warm 1 mm step (not
    material: no decision) and a warm 3 mm step (a check of the rung). With
    ``ladder_check``, also every rung's answer, its estimate and its tip.
    """
    options = SolverOptions(tolerance=setting.tolerance)
    out = {key: [] for key in ('rung', 'estimate', 'tips', 'cold_ms', 'decision_ms', 'warm_ms',
                               'warm_decided', 'recheck_ms', 'rechecked', 'rung_after',
                               'rung_estimates', 'rung_tips', 'springs')}
    for case in problems:
        scene = scene_of(setting, case, with_load=False)
        wrench = case.wrench() if setting.tip_load else None
        frame = None if wrench is None else 'base'
        selector = StrainSelector(DESCRIPTION, scene, options, LADDER)
        first = selector.solve(case.lengths, frame, wrench)   # builds models, caches
        best = (np.inf, 0.0, np.inf, np.inf)
        for _ in range(repeats):
            fresh(selector)
            t0 = time.perf_counter()
            first = selector.solve(case.lengths, frame, wrench)
            cold = time.perf_counter() - t0
            t0 = time.perf_counter()
            warm = selector.solve(step_of(case.lengths), frame, wrench, first.result)
            warm_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            again = selector.solve(step_of(case.lengths, 3e-3), frame, wrench, first.result)
            again_s = time.perf_counter() - t0
            best = (min(best[0], cold), first.decision_time_s if cold <= best[0] else best[1],
                    min(best[2], warm_s), min(best[3], again_s))
        rung = selector.rung(first.rung)
        out['rung'].append(first.rung)
        out['springs'].append(bool(first.result.problem.rod_compliance))
        out['estimate'].append(np.nan if first.estimate is None else first.estimate.tip)
        out['tips'].append(rung.tip(first.result.q) if first.result.converged
                           else np.full(3, np.nan))
        out['cold_ms'].append(1e3 * best[0])
        out['decision_ms'].append(1e3 * best[1])
        out['warm_ms'].append(1e3 * best[2])
        out['warm_decided'].append(bool(warm.decided))
        out['recheck_ms'].append(1e3 * best[3])
        out['rechecked'].append('decided' if again.decided else 'checked' if again.checked
                                else 'neither')
        out['rung_after'].append(again.rung)
        if ladder_check:
            estimates, tips = [], []
            for k in range(len(LADDER)):
                result = selector._solve(k, case.lengths, frame, wrench, None)
                if not result.converged:
                    estimates.append(np.nan)
                    tips.append(np.full(3, np.nan))
                    continue
                estimates.append(selector._estimate(k, result, case.lengths, frame, wrench).tip)
                tips.append(selector.rung(k).tip(result.q))
            out['rung_estimates'].append(estimates)
            out['rung_tips'].append(tips)
    return {k: np.array(v) for k, v in out.items()}


RATIO_FLOOR = 1e-6   # m: below this on the poorer rung, a ratio of two roundings is not taken


def ratios(errors: np.ndarray, stable: np.ndarray) -> np.ndarray:
    """
    Return error_k / error_k+1 of consecutive rungs per case (columns: rungs 0/1, 1/2...).

    NaN where the poorer rung's error is below ``RATIO_FLOOR`` or the case is not compared.
    """
    with np.errstate(divide='ignore', invalid='ignore'):
        out = errors[:, :-1] / errors[:, 1:]
    return np.where((errors[:, :-1] >= RATIO_FLOOR) & stable[:, None], out, np.nan)


def auto_tables(auto: dict, reference: dict, full: dict, problems: list[Case]) -> dict:
    """Summarise the auto runs per scene, and the rung-ratio check."""
    error = tip_errors({'tips': auto['tips']}, reference)
    # Rung errors against the top rung (FULL), as estimated and as they are; and against the
    # reference (the top rung's error being FULL's).
    estimated = auto['rung_estimates'][:, :-1]
    actual = np.linalg.norm(auto['rung_tips'][:, :-1] - auto['rung_tips'][:, -1:], axis=2)
    against_reference = np.linalg.norm(auto['rung_tips'] - reference['tips'][:, None], axis=2)
    stable = reference['compared']
    checks = {'estimated, against full': ratios(estimated, stable),
              'actual, against full': ratios(actual, stable),
              'actual, against the reference': ratios(against_reference, stable)}
    names = [s.name for s in LADDER]
    scenes = {}
    for scene in scenes_of(problems):
        mask = np.array([c.scene == scene for c in problems])
        entry = {
            'rungs': dict(Counter(names[k] for k in auto['rung'][mask])),
            'estimate_max_mm': float(1e3 * np.nanmax(auto['estimate'][mask & stable])),
            'error_max_mm': float(1e3 * np.nanmax(error[mask])),
            'full_error_max_mm': float(1e3 * np.nanmax(tip_errors(full, reference)[mask])),
            'cold_ms': float(np.median(auto['cold_ms'][mask])),
            'decision_ms': float(np.median(auto['decision_ms'][mask])),
            'warm_ms': float(np.median(auto['warm_ms'][mask])),
            'warm_decided': int(auto['warm_decided'][mask].sum()),
            'recheck_ms': float(np.median(auto['recheck_ms'][mask])),
            'rechecked': dict(Counter(auto['rechecked'][mask].tolist())),
            'cases': int(mask.sum()),
        }
        for key, value in checks.items():
            entry[f'min_ratio, {key}'] = float(np.nanmin(value[mask]))
        scenes[scene] = entry
    smallest = {}
    for key, value in checks.items():
        i, j = np.unravel_index(np.nanargmin(value), value.shape)
        smallest[key] = {'ratio': float(value[i, j]), 'case': f'{problems[i].scene}: '
                         f'{problems[i].name}', 'rungs': f'{names[j]}/{names[j + 1]}',
                         'errors_mm': [float(1e3 * e) for e in (
                             estimated if key.startswith('estimated') else
                             actual if key.endswith('full') else against_reference)[i]]}
    return {'scenes': scenes, 'smallest_ratio': smallest}


def pareto(rows: list[dict], x: str, y: str) -> list[int]:
    """Return the indices of the rows not dominated in (x, y), both to be minimised."""
    keep = []
    for i, a in enumerate(rows):
        dominated = any(b[x] <= a[x] and b[y] <= a[y] and (b[x] < a[x] or b[y] < a[y])
                        for j, b in enumerate(rows) if j != i)
        if not dominated:
            keep.append(i)
    return sorted(keep, key=lambda i: rows[i][x])


def progress(done: int, total: int, label: str) -> None:
    if sys.stderr.isatty():
        bar = '#' * int(25 * done / total)
        sys.stderr.write(f'\rstudy [{bar:<25}] {done}/{total} {label:<40}')
        if done == total:
            sys.stderr.write('\n')
        sys.stderr.flush()


def plot(rows: list[dict], front: list[int], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    six = [r['group'].startswith(('full', 'auto', 'six')) for r in rows]
    x = [r['warm_median_ms'] for r in rows]
    y = [min(max(r['tip_error_max_mm'], 1e-4), 1e4) for r in rows]
    for flag, colour, name in ((False, '0.6', 'no shear or torsion'),
                               (True, 'C0', 'with shear and torsion')):
        ax.scatter([x[i] for i in range(len(rows)) if six[i] == flag],
                   [y[i] for i in range(len(rows)) if six[i] == flag], s=18, color=colour,
                   label=name)
    ax.plot([x[i] for i in front], [y[i] for i in front], 'o-', color='C3', label='Pareto front')
    for i in front:
        ax.annotate(rows[i]['setting'], (x[i], y[i]), fontsize=6, xytext=(4, 2),
                    textcoords='offset points')
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('warm solve time, median (ms)')
    ax.set_ylabel('largest tip error against the reference (mm)')
    ax.set_title('What accuracy costs in time (two-module robot, all study scenes)')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def markdown(rows, front, scene_rows, auto, effect_rows, problems, meta) -> str:
    scenes = scenes_of(problems)
    count = Counter(c.scene for c in problems)
    full_gap = max(scene_rows['full'][s]['error_mm'] for s in scenes)
    lines = [
        f"Measured on {meta['date']}, one core, {len(problems)} cases in {len(scenes)} scenes "
        f"({meta['random']} random paper configurations). Errors are tip errors against the "
        f"reference `{meta['reference']}`: all six strains, converged; the `full` preset "
        f"(`{FULL.label()}`) is within {full_gap:.2f} mm of it on every compared case. "
        'Cold solves follow '
        'the load path from the unloaded state; warm solves are a 1 mm rod step from the '
        'solution. Gravity 9.81 m/s^2 along +x (hanging) or -z (horizontal); tip loads are dead '
        'loads in base axes.', '',
        '| scene | cases |', '|---|---|']
    for scene in scenes:
        names = '; '.join(c.name + ('*' if not ok else '') + ('' if on else ' (not compared)')
                          for c, ok, on in zip(problems, meta['stable'], meta['compared'])
                          if c.scene == scene)
        lines.append(f'| {scene} | {count[scene]}: {names} |')
    gaps = np.array(meta['check_gap_mm'])[meta['compared']]
    lines += ['', f"The reference is converged: a second rich model (`{CHECK.strains.label()}`) "
              f'is within {gaps.max():.3f} mm of it on every compared case. *: the reference\'s '
              "equilibrium is unstable (the reduced stiffness's smallest eigenvalue is negative), "
              'yet the same across discretisations.']
    if not all(meta['compared']):
        worst = max(meta['check_gap_mm'])
        lines += ['Not compared (only timed): cases where the two rich models end on different '
                  f'equilibria (up to {worst:.1f} mm apart), unstable ones, so that the answer '
                  'there depends on the discretisation by more than any discretisation error.']
    headings = [h for h, _ in VARIANTS] + ['auto']
    lines += ['', 'Per scene: the largest tip error (mm) and the median cold / warm solve time '
              "(ms) of the paper's strains, `full`, `full` without shear, without torsion, "
              'with stretch order 0, and the `auto` preset (its first solve decides the rung; '
              'warm: a 1 mm step, no new decision):', '',
              '| scene | ' + ' | '.join(headings) + ' |', '|---' * (len(headings) + 1) + '|']
    for scene in scenes:
        cells = [f"{scene_rows[h][scene]['error_mm']:.2f} mm, "
                 f"{scene_rows[h][scene]['cold_ms']:.1f} / {scene_rows[h][scene]['warm_ms']:.2f}"
                 for h, _ in VARIANTS]
        a = auto['scenes'][scene]
        cells.append(f"{a['error_max_mm']:.2f} mm, {a['cold_ms']:.1f} / {a['warm_ms']:.2f}")
        lines.append(f'| {scene} | ' + ' | '.join(cells) + ' |')
    lines += ['', 'What omitting a strain from `full` costs: the scene\'s largest tip error minus '
              '`full`\'s largest (mm), and which omission costs most:', '',
              '| scene | no shear | no torsion | stretch order 0 | costs most |',
              '|---|---|---|---|---|']
    for scene in scenes:
        base = scene_rows['full'][scene]['error_mm']
        costs = {h: scene_rows[h][scene]['error_mm'] - base for h, _ in VARIANTS[2:]}
        worst = max(costs, key=costs.get)
        lines.append(f'| {scene} | ' + ' | '.join(f'{v:+.2f}' for v in costs.values())
                     + f' | {worst.replace("full, ", "")} |')
    lines += ['', f'The `auto` preset (ladder {", ".join(s.name for s in LADDER)}; tolerances '
              f'{TIP_TOLERANCE * 1e3:.1f} mm on the estimated tip error and '
              f'{SENSOR_TOLERANCE * 1e3:.1f} mm on the sensor lengths against `full`), a '
              'fresh selector per case: the rungs it chose, its largest estimate and its '
              'largest actual error (against the reference, mm), the median time of its first '
              'solve (of which decisions), of a warm 1 mm step, and of a warm 3 mm step (the '
              'rods moved: it checks its rung, and decides again only if the check fails). '
              'Its estimates are against `full`, so its '
              "actual error includes `full`'s own:", '',
              '| scene | rungs chosen | estimate max | error max | first solve (decisions) | '
              'warm 1 mm | warm 3 mm (a check) |', '|---|---|---|---|---|---|---|']
    for scene in scenes:
        a = auto['scenes'][scene]
        rungs = ', '.join(f'{k} {v}' for k, v in a['rungs'].items())
        lines.append(
            f"| {scene} | {rungs} | {a['estimate_max_mm']:.3f} | {a['error_max_mm']:.3f} | "
            f"{a['cold_ms']:.1f} ({a['decision_ms']:.1f}) ms | {a['warm_ms']:.2f} ms"
            f"{'' if not a['warm_decided'] else ' (decided ' + str(a['warm_decided']) + ')'} | "
            f"{a['recheck_ms']:.2f} ms ("
            + ', '.join(f'{n} {kind}' for kind, n in sorted(a['rechecked'].items())) + ') |')
    lines += ['', 'Consecutive rungs of the ladder: the smallest ratio of their tip errors '
              '(rung k over rung k+1) per scene:', '',
              '| scene | estimated, against full | actual, against full | '
              'actual, against the reference |', '|---|---|---|---|']
    for scene in scenes:
        a = auto['scenes'][scene]
        lines.append(f'| {scene} | ' + ' | '.join(
            f"{a[f'min_ratio, {key}']:.1f}" for key in auto['smallest_ratio']) + ' |')
    small = auto['smallest_ratio']
    lines += [''] + [
        f"Smallest ratio, {key}: {v['ratio']:.2f} ({v['case']}, rungs {v['rungs']}; rung "
        f"errors {', '.join(f'{e:.3g}' for e in v['errors_mm'])} mm)." for key, v in small.items()]
    lines += ['', 'The discretisation sweep: largest and median times over all cases, largest '
              'errors over all cases (tip against the reference; sensor lengths, mm):', '',
              '| group | setting | DOF | cold median / p95 (ms) | warm median / p95 (ms) | '
              'tip error max (mm) | sensor error max (mm) | Pareto |',
              '|---|---|---|---|---|---|---|---|']
    for i, r in enumerate(rows):
        failed = f" ({r['failed']} failed)" if r['failed'] else ''
        lines.append(
            f"| {r['group']} | {r['setting']} | {r['dof']} | {r['cold_median_ms']:.2f} / "
            f"{r['cold_p95_ms']:.2f} | {r['warm_median_ms']:.2f} / {r['warm_p95_ms']:.2f} | "
            f"{r['tip_error_max_mm']:.2e}{failed} | {r['sensor_error_max_mm']:.2e} | "
            f"{'yes' if i in front else ''} |")
    lines += ['', 'What each effect costs on the default preset (`auto`), over all cases: median '
              'time of the first (deciding) solve and of a warm 1 mm step, the rungs chosen, '
              'the cases solved with the rods as springs, and the largest tip change against '
              'the first row:',
              '', '| scene | first solve median (ms) | warm median (ms) | rungs chosen | '
              'springs | tip change max (mm) |', '|---|---|---|---|---|---|']
    for r in effect_rows:
        rungs = ', '.join(f'{k} {v}' for k, v in r['rungs'].items())
        lines.append(f"| {r['group']} | {r['cold_median_ms']:.2f} | {r['warm_median_ms']:.2f} "
                     f"| {rungs} | {r['springs']} of {len(problems)} | "
                     f"{r['tip_change_max_mm']:.3g} |")
    best = min((rows[i] for i in front if rows[i]['tip_error_max_mm'] < 0.5),
               key=lambda r: r['warm_median_ms'], default=None)
    paper = next(r for r in rows if r['setting'] == PAPER_SET.label())
    lines += ['', f"The paper's strains (`{paper['setting']}`) reach "
              f"{paper['tip_error_max_mm']:.1f} mm at {paper['warm_median_ms']:.2f} ms warm."]
    if best is not None:
        lines += [f"The cheapest setting on the front within 0.5 mm on every case: "
                  f"`{best['setting']}` ({best['warm_median_ms']:.2f} ms warm, "
                  f"{best['tip_error_max_mm']:.3f} mm)."]
    return '\n'.join(lines) + '\n'


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', required=True, help='directory for results.json, study.md, PNG')
    parser.add_argument('--random', type=int, default=5,
                        help='random paper configurations')
    parser.add_argument('--seed', type=int, default=7)
    parser.add_argument('--update-docs', action='store_true',
                        help='rewrite the study section of doc/performance.md and its figure')
    args = parser.parse_args()
    started = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    problems = cases(args.seed, args.random)
    plan = [('reference', REFERENCE), ('check', CHECK)] + sweep()
    total = len(plan) + len(effects())
    results, data, reference = [], {}, None
    for k, (group, setting) in enumerate(plan, start=1):
        progress(k - 1, total, setting.label())
        data[setting] = solve_all(setting, problems, check_stability=group == 'reference')
        if group == 'reference':
            reference = data[setting]
            continue
        if group == 'check':
            gap = np.linalg.norm(data[setting]['tips'] - reference['tips'], axis=1)
            reference['check_gap'] = gap
            reference['compared'] = np.isfinite(gap) & (gap <= AMBIGUOUS)
            del data[setting]
            continue
        results.append(row(setting, data[setting], reference, group))
    scene_rows = {h: per_scene(data[s], reference, problems) for h, s in VARIANTS}
    effect_rows, auto, default_tips = [], None, None
    for k, (group, setting) in enumerate(effects(), start=len(plan)):
        progress(k, total, group)
        runs = solve_auto(setting, problems, ladder_check=auto is None)
        if auto is None:
            auto = auto_tables(runs, reference, data[FULL_SET], problems)
            auto['runs'] = {key: value.tolist() for key, value in runs.items()}
        if default_tips is None:
            default_tips = runs['tips']
        effect_rows.append({
            'group': group, 'cold_median_ms': float(np.median(runs['cold_ms'])),
            'warm_median_ms': float(np.median(runs['warm_ms'])),
            'rungs': dict(Counter(LADDER[i].name for i in runs['rung'])),
            'springs': int(np.sum(runs['springs'])),
            'tip_change_max_mm': float(1e3 * np.nanmax(np.linalg.norm(
                runs['tips'] - default_tips, axis=1)))})
    progress(total, total, 'done')
    front = pareto(results, 'warm_median_ms', 'tip_error_max_mm')
    meta = {'date': time.strftime('%Y-%m-%d'), 'cases': len(problems), 'random': args.random,
            'reference': REFERENCE.label(), 'run_time_s': time.perf_counter() - started,
            'stable': [bool(s) for s in reference['stable']],
            'compared': [bool(s) for s in reference['compared']],
            'check_gap_mm': [float(1e3 * g) for g in reference['check_gap']]}
    (out / 'results.json').write_text(json.dumps(
        {'meta': meta, 'cases': [{'scene': c.scene, 'name': c.name, 'lengths': c.lengths.tolist(),
                                  'gravity': c.gravity, 'force': c.force} for c in problems],
         'settings': results, 'scenes': scene_rows, 'auto': auto, 'effects': effect_rows,
         'pareto': [results[i]['setting'] for i in front]}, indent=2))
    plot(results, front, out / 'pareto.png')
    text = markdown(results, front, scene_rows, auto, effect_rows, problems, meta)
    (out / 'study.md').write_text(text)
    print(text)
    print(f"run time {meta['run_time_s']:.0f} s", file=sys.stderr)
    if args.update_docs:
        doc = Path(__file__).resolve().parent.parent / 'doc'
        plot(results, front, doc / 'images' / 'study_pareto.png')
        page = doc / 'performance.md'
        body = page.read_text()
        start, end = body.index(STUDY_BEGIN) + len(STUDY_BEGIN), body.index(STUDY_END)
        section = '\n\n![error against time](images/study_pareto.png)\n\n' + text + '\n'
        page.write_text(body[:start] + section + body[end:])


if __name__ == '__main__':
    main()
