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

"""``inverse``: rod lengths that put the tip at a target position (and orientation)."""

from __future__ import annotations

import time

import numpy as np

from ..gvs.checks import ValidityCheck
from ..gvs.description import load_description
from ..gvs.scene import ROD_COMPLIANCE
from ..gvs.model import RobotModel
from ..gvs.solver import SolverOptions
from ..gvs.strain_presets import PRESETS, ladder_of
from ..resources import config_path
from .options import (description_options, floats, in_range, model_spec, print_json,
                      rod_compliance_option)

# The inverse options checked against the inverse node's parameter table: option -> parameter.
NODE_PARAMETERS = {'max_rod_force': 'max_rod_force', 'min_length_ratio': 'min_rod_length_ratio',
                   'max_length_ratio': 'max_rod_length_ratio', 'force_weight': 'force_weight'}


def add_parser(sub) -> None:
    """Add the ``inverse`` subcommand: rod lengths for a tip target."""
    from ..inverse.statics import ORIENTATIONS, InverseOptions
    inv = sub.add_parser('inverse', help='rod lengths that put the tip at a target')
    inv.add_argument('--tip', required=True, type=floats(3), metavar='x,y,z',
                     help='target tip position (m, base frame)')
    inv.add_argument('--orientation', type=floats(4),
                     metavar='qx,qy,qz,qw', help='target tip orientation (unit quaternion)')
    inv.add_argument('--orientation-mode', choices=ORIENTATIONS, default='full',
                     help="with --orientation: the full orientation or the tip's direction "
                          '(its x axis) alone (default full)')
    inv.add_argument('--tip-wrench', type=floats(6),
                     metavar='fx,fy,fz,mx,my,mz',
                     help='current tip wrench (N, N m), base-frame axes unless --tip-frame tip')
    inv.add_argument('--tip-frame', choices=('base', 'tip'), default='base')
    rod_compliance_option(inv)
    inv.add_argument('--gravity', type=floats(3), metavar='gx,gy,gz',
                     help="gravity (m/s^2, base frame); default: the description's scene")
    inv.add_argument('--from', dest='start', type=floats(), metavar='l1,...',
                     help='current rod lengths (m): the start and the reference the answer '
                          'stays close to (default: the rest lengths)')
    description_options(inv, 'override a description key')
    inv.add_argument('--strains', choices=[p for p in PRESETS if p != 'auto'], default='medium',
                     help="strain field (default medium: within 0.6 mm of full under load; "
                          "paper: fast but tens of mm off; custom: the description's own)")
    defaults = InverseOptions()
    for name, unit, what in (
            ('max_rod_force', 'N', 'largest |force| of a rod'),
            ('min_length_ratio', '', 'shortest rod, as a fraction of its rest length'),
            ('max_length_ratio', '', 'longest rod, as a fraction of its rest length'),
            ('force_weight', '', 'weight of the rod forces (per N^2) against the rod changes '
                                 '(per mm^2)')):
        inv.add_argument(f"--{name.replace('_', '-')}", type=float,
                         default=getattr(defaults, name), metavar=unit or 'X',
                         help=f'{what} (default {getattr(defaults, name):g})')
    tolerance = model_spec('solver_tolerance')
    inv.add_argument('--tolerance', type=float, default=tolerance.default,
                     help=f'statics: scaled residual tolerance ({tolerance.low:g} to '
                          f'{tolerance.high:g})')
    inv.add_argument('--json', action='store_true', help='print one JSON object')


