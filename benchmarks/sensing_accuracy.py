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
Sensed-state accuracy when the model is wrong: the estimator node's tip and force, measured.

Truth: the bundled two-module robot (``config/rdsr_two_module.yaml``) hanging (gravity +x,
9.81 m/s^2), ``FULL`` strains, the body modulus of both modules scaled by (1 + error), error
-20, -10, 0, +10, +20 %. Each session is one random paper configuration (``random_arcs``,
``arc_rod_lengths``) and ``--loads`` cases, each a tip force of magnitude uniform in 0-300 gf
in a uniformly random direction (no moment), solved cold. Measured: the truth's sensor lengths
plus N(0, 0.1 mm) each, and its rod forces plus N(0, 0.05 N) each. The same draws serve every
row: rows differ only by the truth's modulus and whether the rod forces are given.

Estimator: as the estimator node builds it at its default parameters with ``gravity_enabled:
True`` (``estimator_core._estimator``: the description's modulus as the prior of each module's,
estimated with the load (``modulus_std``), its default strain preset, force unknowns, sensor
noise 0.1 mm, rod-force noise 0.05 N, the default prior, solver tolerance and solve time
budget), with and without the measured rod forces; ``--modulus-std 0`` takes the description's
modulus as exact, as the estimator did before it estimated it. Within a session each case is
estimated warm from the last plausible estimate, as the node does; a session starts cold.

