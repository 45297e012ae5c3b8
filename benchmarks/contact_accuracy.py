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
Contact sensing accuracy when the model is wrong: the place and force of one point contact.

Truth: the bundled two-module robot hanging (gravity +x), ``FULL`` strains, the body modulus
of both modules scaled by (1 + error), error -20, 0, +20 %. Each case is one random paper
configuration and one point force at an arc length uniform in [20 mm, the tip] (a rigid
connector included), of magnitude uniform in 0-300 gf in a uniformly random direction, solved
cold. Measured: the truth's sensor lengths plus N(0, 0.1 mm) each and its rod forces plus
N(0, 0.05 N). The same draws serve every row.

Estimator: ``ContactEstimator`` (``inverse/contact.py``) on the estimator node's defaults with
gravity (``medium`` strains, the moduli estimated with ``modulus_std`` 0.2, force unknowns, the
noise and the prior), candidates every 10 mm, cold for each case, with and without the rod
forces. Columns: place observable: the share of cases whose place the estimate reports
observable (std within 5 mm, one clear minimum); over those, the place error |s - s_true|
(median, 90th percentile, max) and the share within 10 mm; force observable: the share of
those whose force it reports observable too (spread within 5 % of its size); over those, the
force error |f - f_true| / |f_true| (median) and the share within 10 %; over all cases the
place error median; time: the median per case.
Targets (the issue's): place within 10 mm, force within 10 %, where observable.

Usage: ``taskset -c 1 python benchmarks/contact_accuracy.py [--cases N] [--seed S]``: N cases
per row (default 60, about 4 min on one core); markdown on stdout, progress on stderr.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from sensing_accuracy import description, HANGING, MAX_LOAD, random_force  # noqa: E402

from rdsr_model.cores.estimator_core import _estimator  # noqa: E402
from rdsr_model.cores.parameters import ESTIMATOR_PARAMETERS, with_defaults  # noqa: E402
from rdsr_model.gvs.configurations import arc_rod_lengths, random_arcs  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.gvs.sampling import sensor_lengths  # noqa: E402
from rdsr_model.gvs.scene import PointWrench, Scene  # noqa: E402
from rdsr_model.gvs.solver import StaticsSolver  # noqa: E402
from rdsr_model.gvs.statics import StaticsProblem  # noqa: E402
from rdsr_model.gvs.strain_presets import FULL  # noqa: E402
from rdsr_model.inverse.contact import ContactEstimator  # noqa: E402

ERRORS = (-0.20, 0.0, 0.20)
SENSOR_NOISE, ROD_FORCE_NOISE = 0.1e-3, 0.05
PLACE_TARGET, FORCE_TARGET = 0.010, 0.10
NEAREST = 0.020             # m: contacts from here to the tip


def pressed(model: RobotModel, lengths: np.ndarray, place: float, force: np.ndarray):
    """Return the truth's sensor lengths and rod forces under a point force at ``place``."""
    link, x = model.locate(place)
    problem = StaticsProblem(model, Scene(gravity=HANGING, rod_compliance=True, point_wrenches=(
        PointWrench(model.links[link].name, x, np.r_[force, 0.0, 0.0, 0.0]),)))
    result = StaticsSolver(problem).solve(lengths)
    if not result.converged:
        return None
    return sensor_lengths(model, result.q), result.rod_forces[problem.active_index]


def main(argv=None) -> None:
    """Draw the cases, estimate every row and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--cases', type=int, default=60, help='cases per row')
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args(argv)
    started = time.perf_counter()
    params = with_defaults(ESTIMATOR_PARAMETERS, {'gravity_enabled': True})
    node = _estimator(params)
    estimator = ContactEstimator(node.model, node.problem.scene.gravity, node.solver.options,
                                 node.options)
    truths = {e: RobotModel(FULL.apply(description(e))) for e in ERRORS}
    rng = np.random.default_rng(args.seed)
    cases = []
    reference = truths[0.0]
    while len(cases) < args.cases:
        lengths = arc_rod_lengths(reference, random_arcs(reference, rng))
        place = rng.uniform(NEAREST, reference.total_length)
        force = random_force(rng)
        noise = (rng.standard_normal(len(reference.sensors)), rng.standard_normal(6))
        data = {e: pressed(m, lengths, place, force) for e, m in truths.items()}
        if all(d is not None for d in data.values()):
            cases.append((lengths, place, force, noise, data))
    rows = []
    for error in ERRORS:
        for rods in (False, True):
            outcomes = []
            for k, (lengths, place, force, (sn, rn), data) in enumerate(cases):
                sensors, forces = data[error]
                estimate = estimator.estimate(
                    lengths, sensors + SENSOR_NOISE * sn,
                    forces + ROD_FORCE_NOISE * rn if rods else None)
                outcomes.append((estimate, place, force))
            rows.append((error, rods, outcomes))
            sys.stderr.write(f'{100 * error:+.0f} %, rods {rods}: '
                             f'{time.perf_counter() - started:.0f} s\n')
    print('# Contact sensing accuracy when the model is wrong\n')
    print(f'{len(cases)} cases per row (random paper configurations, hanging, one point force '
          f'0-{MAX_LOAD:.2f} N in a random direction at an arc length uniform in '
          f'{1e3 * NEAREST:.0f} mm-{1e3 * reference.total_length:.0f} mm); seed {args.seed}. '
          'Truth: FULL strains, body modulus (1 + error) x nominal; sensor noise 0.1 mm, '
          'rod-force noise 0.05 N. Estimator: the node\'s defaults with gravity, candidates '
          f'every {1e3 * estimator.spacing:.0f} mm, observable: place std <= '
          f'{1e3 * estimator.place_std:.0f} mm and one clear minimum.\n')
    print('| modulus error | data | place observable | place error median / p90 / max (mm) | '
          'place within 10 mm | force observable | force error median | force within 10 % | '
          'place error, all cases, median (mm) | failed | time median (s) |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    for error, rods, outcomes in rows:
        good = [(e, p, f) for e, p, f in outcomes if e.converged]
        seen = [(e, p, f) for e, p, f in good if e.observable]
        place = 1e3 * np.array([abs(e.arc_length - p) for e, p, _ in seen])
        strong = [(e, f) for e, _, f in seen if e.force_observable]
        force = np.array([np.linalg.norm(e.force - f) / np.linalg.norm(f) for e, f in strong])
        every = 1e3 * np.array([abs(e.arc_length - p) for e, p, _ in good])
        times = [e.solve_time_s for e, _, _ in outcomes]
        cells = ['n/a / n/a / n/a', 'n/a', 'n/a', 'n/a']
        if seen:
            within = np.mean(place <= 1e3 * PLACE_TARGET)
            cells[:2] = (f'{np.median(place):.1f} / {np.percentile(place, 90):.1f} / '
                         f'{place.max():.1f}', f'{100 * within:.0f} %')
        if strong:
            cells[2:] = (f'{100 * np.median(force):.1f} %',
                         f'{100 * np.mean(force <= FORCE_TARGET):.0f} %')
        print(f'| {100 * error:+.0f} % | {"sensors + rod forces" if rods else "sensors"} '
              f'| {100 * len(seen) / len(outcomes):.0f} % | {cells[0]} | {cells[1]} '
              f'| {100 * len(strong) / max(1, len(seen)):.0f} % | {cells[2]} | {cells[3]} '
              f'| {np.median(every):.1f} '
              f'| {len(outcomes) - len(good)} | {np.median(times):.2f} |')
    print(f'\nrun time {time.perf_counter() - started:.0f} s')


if __name__ == '__main__':
    main()