def run(args, started: float) -> int:
    """Find rod lengths for a tip target and print them; exit 1 when not reached."""
    from ..cores.parameters import INVERSE_PARAMETERS
    from ..inverse.statics import InverseOptions, InverseStatics, unit_quaternion
    in_range('--tolerance', args.tolerance, model_spec('solver_tolerance'))
    options = InverseOptions(max_rod_force=args.max_rod_force,
                             min_length_ratio=args.min_length_ratio,
                             max_length_ratio=args.max_length_ratio,
                             force_weight=args.force_weight, orientation=args.orientation_mode)
    for name, parameter in NODE_PARAMETERS.items():     # the node accepts no more
        in_range(f"--{name.replace('_', '-')}", getattr(args, name),
                 model_spec(parameter, INVERSE_PARAMETERS))
    if args.orientation is not None:
        unit_quaternion(args.orientation, '--orientation')
    description = load_description(args.robot or str(config_path('rdsr_two_module.yaml')),
                                   args.set)
    model = RobotModel(ladder_of(args.strains)[0].apply(description))
    gravity = description.gravity if args.gravity is None else args.gravity
    inverse = InverseStatics(model, gravity, args.tip_frame,
                             SolverOptions(tolerance=args.tolerance), options,
                             ROD_COMPLIANCE[args.rod_compliance])
    names = inverse.problem.rod_names
    if not names:
        raise ValueError(f'{description.name}: no actuated rods to command')
    if args.tip_wrench is not None:
        inverse.set_tip_wrench(args.tip_wrench)
    start = inverse.problem.rest_lengths if args.start is None else args.start
    try:
        inverse.solver.check_lengths(start)     # names a bad --from before any work
    except ValueError as err:
        raise ValueError(f'--from: {err}') from None
    inverse.warm_up()       # loads the compiled kernels
    startup = time.perf_counter() - started
    answer = inverse.solve(args.tip, args.orientation, reference=start, start=start)
    report = _inverse_report(answer, names, model)
    report['startup_s'] = startup
    report['strains'] = {'preset': args.strains, 'set': ladder_of(args.strains)[0].label(),
                         'dof': model.dof}
    if args.json:
        print_json(report)
    else:
        _print_inverse(report)
    return 0 if answer.reachable else 1


def _inverse_report(answer, names: list[str], model: RobotModel) -> dict:
    """Return an inverse answer as plain data: lengths, tip, errors, forces, nearest point."""
    def named(values):
        return None if values is None else dict(zip(names, np.asarray(values).tolist()))

    def listed(values):
        return None if values is None else np.asarray(values).tolist()

    return {
        'reachable': answer.reachable,
        'converged': answer.converged,
        'reason': answer.reason,
        'target_position': listed(answer.target_position),
        'target_orientation': listed(answer.target_orientation),
        'rod_lengths': named(answer.lengths),
        'tip_position': listed(answer.tip_position),
        'tip_orientation': listed(answer.tip_orientation),
        'position_error_m': answer.position_error,
        'orientation_error_rad': answer.orientation_error,
        'rod_forces': named(answer.rod_forces),
        'active_limits': list(answer.active_limits),
        'objective': answer.objective,
        'nearest': listed(answer.nearest),
        'nearest_rod_lengths': named(answer.nearest_lengths),
        'distance_m': answer.distance,
        'stable': answer.stable,
        'min_stiffness_eigenvalue': answer.min_stiffness_eigenvalue,
        'warnings': ([] if answer.result is None else ValidityCheck(model).warnings(
            answer.result.q, answer.result.rod_forces, answer.result.condition)),
        'iterations': answer.iterations,
        'solve_time_s': answer.solve_time_s,
    }


def _print_inverse(report: dict) -> None:
    state = 'reached' if report['reachable'] else 'NOT REACHED'
    print(f"{state}: {report['reason']}; {report['iterations']} iterations, "
          f"{1e3 * report['solve_time_s']:.2f} ms (start-up {report['startup_s']:.2f} s)")
    if report['reachable']:
        print('rod lengths (m):  ' + ', '.join(f'{k}={v:.6f}'
                                               for k, v in report['rod_lengths'].items()))
    else:
        if report['nearest'] is not None:
            print('nearest reachable tip (m): '
                  + ', '.join(f'{v:.6f}' for v in report['nearest'])
                  + f" ({1e3 * report['distance_m']:.3f} mm from the target)")
            print('its rod lengths (m): ' + ', '.join(
                f'{k}={v:.6f}' for k, v in report['nearest_rod_lengths'].items()))
        return
    print('tip position (m): ' + ', '.join(f'{v:.6f}' for v in report['tip_position'])
          + f"; error {1e3 * report['position_error_m']:.2e} mm")
    if report['target_orientation'] is not None:
        print(f"orientation error: {report['orientation_error_rad']:.2e} rad")
    print('rod forces (N):   ' + ', '.join(f'{k}={v:.4f}'
                                           for k, v in report['rod_forces'].items()))
    if report['active_limits']:
        print('active limits: ' + ', '.join(report['active_limits']))
