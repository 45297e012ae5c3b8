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
Warm streaming benchmark of the tip-load estimate (prints a markdown table; not a test).

Two-module robot hanging under gravity. The rod command and the tip force move slowly: each
step every rod changes by up to 1 mm and every force component by up to 0.02 N (uniform random
walks). The truth is solved with FULL strains; the measured sensor lengths are its lengths
plus 0.1 mm of Gaussian noise. Estimators of (fx, fy, fz) on the paper, medium (LADDER[2]) and
full strains each warm-start from their own last estimate; the first estimate (cold) is not
timed. ``now`` is today's estimator at its defaults (each module's modulus estimated with the
load), ``now, moduli exact`` the same with ``modulus_std`` 0.

Before / now: the package as it was at ``--before`` (a git revision, default the commit before
the estimator learned the modulus) is extracted from git and imported beside today's as
``rdsr_model_before``, with its own description, model, solver and kernels (compiled on first
use: the first run takes a minute longer); every estimator runs on the same data, step by step
in turn, so the ratio is of medians of this run. Without git (or with ``--before ''``) only
today's run.

Run on one core: ``taskset -c 0 python benchmarks/bench_estimation.py``.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import importlib  # noqa: E402
from types import SimpleNamespace  # noqa: E402

import numpy as np  # noqa: E402

from rdsr_model.gvs.description import load_description  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.gvs.sampling import sensor_lengths  # noqa: E402
from rdsr_model.gvs.scene import Scene  # noqa: E402
from rdsr_model.gvs.solver import StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.gvs.strain_presets import FULL  # noqa: E402
from rdsr_model.inverse.tip_load import EstimatorOptions, TipLoadEstimator  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402

import before  # noqa: E402

BEFORE = 'b149580'          # the commit before the estimator learned the modulus
HANGING = (9.81, 0.0, 0.0)
START = np.array([0.150, 0.160, 0.180, 0.310, 0.310, 0.340])
START_FORCE = np.array([0.3, 0.5, -0.4])
ROD_STEP = 1e-3             # m per rod per step, at most
FORCE_STEP = 0.02           # N per component per step, at most
NOISE = 1e-4                # m, sensor noise
STRAINS = ('paper', 'medium', 'full')


def package(name: str, estimator, **options) -> SimpleNamespace:
    """Return what a run needs of one package: its loader, model, presets and estimator."""
    root = importlib.import_module(name)
    presets = importlib.import_module(f'{name}.gvs.strain_presets')
    rungs = {rung.name: rung for rung in presets.LADDER}

    def make(strains: str):
        model = root.RobotModel(rungs[strains].apply(root.load_description(
            config_path('rdsr_two_module.yaml'))))
        return estimator(model, HANGING, **options)

    return SimpleNamespace(make=make)


def load_before(revision: str) -> SimpleNamespace | None:
    """
    Return the estimator package of ``revision`` (``before.package``), or None without git.

    Revisions before the move of the estimator to ``inverse/`` (37aac5c) had it in
    ``gvs/tip_load_estimation``.
    """
    if before.package(revision) is None:
        return None
    for where in ('inverse.tip_load', 'gvs.tip_load_estimation'):
        try:
            module = importlib.import_module(f'{before.NAME}.{where}')
        except ImportError:
            continue
        return package(before.NAME, module.TipLoadEstimator)
    return None


def streams(steps: int, seed: int):
    """Return the rod commands (steps, 6) and the tip forces (steps, 3), slowly moving."""
    rng = np.random.default_rng(seed)
    walk = np.cumsum(rng.uniform(-ROD_STEP, ROD_STEP, size=(steps, START.size)), axis=0)
    rods = START + 0.02 * np.tanh(walk / 0.02)
    forces = START_FORCE + np.cumsum(
        rng.uniform(-FORCE_STEP, FORCE_STEP, size=(steps, 3)), axis=0)
    return rods, forces


