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
The strain selector's solve on the model node's walk, today's against a git revision's, same run.

The two-module robot hanging under gravity (+x), with a tip load of 200 gf along gravity or
across it (+z), over warm 1 mm steps (``bench_callback.commands``: each rod moves 1 mm a
step, a slow bend and back). Per scene and preset (``auto``, and the fixed ``paper`` and
``medium``): the solve's median, mean, mean over median and p99, the steps that decided the
strains again and those that checked their rung (today's only), and the decisions' median
and largest time. A second walk changes the tip load by x1.2 and back every 20 steps: the
decisions a load change makes, and what they cost. The revision's package is imported beside
today's (``before.package``), and the two solve the same steps in turn. Not a test: it prints
markdown tables.

Run on one core: ``taskset -c 0 python benchmarks/bench_decisions.py``.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import importlib  # noqa: E402
import time  # noqa: E402
from types import SimpleNamespace  # noqa: E402

import numpy as np  # noqa: E402

import before  # noqa: E402
from bench_callback import commands  # noqa: E402
from rdsr_model.gvs.description import load_description  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.gvs.strain_presets import PAPER  # noqa: E402
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402

BEFORE = '24d49b2'          # the commit before auto's checks
HANGING = (9.81, 0.0, 0.0)
LOADS = {'200 gf along gravity': (200 * GRAM_FORCE, 0.0, 0.0),
         '200 gf across gravity (+z)': (0.0, 0.0, 200 * GRAM_FORCE)}
PRESETS = ('auto', 'paper', 'medium')
LOAD_PERIOD = 20            # steps between tip-load changes on the second walk
LOAD_CHANGE = 1.2


def selectors(name: str) -> SimpleNamespace:
    """Return what a run needs of one package: a selector per preset."""
    gvs = SimpleNamespace(**{part: importlib.import_module(f'{name}.gvs.{part}') for part in (
        'description', 'scene', 'solver', 'strain_presets', 'strain_selection')})
    description = gvs.description.load_description(config_path('rdsr_two_module.yaml'))
    rungs = {rung.name: rung for rung in gvs.strain_presets.LADDER}

    def make(preset: str):
        ladder = gvs.strain_presets.LADDER if preset == 'auto' else (rungs[preset],)
        return gvs.strain_selection.StrainSelector(
            description, gvs.scene.Scene(gravity=HANGING), gvs.solver.SolverOptions(), ladder)

    return SimpleNamespace(make=make)


def walk(packages: dict, preset: str, rods: np.ndarray, wrenches: np.ndarray,
         warm_up: int) -> dict:
    """Solve the walk with each package in turn, step by step; return the timed solves."""
    runs = {name: dict(selector=pkg.make(preset), last=None, times=[], decided=[], checked=[],
                       decision=[], failed=0) for name, pkg in packages.items()}
    for step, (lengths, wrench) in enumerate(zip(rods, wrenches)):
        for run in runs.values():
            t0 = time.perf_counter()
            chosen = run['selector'].solve(lengths, 'base', wrench, run['last'])
            elapsed = time.perf_counter() - t0
            if not chosen.result.converged:
                run['failed'] += 1
                continue
            run['last'] = chosen.result
            if step < warm_up:
                continue
            run['times'].append(elapsed)
            run['decided'].append(chosen.decided)
            run['checked'].append(getattr(chosen, 'checked', False))
            if chosen.decided:
                run['decision'].append(chosen.decision_time_s)
    return runs


def table(title: str, rows: list) -> None:
    """Print one walk's table."""
    print(f'\n### {title}\n')
    print('| scene | preset | code | median | mean | mean / median | p99 | decided | checked '
          '| decision median / max | failed |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    for scene, preset, name, run in rows:
        t = 1e3 * np.array(run['times'])
        d = 1e3 * np.array(run['decision'])
        decisions = f'{np.median(d):.2f} / {d.max():.2f} ms' if d.size else '-'
        print(f'| {scene} | {preset} | {name} | {np.median(t):.3f} ms | {t.mean():.3f} ms | '
              f'{t.mean() / np.median(t):.2f} | {np.percentile(t, 99):.2f} ms | '
              f'{sum(run["decided"])} of {t.size} | {sum(run["checked"])} | {decisions} | '
              f'{run["failed"]} |')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--steps', type=int, default=400, help='timed steps per walk')
    parser.add_argument('--seed', type=int, default=3)
    parser.add_argument('--before', default=BEFORE,
                        help="git revision to compare with ('': none)")
    args = parser.parse_args()
    packages = {'now': selectors('rdsr_model')}
    if args.before:
        if before.package(args.before) is None:
            print(f'(git revision {args.before} not readable: today\'s code only)')
        else:
            packages = {'before': selectors(before.NAME), **packages}
    warm_up = 20
    rows = {'fixed': [], 'changing': []}
    model = RobotModel(PAPER.apply(load_description(config_path('rdsr_two_module.yaml'))))
    for scene, force in LOADS.items():
        rods = commands(model, warm_up + args.steps, np.random.default_rng(args.seed))
        fixed = np.tile(np.r_[force, 0.0, 0.0, 0.0], (len(rods), 1))
        scale = np.where((np.arange(len(rods)) // LOAD_PERIOD) % 2, LOAD_CHANGE, 1.0)
        for preset in PRESETS:
            for kind, wrenches in (('fixed', fixed), ('changing', fixed * scale[:, None])):
                runs = walk(packages, preset, rods, wrenches, warm_up)
                rows[kind] += [(scene, preset, name, run) for name, run in runs.items()]
    table(f'Warm 1 mm steps under a fixed tip load ({args.steps} timed steps, one core)',
          rows['fixed'])
    table(f'The same steps, the tip load x{LOAD_CHANGE:g} and back every {LOAD_PERIOD} steps',
          rows['changing'])


if __name__ == '__main__':
    main()
