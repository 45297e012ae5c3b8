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
Tip-load estimation accuracy on simulated sessions the estimator was not built from.

Truth: the two-module robot hanging (gravity +x), ``FULL`` strains, the silicone modulus of
both modules scaled by (1 + mismatch), mismatch 0, +10 % and -10 %. Each configuration is a
random paper configuration (``random_arcs``) and one session: its first case has no tip load,
the next ``--loads`` have a tip force of magnitude uniform in 0-300 gf in a uniformly random
direction (no moment). Each case is solved cold.

Measured sensor lengths, per sensor i (rest length l0_i, true length l_i):

    m_i = l0_i + (1 + g_i) (l_i - l0_i) + c_i + sigma n_i

with a calibration error drawn once per session: gain error g_i ~ N(0, 1 %) on the elongation
and offset c_i ~ N(0, 0.05 mm); white noise n_i ~ N(0, 1) per case at sigma = 0, 0.05, 0.1,
0.2 mm. Measured rod forces: the truth's plus N(0, 0.05 N). The same draws serve every row
(only sigma and the truth's modulus change), so rows differ by what they name alone.

Estimator: the bundled description (its modulus the prior of each module's, estimated with the
load: the default ``modulus_std``), ``FULL`` strains (``paper`` and medium, ``LADDER[2]``, for
comparison), ``EstimatorOptions(sensor_noise=max(sigma, 0.05 mm))``,
the tip force (fx, fy, fz) only, with and without the measured rod forces (rod-force noise
0.05 N), in the base frame. Within a session the cases are estimated in order, each warm from
the last estimate (``previous=``), as a node would; a new session starts with ``None``.
The calibration error is not in the estimator's noise model. A last table compares how a node
may start: warm (as above), cold every case, warm with a cold retry when the fit fails or its
sensor residual RMS exceeds 3 sensor_noise, and warm after a tare once per session on the
straight, unloaded robot (the mean of 16 readings, with the session's calibration error).

Errors are split along the truth's backbone direction at the tip (axial, the tip pose's x
axis) and across it (transverse: the RMS per transverse component, over all converged loaded
cases, and again without the gross ones, error norm > 1 N). Targets: transverse RMSE per
component <= 0.15 N (5 % of 0-3 N); zero-load mean error norm <= 0.05 N; the axial error is
reported as it is. Also: gross errors, implausible fits (residual > 3 sensor_noise), weakly
observable cases, the coverage of the reported 95 % ellipsoid, estimate times and failures.

Usage: ``taskset -c 0 python benchmarks/estimation_accuracy.py [--cases N] [--loads K]
[--seed S]``: N cases per row (default 100, about 8 min on one core) in N // (K + 1)
sessions; markdown on stdout, progress on stderr when it is a terminal.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402

import numpy as np  # noqa: E402
from scipy.stats import chi2  # noqa: E402

from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs  # noqa: E402
from rdsr_model.gvs.description import load_description  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.gvs.sampling import sensor_lengths, ShapeSampler  # noqa: E402
from rdsr_model.gvs.scene import Scene  # noqa: E402
from rdsr_model.gvs.solver import StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.gvs.strain_presets import FULL, LADDER, PAPER  # noqa: E402
from rdsr_model.inverse.tip_load import (  # noqa: E402
    EstimatorOptions, TipLoadEstimator)
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402

HANGING = (9.81, 0.0, 0.0)
MODULES = ('module_1', 'module_2')
STRAIGHT = np.array([0.160, 0.160, 0.160, 0.330, 0.330, 0.330])
MAX_LOAD = 300.0 * GRAM_FORCE           # N
NOISES = (0.0, 0.05e-3, 0.1e-3, 0.2e-3)  # m
MISMATCHES = (-0.10, 0.0, 0.10)
NOISE_FLOOR = 0.05e-3                   # m, the smallest sensor_noise the estimator is given
OFFSET_STD = 0.05e-3                    # m, calibration offset per sensor
GAIN_STD = 0.01                         # calibration gain error on the elongation
ROD_FORCE_NOISE = 0.05                  # N
TRANSVERSE_TARGET = 0.15                # N, 5 % of 0-3 N
ZERO_TARGET = 0.05                      # N
RESIDUAL_LIMIT = 3.0                    # a fit's residual RMS above this x sensor_noise
GROSS = 1.0                             # N, an error norm counted as gross
TARE_READINGS = 16                      # averaged for a tare
CHI2_95 = chi2.ppf(0.95, 3)
STRAINS = {'paper': PAPER, 'medium': LADDER[2], 'full': FULL}


@dataclass(frozen=True)
class Run:
    """One estimator setting against one truth: what a table row names."""

    mismatch: float = 0.0
    noise: float = 0.1e-3
    strains: str = 'full'
    rods: bool = False
    tare: bool = False
    start: str = 'warm'     # warm: from the last estimate; cold: None; retry: warm, then cold


def rows() -> dict[str, list[Run]]:
    """Return the tables' rows, by table."""
    both = (False, True)
    return {
        'noise': [Run(noise=n, rods=r) for n in NOISES for r in both],
        'mismatch': [Run(mismatch=m, rods=r) for m in MISMATCHES for r in both],
        'strains': [Run(strains=s, rods=r) for s in STRAINS for r in both],
        'node': [run for r in both for run in (
            Run(rods=r), Run(rods=r, start='cold'), Run(rods=r, start='retry'),
            Run(rods=r, tare=True))],
    }


def description(mismatch: float = 0.0):
    """Return the bundled two-module description, the silicone modulus scaled by 1 + mismatch."""
    path = config_path('rdsr_two_module.yaml')
    nominal = load_description(path)
    if mismatch == 0.0:
        return nominal
    overrides = [f'robot.links.{link.name}.body.youngs_modulus='
                 f'{link.body.youngs_modulus * (1.0 + mismatch)!r}'
                 for link in nominal.links if link.name in MODULES]
    return load_description(path, overrides)


@dataclass
class Truth:
    """A truth model: its solver, the tip sampler and the straight, unloaded sensor lengths."""

    model: RobotModel
    problem: StaticsProblem
    solver: StaticsSolver
    sampler: ShapeSampler
    straight: np.ndarray

    @classmethod
    def make(cls, mismatch: float) -> 'Truth':
        """Make the FULL-strain truth with the modulus scaled by 1 + mismatch."""
        model = RobotModel(FULL.apply(description(mismatch)))
        problem = StaticsProblem(model, Scene(gravity=HANGING, rod_compliance=True),
                                 tip_load=True)     # its rods stretch, as real ones do
        solver = StaticsSolver(problem)
        result = solver.solve(STRAIGHT).require()
        return cls(model, problem, solver, ShapeSampler(model, 2),
                   sensor_lengths(model, result.q))

    def solve(self, lengths: np.ndarray, force: np.ndarray):
        """Return the sensor lengths, rod forces and tip axis under a tip force, solved cold."""
        wrench = np.zeros(6)
        wrench[:3] = force
        self.problem.set_tip_wrench(wrench)
        result = self.solver.solve(lengths).require()
        axis = self.sampler.poses(result.q)[1][:3, 0]
        return sensor_lengths(self.model, result.q), result.rod_forces, axis / np.linalg.norm(axis)


def random_force(rng: np.random.Generator) -> np.ndarray:
    """Return a force of magnitude uniform in 0-300 gf in a uniformly random direction."""
    direction = rng.standard_normal(3)
    return rng.uniform(0.0, MAX_LOAD) * direction / np.linalg.norm(direction)


class Calibration:
    """A session's calibration error: a gain error on the elongation and an offset per sensor."""

    def __init__(self, rest: np.ndarray, rng: np.random.Generator):
        self.rest = rest
        self.gain = GAIN_STD * rng.standard_normal(rest.size)
        self.offset = OFFSET_STD * rng.standard_normal(rest.size)

    def measure(self, lengths: np.ndarray, noise: float, unit_noise: np.ndarray) -> np.ndarray:
        """Return what the sensors read for true lengths (m), with white noise of std noise."""
        return (self.rest + (1.0 + self.gain) * (lengths - self.rest) + self.offset
                + noise * unit_noise)


@dataclass
class Outcome:
    """One estimate against its truth."""

    loaded: bool
    error: np.ndarray       # estimated minus true force (N), base frame; nan: failed
    axis: np.ndarray        # the truth's tip x axis
    inside: bool            # the error in the 95 % ellipsoid of the reported covariance
    weak: bool
    converged: bool
    implausible: bool       # the fit's sensor residual RMS above 3 sensor_noise
    time_s: float


def estimators(run_list: list[Run]) -> dict:
    """Return one estimator per (strains, sensor noise option) the runs use."""
    made = {}
    for run in run_list:
        key = (run.strains, max(run.noise, NOISE_FLOOR))
        if key not in made:
            model = RobotModel(STRAINS[run.strains].apply(description()))
            made[key] = TipLoadEstimator(model, HANGING, options=EstimatorOptions(
                sensor_noise=key[1], rod_force_noise=ROD_FORCE_NOISE))
    return made


def session(rng: np.random.Generator, truths: dict, made: dict, run_list: list[Run],
            loads: int, results: dict) -> None:
    """Simulate one session: a configuration, no load then random loads; estimate every run."""
    some = truths[0.0]
    lengths = arc_rod_lengths(some.model, random_arcs(some.model, rng))
    forces = [np.zeros(3)] + [random_force(rng) for _ in range(loads)]
    calibration = Calibration(some.model.sensor_rest_lengths, rng)
    n = calibration.rest.size
    unit_noise = rng.standard_normal((len(forces), n))
    unit_rod_noise = rng.standard_normal((len(forces), STRAIGHT.size))
    tare_noise = rng.standard_normal(n) / np.sqrt(TARE_READINGS)    # their mean's
    cases = {m: [truth.solve(lengths, f) for f in forces] for m, truth in truths.items()}
    for run in run_list:
        sigma = max(run.noise, NOISE_FLOOR)
        estimator = made[(run.strains, sigma)]
        offsets = None
        if run.tare:
            straight = calibration.measure(truths[run.mismatch].straight, run.noise, tare_noise)
            offsets = estimator.tare(STRAIGHT, straight)
        previous = None
        for k, (force, (sensors, rod_forces, axis)) in enumerate(zip(forces,
                                                                     cases[run.mismatch])):
            measured = calibration.measure(sensors, run.noise, unit_noise[k])
            rods = rod_forces + ROD_FORCE_NOISE * unit_rod_noise[k] if run.rods else None
            estimate = estimator.estimate(lengths, measured, rod_forces=rods, offsets=offsets,
                                          previous=None if run.start == 'cold' else previous)
            spent = estimate.solve_time_s
            if run.start == 'retry' and previous is not None and (
                    not estimate.converged or implausible(estimate, sigma)):
                estimate = estimator.estimate(lengths, measured, rod_forces=rods,
                                              offsets=offsets)
                spent += estimate.solve_time_s
            error = estimate.wrench[:3] - force
            inside = False
            if estimate.converged:
                inside = bool(error @ np.linalg.solve(estimate.covariance[:3, :3], error)
                              <= CHI2_95)
                previous = estimate
            results.setdefault(run, []).append(Outcome(
                k > 0, error, axis, inside, bool(estimate.observability.weak),
                estimate.converged, implausible(estimate, sigma), spent))


def implausible(estimate, sensor_noise: float) -> bool:
    """Return whether a converged fit leaves a sensor residual RMS above 3 sensor_noise."""
    return estimate.converged and estimate.sensor_residual_rms > RESIDUAL_LIMIT * sensor_noise


def summary(outcomes: list[Outcome]) -> dict:
    """Return the statistics of a run's outcomes: RMSEs, zero-load errors, coverage, time."""
    good = [o for o in outcomes if o.converged]
    loaded = [o for o in good if o.loaded]
    axial = np.array([o.error @ o.axis for o in loaded])
    across = np.array([np.linalg.norm(o.error - (o.error @ o.axis) * o.axis) for o in loaded])
    fine = np.array([np.linalg.norm(o.error) <= GROSS for o in loaded], dtype=bool)
    zero_norm = np.array([np.linalg.norm(o.error) for o in good if not o.loaded])
    times = 1e3 * np.array([o.time_s for o in outcomes])
    return {
        'cases': len(outcomes), 'failed': len(outcomes) - len(good),
        'loaded': len(loaded), 'zero': zero_norm.size,
        'axial': float(np.sqrt(np.mean(axial**2))),
        'axial_bias': float(np.mean(axial)),
        'transverse': float(np.sqrt(np.mean(across**2) / 2.0)),
        'transverse_fine': float(np.sqrt(np.mean(across[fine]**2) / 2.0)),
        'zero_mean': float(np.mean(zero_norm)), 'zero_max': float(np.max(zero_norm)),
        'gross': int(np.sum([np.linalg.norm(o.error) > GROSS for o in good])),
        'implausible': int(np.sum([o.implausible for o in good])),
        'weak': float(np.mean([o.weak for o in good])),
        'coverage': float(np.mean([o.inside for o in good])),
        'time_median': float(np.median(times)), 'time_max': float(np.max(times)),
    }


def verdict(value: float, target: float) -> str:
    """Return 'met' or '**not met**' for a value against an upper target."""
    return 'met' if value <= target else '**not met**'


HEADER = ('| {label} | data | axial RMSE (N) | axial bias (N) | transverse RMSE / axis (N) '
          '| same, w/o gross (N) | transverse <= 0.15 N | zero-load mean / max (N) '
          '| zero-load <= 0.05 N | gross (> 1 N) | residual > 3 sigma | weak '
          '| 95 % coverage | time median / max (ms) | failed |')


def table(title: str, label: str, results: dict, run_list: list[Run], name) -> str:
    """Return a markdown table of the runs, one row each, named by ``name(run)``."""
    lines = [f'**{title}**', '', HEADER.format(label=label), '|' + '---|' * HEADER.count(' |')]
    for run in run_list:
        s = summary(results[run])
        lines.append(
            f'| {name(run)} | {"sensors + rod forces" if run.rods else "sensors"} '
            f'| {s["axial"]:.3f} | {s["axial_bias"]:+.3f} | {s["transverse"]:.3f} '
            f'| {s["transverse_fine"]:.3f} | {verdict(s["transverse"], TRANSVERSE_TARGET)} '
            f'| {s["zero_mean"]:.3f} / {s["zero_max"]:.3f} '
            f'| {verdict(s["zero_mean"], ZERO_TARGET)} | {s["gross"]} | {s["implausible"]} '
            f'| {100 * s["weak"]:.0f} % | {100 * s["coverage"]:.0f} % '
            f'| {s["time_median"]:.0f} / {s["time_max"]:.0f} | {s["failed"]} |')
    return '\n'.join(lines)


def progress(done: int, total: int, started: float) -> None:
    """Write a progress line on stderr when it is a terminal."""
    if sys.stderr.isatty():
        sys.stderr.write(f'\rsession {done}/{total}  {time.perf_counter() - started:.0f} s')
        if done == total:
            sys.stderr.write('\n')
        sys.stderr.flush()


def node_label(run: Run) -> str:
    """Return the name of a node variant (table 4)."""
    if run.tare:
        return 'warm, tared on the straight robot'
    return {'warm': 'warm (tables 1-3)', 'cold': 'cold every case',
            'retry': 'warm, cold again if residual > 3 sigma'}[run.start]


def main(argv=None) -> None:
    """Simulate the sessions, estimate every row's run and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--cases', type=int, default=100,
                        help='cases per row: sessions of one unloaded case and --loads loaded')
    parser.add_argument('--loads', type=int, default=4, help='loaded cases per session')
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args(argv)
    args.sessions = max(1, args.cases // (args.loads + 1))
    started = time.perf_counter()
    tables = rows()
    run_list = list(dict.fromkeys(run for group in tables.values() for run in group))
    truths = {m: Truth.make(m) for m in MISMATCHES}
    made = estimators(run_list)
    rng = np.random.default_rng(args.seed)
    results: dict = {}
    for i in range(args.sessions):
        session(rng, truths, made, run_list, args.loads, results)
        progress(i + 1, args.sessions, started)
    print('# Tip-load estimation accuracy\n')
    print(f'{args.sessions} sessions (random paper configurations, hanging), each one '
          f'unloaded case then {args.loads} loaded (0-300 gf, random direction): '
          f'{args.sessions * args.loads} loaded and '
          f'{args.sessions} unloaded cases per row; seed {args.seed}. Truth: FULL strains; '
          f'calibration error per session: offset N(0, {OFFSET_STD * 1e3:g} mm) and gain '
          f'N(0, {100 * GAIN_STD:g} %) on the elongation, per sensor; rod-force noise '
          f'{ROD_FORCE_NOISE} N. Estimator: the moduli fitted about the nominal one, force only, '
          'sensor_noise = '
          f'max(noise, {NOISE_FLOOR * 1e3:g} mm), warm within a session unless said. '
          f'Transverse RMSE / axis: RMS over the loaded cases of one component across the '
          f'backbone at the tip (the norm\'s RMSE is sqrt(2) times it); w/o gross: without the '
          f'loaded cases whose error norm exceeds {GROSS:g} N. Targets: transverse RMSE / axis '
          f'<= {TRANSVERSE_TARGET} N over all converged loaded cases, zero-load mean error '
          f'norm <= {ZERO_TARGET} N. Gross: converged cases (all) with an error norm above '
          f'{GROSS:g} N; residual > 3 sigma: converged fits whose sensor residual RMS exceeds '
          f'{RESIDUAL_LIMIT:g} x sensor_noise; weak: share with a weakly observable direction; '
          f'coverage: share of errors inside the reported 95 % ellipsoid (chi-square, 3 dof); '
          f'failed: not converged, left out of the statistics.\n')
    print(table('1. Noise level (nominal modulus, FULL estimator)', 'noise (mm)', results,
                tables['noise'], lambda r: f'{r.noise * 1e3:g}'))
    print()
    print(table('2. Modulus mismatch (truth E = (1 + mismatch) x nominal; 0.1 mm noise)',
                'mismatch', results, tables['mismatch'], lambda r: f'{100 * r.mismatch:+.0f} %'))
    print()
    print(table('3. Estimator strains (nominal modulus, 0.1 mm noise)', 'strains', results,
                tables['strains'], lambda r: r.strains))
    print()
    print(table('4. How a node starts (nominal modulus, FULL, 0.1 mm noise)', 'start',
                results, tables['node'], node_label))
    print()
    print(f'run time {time.perf_counter() - started:.0f} s')


if __name__ == '__main__':
    main()