def measurements(description, rods, forces, seed: int) -> np.ndarray:
    """Solve the truth (FULL strains) warm along the streams; return noisy sensor lengths."""
    model = RobotModel(FULL.apply(description))
    problem = StaticsProblem(model, Scene(gravity=HANGING), tip_load=True)
    solver = StaticsSolver(problem)
    rng = np.random.default_rng(seed + 1)
    out, last = [], None
    for lengths, force in zip(rods, forces):
        problem.set_tip_wrench(np.concatenate([force, np.zeros(3)]))
        last = solver.solve(lengths, last).require()
        out.append(sensor_lengths(model, last.q))
    clean = np.array(out)
    return clean + NOISE * rng.standard_normal(clean.shape)


def run(packages: dict, rods, forces, measured) -> dict:
    """Estimate along the streams with each package on each strain set, in turn at each step."""
    rows = {}
    for strains in STRAINS:
        estimators = {name: pkg.make(strains) for name, pkg in packages.items()}
        previous = {name: None for name in packages}
        record = {name: dict(times=[], iterations=[], errors=[], wrench=[], std=[], failed=0)
                  for name in packages}
        for step, (lengths, force, data) in enumerate(zip(rods, forces, measured)):
            for name, estimator in estimators.items():
                estimate = estimator.estimate(lengths, data, previous=previous[name])
                if not estimate.converged:
                    record[name]['failed'] += 1
                    previous[name] = None
                    continue
                previous[name] = estimate
                if step == 0:
                    continue                    # cold: not timed
                record[name]['times'].append(estimate.solve_time_s)
                record[name]['iterations'].append(estimate.iterations)
                record[name]['errors'].append(estimate.wrench[:3] - force)
                record[name]['wrench'].append(estimate.wrench[:3])
                record[name]['std'].append(np.sqrt(np.diag(estimate.covariance)[:3]))
        rows[strains] = (estimators['now'].model.dof, record)
    return rows


def report(rows: dict, steps: int) -> None:
    """Print the table: per strain set and implementation, times, iterations, RMSE."""
    print(f'\n### Tip-load estimate, warm, streaming ({steps - 1} timed steps, one core)\n')
    print('Truth: FULL strains; 1 mm per rod and 0.02 N per force component per step; 0.1 mm '
          'sensor noise; (fx, fy, fz) estimated, each warm from its last estimate.\n')
    print('| strains | DOF | code | median | p95 | ratio (median, before / now) | '
          'iterations (mean / max) | RMSE fx / fy / fz (N) | failed | now - before (max, '
          'in std) |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for strains, (dof, record) in rows.items():
        medians = {name: 1e3 * float(np.median(r['times'])) for name, r in record.items()}
        for name, r in record.items():
            t = 1e3 * np.array(r['times'])
            rmse = np.sqrt(np.mean(np.array(r['errors'])**2, axis=0))
            ratio = apart = ''
            if name != 'before' and 'before' in medians:
                ratio = f'{medians["before"] / medians[name]:.2f}x'
                if len(r['wrench']) == len(record['before']['wrench']):
                    apart = np.abs(np.array(r['wrench']) - record['before']['wrench'])
                    apart = f'{np.max(apart / np.array(r["std"])):.4f}'
            print(f'| {strains} | {dof} | {name} | {np.median(t):.2f} ms | '
                  f'{np.percentile(t, 95):.2f} ms | {ratio} | '
                  f'{np.mean(r["iterations"]):.2f} / {max(r["iterations"])} | '
                  f'{rmse[0]:.3f} / {rmse[1]:.3f} / {rmse[2]:.3f} | {r["failed"]} | {apart} |')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--steps', type=int, default=161, help='stream length (first untimed)')
    parser.add_argument('--seed', type=int, default=7)
    parser.add_argument('--before', default=BEFORE,
                        help="git revision to compare with ('': none)")
    args = parser.parse_args()
    description = load_description(config_path('rdsr_two_module.yaml'))
    rods, forces = streams(args.steps, args.seed)
    measured = measurements(description, rods, forces, args.seed)
    packages = {'now': package('rdsr_model', TipLoadEstimator),
                'now, moduli exact': package('rdsr_model', TipLoadEstimator,
                                             options=EstimatorOptions(modulus_std=0.0))}
    before = load_before(args.before) if args.before else None
    if before is not None:
        packages = {'before': before, **packages}
    elif args.before:
        print(f'(git revision {args.before} not readable: no before / now ratio)')
    report(run(packages, rods, forces, measured), args.steps)


if __name__ == '__main__':
    main()