Two tables: over every converged estimate (what the node publishes), and over the plausible
ones only (``plausible`` True: those it publishes without a WARN and warm-starts from).
Columns: sensed tip: the distance (mm) from the tip of the estimate's shape (the node's
``tip_pose/estimated``) to the truth's tip, median and max; tip > 1 mm: cases beyond the
target; force RMSE x / y / z: estimated minus true force per base axis (N), x the hanging
direction (axial for the straight robot), y and z across it; bias x: the mean x error; axial /
transverse RMSE: the error split along the truth's backbone direction at the tip and across it
(RMS per transverse component: the norm's RMSE is sqrt(2) times it); force coverage:
the share of cases whose force error lies in the reported 95 % ellipsoid (chi-square, 3 dof,
the estimate's covariance); tip coverage: the same for the tip position error and the 3 x 3
position block of ``tip_covariance``; failed: not converged (left out of both tables), in
brackets those whose statics solve gave up at the node's time budget;
implausible: converged with ``plausible`` False; time: the median estimate time (ms, all
cases); targets missed: of the sensed tip within 1 mm in every case, transverse RMSE
<= 0.05 N, with rod forces axial RMSE <= 0.1 N (both split at the tip), coverage 90-99 %.
Then the worst sensed tip of each row, plausible and implausible, with its case.

Usage: ``taskset -c 1 python benchmarks/sensing_accuracy.py [--cases N] [--loads K]
[--seed S] [--strains PRESET] [--modulus-std X] [--estimate-time-budget S]``: N cases per row
(default 800, about 5 min on one core) in N // K sessions (default K = 5); ``--strains``,
``--modulus-std`` and ``--estimate-time-budget`` replace the node's defaults, for comparison;
markdown on stdout, progress on stderr.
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

from rdsr_model.cores.estimator_core import _estimator  # noqa: E402
from rdsr_model.cores.parameters import ESTIMATOR_PARAMETERS, with_defaults  # noqa: E402
from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs  # noqa: E402
from rdsr_model.gvs.description import load_description  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.gvs.sampling import sensor_lengths, ShapeSampler  # noqa: E402
from rdsr_model.gvs.scene import Scene  # noqa: E402
from rdsr_model.gvs.solver import OUT_OF_TIME, StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.gvs.strain_presets import FULL  # noqa: E402
from rdsr_model.maths.units import GRAM_FORCE  # noqa: E402
from rdsr_model.resources import config_path  # noqa: E402

HANGING = (9.81, 0.0, 0.0)
MODULES = ('module_1', 'module_2')
ERRORS = (-0.20, -0.10, 0.0, 0.10, 0.20)   # of the truth's body modulus
MAX_LOAD = 300.0 * GRAM_FORCE               # N
SENSOR_NOISE = 0.1e-3                       # m
ROD_FORCE_NOISE = 0.05                      # N
NODE_PARAMETERS = {'gravity_enabled': True}     # the rest: the estimator node's defaults
TIP_TARGET = 1.0                            # mm, every case
TRANSVERSE_TARGET = 0.05                    # N
AXIAL_TARGET = 0.1                          # N, with rod forces
COVERAGE_TARGET = (0.90, 0.99)
CHI2_95 = chi2.ppf(0.95, 3)


def description(error: float):
    """Return the bundled description, the modules' body modulus scaled by 1 + error."""
    path = config_path('rdsr_two_module.yaml')
    nominal = load_description(path)
    overrides = [f'robot.links.{link.name}.body.youngs_modulus='
                 f'{link.body.youngs_modulus * (1.0 + error)!r}'
                 for link in nominal.links if link.name in MODULES]
    return load_description(path, overrides) if error else nominal


class Truth:
    """The FULL-strain truth (rods as springs) at one modulus error: sensors, rod forces, tip."""

    def __init__(self, error: float):
        self.model = RobotModel(FULL.apply(description(error)))
        self.problem = StaticsProblem(self.model, Scene(gravity=HANGING, rod_compliance=True),
                                      tip_load=True)     # its rods stretch, as real ones do
        self.solver = StaticsSolver(self.problem)
        self.sampler = ShapeSampler(self.model, 2)

    def solve(self, lengths: np.ndarray, force: np.ndarray):
        """Return the sensor lengths, rod forces and tip pose under a tip force (cold)."""
        self.problem.set_tip_wrench(np.r_[force, 0.0, 0.0, 0.0])
        result = self.solver.solve(lengths).require()
        return (sensor_lengths(self.model, result.q), result.rod_forces,
                self.sampler.poses(result.q)[1])


def random_force(rng: np.random.Generator) -> np.ndarray:
    """Return a force of magnitude uniform in 0-300 gf in a uniformly random direction."""
    direction = rng.standard_normal(3)
    return rng.uniform(0.0, MAX_LOAD) * direction / np.linalg.norm(direction)


@dataclass
class Outcome:
    """One estimate against its truth; errors are nan when it failed."""

    converged: bool
    plausible: bool
    force_error: np.ndarray     # N, base axes
    axis: np.ndarray            # the truth's backbone direction at the tip
    tip_error: np.ndarray       # m, base axes
    force_inside: bool
    tip_inside: bool
    time_s: float
    misfit: float
    reason: str


def inside(error: np.ndarray, covariance: np.ndarray) -> bool:
    """Return whether an error lies in the 95 % ellipsoid of a 3 x 3 covariance."""
    try:
        return bool(error @ np.linalg.solve(covariance, error) <= CHI2_95)
    except np.linalg.LinAlgError:
        return False


class Row:
    """One row: a truth modulus error, rod forces on or off, and its own node estimator."""

    def __init__(self, error: float, rods: bool, params: dict):
        self.error, self.rods = error, rods
        self.estimator = _estimator(params)
        self.sampler = ShapeSampler(self.estimator.model, 2)
        self.outcomes: list[Outcome] = []
        self.worst = {True: (-1.0, ''), False: (-1.0, '')}    # by plausible: mm, the case

    def session(self, index: int, lengths: np.ndarray, cases: list, noises: list) -> None:
        """Estimate one session's cases in order, warm from the last plausible estimate."""
        previous = None
        for k, ((force, (sensors, rod_forces, tip)), (sensor_noise, rod_noise)) in enumerate(
                zip(cases, noises)):
            rods = rod_forces + ROD_FORCE_NOISE * rod_noise if self.rods else None
            estimate = self.estimator.estimate(lengths, sensors + SENSOR_NOISE * sensor_noise,
                                               rod_forces=rods, previous=previous)
            if not estimate.converged:
                nan = np.full(3, np.nan)
                self.outcomes.append(Outcome(False, False, nan, tip[:3, 0], nan, False, False,
                                             estimate.solve_time_s, np.nan, estimate.reason))
                continue
            if estimate.plausible:
                previous = estimate
            force_error = estimate.wrench[:3] - force
            tip_error = self.sampler.poses(estimate.result.q)[1][:3, 3] - tip[:3, 3]
            self.outcomes.append(Outcome(
                True, estimate.plausible, force_error, tip[:3, 0], tip_error,
                inside(force_error, estimate.covariance[:3, :3]),
                inside(tip_error, estimate.tip_covariance[:3, :3]),
                estimate.solve_time_s, estimate.misfit, estimate.reason))
            distance = 1e3 * np.linalg.norm(tip_error)
            if distance > self.worst[estimate.plausible][0]:
                self.worst[estimate.plausible] = (distance, (
                    f'session {index} case {k}, |f| = {np.linalg.norm(force):.2f} N, '
                    f'force error {np.array2string(force_error, precision=3)} N, '
                    f'misfit {estimate.misfit:.2f}'))

    def summary(self, plausible: bool = False) -> dict:
        """Return the row's statistics over its converged (or only its plausible) cases."""
        good = [o for o in self.outcomes if o.converged and (o.plausible or not plausible)]
        tip = 1e3 * np.array([np.linalg.norm(o.tip_error) for o in good])
        force = np.array([o.force_error for o in good])
        axial = np.array([o.force_error @ o.axis for o in good])
        across = np.array([o.force_error - (o.force_error @ o.axis) * o.axis for o in good])
        return {
            'axial': float(np.sqrt(np.mean(axial**2))),
            'transverse': float(np.sqrt(np.mean(np.sum(across**2, axis=1)) / 2.0)),
            'tip_median': float(np.median(tip)), 'tip_max': float(np.max(tip)),
            'tip_over': int(np.sum(tip > TIP_TARGET)),
            'rmse': np.sqrt(np.mean(force**2, axis=0)), 'bias': np.mean(force, axis=0),
            'force_coverage': float(np.mean([o.force_inside for o in good])),
            'tip_coverage': float(np.mean([o.tip_inside for o in good])),
            'cases': len(self.outcomes), 'used': len(good),
            'failed': sum(not o.converged for o in self.outcomes),
            'out_of_time': sum(OUT_OF_TIME in o.reason for o in self.outcomes),
            'implausible': sum(o.converged and not o.plausible for o in self.outcomes),
            'time': float(np.median(1e3 * np.array([o.time_s for o in self.outcomes]))),
        }


def missed(row: Row, s: dict) -> str:
    """Return the targets a row misses, or 'none'."""
    out = []
    if s['tip_over']:
        out.append('tip')
    if s['transverse'] > TRANSVERSE_TARGET:
        out.append('transverse')
    if row.rods and s['axial'] > AXIAL_TARGET:
        out.append('axial')
    low, high = COVERAGE_TARGET
    for name in ('force', 'tip'):
        if not low <= s[f'{name}_coverage'] <= high:
            out.append(f'{name} coverage')
    return ', '.join(out) or 'none'


def table(rows: list[Row], plausible: bool) -> str:
    """Return a markdown table, one line per row, over all converged or the plausible cases."""
    counts = ('| cases |' if plausible else
              '| failed (at the time budget) | implausible | time median (ms) |')
    header = ('| modulus error | data | sensed tip median / max (mm) | tip > 1 mm '
              '| force RMSE x / y / z (N) | bias x (N) | axial / transverse RMSE (N) '
              '| force 95 % coverage '
              f'| tip 95 % coverage {counts} targets missed |')
    lines = [header, '|' + '---|' * header.count(' |')]
    for row in rows:
        s = row.summary(plausible)
        x, y, z = s['rmse']
        counts = (f'| {s["used"]} |' if plausible else
                  f'| {s["failed"]} ({s["out_of_time"]}) | {s["implausible"]} '
                  f'| {s["time"]:.1f} |')
        lines.append(
            f'| {100 * row.error:+.0f} % | {"sensors + rod forces" if row.rods else "sensors"} '
            f'| {s["tip_median"]:.2f} / {s["tip_max"]:.1f} | {s["tip_over"]} '
            f'| {x:.3f} / {y:.3f} / {z:.3f} | {s["bias"][0]:+.3f} '
            f'| {s["axial"]:.3f} / {s["transverse"]:.3f} '
            f'| {100 * s["force_coverage"]:.0f} % | {100 * s["tip_coverage"]:.0f} % '
            f'{counts} {missed(row, s)} |')
    return '\n'.join(lines)


def main(argv=None) -> None:
    """Simulate the sessions, estimate every row and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--cases', type=int, default=800, help='cases per row')
    parser.add_argument('--loads', type=int, default=5, help='cases per session')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--strains', choices=('paper', 'shear', 'medium', 'full'),
                        help="the estimator's strain preset instead of the node's default")
    parser.add_argument('--modulus-std', type=float,
                        help="the estimator's modulus prior instead of the node's default")
    parser.add_argument('--estimate-time-budget', type=float,
                        help="the estimator's time budget (s) instead of the node's default")
    args = parser.parse_args(argv)
    sessions = max(1, args.cases // args.loads)
    started = time.perf_counter()
    truths = {e: Truth(e) for e in ERRORS}
    params = with_defaults(ESTIMATOR_PARAMETERS, {
        **NODE_PARAMETERS, **({'strains': args.strains} if args.strains else {}),
        **({} if args.modulus_std is None else {'modulus_std': args.modulus_std}),
        **({} if args.estimate_time_budget is None else {
            'estimate_time_budget': args.estimate_time_budget})})
    rows = [Row(e, rods, params) for e in ERRORS for rods in (False, True)]
    n = len(truths[0.0].model.sensors)
    rng = np.random.default_rng(args.seed)
    for i in range(sessions):
        lengths = arc_rod_lengths(truths[0.0].model, random_arcs(truths[0.0].model, rng))
        forces = [random_force(rng) for _ in range(args.loads)]
        noises = [(rng.standard_normal(n), rng.standard_normal(lengths.size))
                  for _ in forces]
        for e, truth in truths.items():
            cases = [(f, truth.solve(lengths, f)) for f in forces]
            for row in rows:
                if row.error == e:
                    row.session(i, lengths, cases, noises)
        if (i + 1) % 10 == 0 or i + 1 == sessions:
            sys.stderr.write(f'session {i + 1}/{sessions}  '
                             f'{time.perf_counter() - started:.0f} s\n')
            sys.stderr.flush()
    print('# Sensed-state accuracy when the model is wrong\n')
    print(f'{sessions} sessions of {args.loads} cases (random paper configurations, hanging, '
          f'tip force 0-300 gf in a random direction): {sessions * args.loads} cases per row; '
          f'seed {args.seed}. Truth: FULL strains, body modulus (1 + error) x nominal; sensor '
          f'noise {SENSOR_NOISE * 1e3:g} mm, rod-force noise {ROD_FORCE_NOISE} N. Estimator: '
          f'the node\'s defaults with gravity ({params["strains"]} strains, sensor_noise '
          f'{params["sensor_noise"] * 1e3:g} mm, rod_force_noise {params["rod_force_noise"]} N, '
          f'solve_time_budget {params["solve_time_budget"]} s), modulus_std '
          f'{params["modulus_std"]:g} about the nominal modulus, warm from the '
          f'last plausible estimate within a session. Force x is the hanging direction (axial '
          f'for the straight robot), y and z across it; axial / transverse: split along and '
          f'across the truth\'s backbone at the tip (transverse: RMS per component). '
          f'Coverage: share of the cases inside the reported 95 % ellipsoid (chi-square, '
          f'3 dof). Targets: sensed tip <= {TIP_TARGET:g} mm in every case, transverse RMSE '
          f'<= {TRANSVERSE_TARGET} N, with rod forces axial RMSE <= {AXIAL_TARGET} N, '
          f'coverage {100 * COVERAGE_TARGET[0]:.0f}-{100 * COVERAGE_TARGET[1]:.0f} %.\n')
    print(f'**All converged estimates** (what the node publishes), of '
          f'{rows[0].summary()["cases"]} per row:\n')
    print(table(rows, plausible=False))
    print('\n**Plausible estimates only** (those the node publishes without a WARN):\n')
    print(table(rows, plausible=True))
    print('\nWorst sensed tip per row, plausible / implausible estimates (session and case '
          'from 0):\n')
    for row in rows:
        worst = [f'{mm:.2f} mm ({case})' if case else 'none' for mm, case in (
            row.worst[True], row.worst[False])]
        print(f'- {100 * row.error:+.0f} %, {"rod forces" if row.rods else "sensors"}: '
              f'{worst[0]}; {worst[1]}')
    print(f'\nrun time {time.perf_counter() - started:.0f} s')


if __name__ == '__main__':
    main()
