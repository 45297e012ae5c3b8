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
Path-length calls, numpy against compiled, for 1, 2, 4 and 8 modules (prints tables).

The robots of bench_modules (the bundled module repeated, rods ending at every module's
tip), on the paper strains and on the ``full`` preset. Per robot and path set (rods,
sensors): the time per call of ``lengths``, ``lengths_and_jacobian`` and ``force_hessian``
at a random q and random forces, each the best of 7 repeats, numpy
(``kinematics.compiled_kernels(False)``) and compiled alternating in this run, and their
ratio.
On the paper strains A has one row (v along x): l is affine in q and the compiled Hessian
returns its zeros at once; the numpy code still sums its terms.

Then the warm solve of bench_modules (paper strains, compiled loads) with the path kernels
off (numpy paths) and on, alternating in this run: the median over its steps, and the ratio.

Run on one core: ``taskset -c 0 python benchmarks/bench_paths.py``.
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')

import argparse  # noqa: E402
import timeit  # noqa: E402

import numpy as np  # noqa: E402

import bench_modules  # noqa: E402
from bench_modules import description, MODULES  # noqa: E402
from rdsr_model.gvs import actuation, kinematics  # noqa: E402
from rdsr_model.gvs.model import RobotModel  # noqa: E402
from rdsr_model.gvs.strain_presets import ladder_of  # noqa: E402

METHODS = ('lengths', 'lengths_and_jacobian', 'force_hessian')


def measure(paths, rng: np.random.Generator, number: int, repeats: int = 7) -> dict:
    """
    Return {(method, compiled): best seconds per call} for one path set.

    Numpy and compiled alternate, repeat by repeat, so that both see the same machine.
    """
    q = rng.normal(size=paths.dof) * 0.3
    forces = rng.normal(size=len(paths.names))
    times = {}
    for _ in range(repeats):
        for compiled in (False, True):
            with kinematics.compiled_kernels(compiled):
                calls = {'lengths': lambda: paths.lengths(q),
                         'lengths_and_jacobian': lambda: paths.lengths_and_jacobian(q)}
                for method, call in calls.items():
                    seconds = timeit.timeit(call, number=number) / number
                    times[method, compiled] = min(seconds, times.get((method, compiled), np.inf))
                cache = paths.lengths_and_jacobian(q)[2]        # the latest: no refill
                seconds = timeit.timeit(lambda: paths.force_hessian(forces, cache),
                                        number=number) / number
                times['force_hessian', compiled] = min(
                    seconds, times.get(('force_hessian', compiled), np.inf))
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--strains', nargs='+', default=['paper', 'full'])
    parser.add_argument('--number', type=int, default=2000, help='calls per repeat')
    parser.add_argument('--steps', type=int, default=100, help='warm solves per robot')
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args()
    if not kinematics.compiled_available():
        raise SystemExit('bench_paths: numba is not installed (pip install .[fast])')
    rng = np.random.default_rng(args.seed)
    for strains in args.strains:
        print(f'\n{strains} strains: time per call, numpy / compiled (ratio)\n')
        print('| modules | DOF | set | points | ' + ' | '.join(METHODS) + ' |')
        print('|---|---|---|---|' + '---|' * len(METHODS))
        for modules in MODULES:
            model = RobotModel(ladder_of(strains)[0].apply(description(modules)))
            for name, paths in (('rods', model.rod_paths), ('sensors', model.sensor_paths)):
                times = measure(paths, rng, max(1, args.number // modules))
                cells = [f'{1e6 * times[m, False]:.1f} / {1e6 * times[m, True]:.2f} us '
                         f'({times[m, False] / times[m, True]:.1f}x)' for m in METHODS]
                print(f'| {modules} | {model.dof} | {name} | {paths.weights.size} | '
                      + ' | '.join(cells) + ' |')
    print('\nwarm solve (bench_modules), paths numpy / compiled (ratio), loads compiled\n')
    print('| modules | DOF | warm solve |')
    print('|---|---|---|')
    kernels = actuation._KERNELS
    for modules in MODULES:
        warm = {}
        for compiled in (False, True, False, True):     # alternating: drifts even out
            actuation._KERNELS = kernels if compiled else None      # the paths alone
            row = bench_modules.measure(modules, args.steps, rng)
            warm[compiled], dof = min(row['warm'], warm.get(compiled, np.inf)), row['dof']
        actuation._KERNELS = kernels
        print(f'| {modules} | {dof} | {1e3 * warm[False]:.3f} / {1e3 * warm[True]:.3f} ms '
              f'({warm[False] / warm[True]:.2f}x) |')


if __name__ == '__main__':
    main()
