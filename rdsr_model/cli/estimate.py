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

"""``estimate``: the tip load from measured sensor lengths (and rod forces)."""

from __future__ import annotations

import math
import time

import numpy as np

from ..gvs.description import load_description
from ..gvs.scene import ROD_COMPLIANCE
from ..gvs.model import RobotModel
from ..gvs.solver import SolverOptions
from ..gvs.strain_presets import PRESETS, ladder_of
from ..gvs.yaml_config import read_yaml
from ..inverse.tip_load import WRENCH_NAMES, EstimatorOptions, TipLoadEstimator
from ..resources import config_path
from .options import (floats, in_range, model_spec, named_floats, print_json, robot_options,
                      rod_command, rod_compliance_option)
from .solve import shape_fields


def add_parser(sub) -> None:
    """Add the ``estimate`` subcommand."""
    est = sub.add_parser('estimate', help='estimate the tip load from measured sensor lengths')
    robot_options(est)
    est.add_argument('--sensors', type=named_floats, metavar='S1=l1,...',
                     help='measured sensor lengths in m, by name')
    est.add_argument('--sensors-file', metavar='YAML',
                     help='measured sensor lengths in m, a mapping name: length')
    est.add_argument('--rod-forces', type=floats(), metavar='f1,...',
                     help='measured forces of the actuated rods (N, positive pulls)')
    rod_compliance_option(est)
    est.add_argument('--estimate', choices=('force', 'wrench'), default='force',
                     help='the tip force, or the force and the moment (default force)')
    est.add_argument('--unknowns', metavar='fx,fy,...',
                     help='estimate this subset of fx, fy, fz, mx, my, mz instead')
    est.add_argument('--contact', action='store_true',
                     help='one point force at an unknown place along the body instead of the '
                          'tip load: its place (arc length), force (base axes) and observability')
    est.add_argument('--tip-frame', choices=('base', 'tip'), default='base',
                     help='axes of the estimated wrench: base (a dead load) or tip (follower)')
    est.add_argument('--strains', choices=[p for p in PRESETS if p != 'auto'], default='full',
                     help="the estimator's strain field (default full; custom: the "
                          "description's own)")
    est.add_argument('--calibration', metavar='YAML',
                     help='PSS calibration file: its recorded tare offsets are subtracted, and '
                          'its length noise per sensor (at least --sensor-noise) is used')
    defaults = EstimatorOptions()
    for name, unit in (('sensor_noise', 'm'), ('rod_force_noise', 'N'), ('prior_std', 'N')):
        est.add_argument(f"--{name.replace('_', '-')}", type=float,
                         default=getattr(defaults, name), metavar=unit.upper(),
                         help=f'{name.replace("_", " ")} ({unit}; default '
                              f'{getattr(defaults, name):g})')
    est.add_argument('--modulus-std', type=float, default=defaults.modulus_std, metavar='X',
                     help="prior std of ln(body modulus / the description's), each module, "
                          f'estimated with the load (default {defaults.modulus_std:g}; 0: the '
                          'description taken as exact)')
    est.add_argument('--json', action='store_true', help='print one JSON object')


def run(args, started: float) -> int:
    """Estimate the tip load from measured sensor lengths and print it."""
    in_range('--samples', args.samples, model_spec('backbone_samples'))
    in_range('--tolerance', args.tolerance, model_spec('solver_tolerance'))
    if (args.sensors is None) == (args.sensors_file is None):
        raise ValueError('--sensors, --sensors-file: give exactly one')
    unknowns = (tuple(u.strip() for u in args.unknowns.split(',')) if args.unknowns
                else WRENCH_NAMES[:3] if args.estimate == 'force' else WRENCH_NAMES)
    if args.contact and (set(unknowns) - set(WRENCH_NAMES[:3]) or args.tip_frame != 'base'):
        raise ValueError('--contact: a force in base axes; accepted with --estimate force, '
                         '--unknowns of fx, fy, fz and --tip-frame base')
    EstimatorOptions(unknowns=unknowns, sensor_noise=args.sensor_noise,
                     rod_force_noise=args.rod_force_noise, prior_std=args.prior_std,
                     modulus_std=args.modulus_std)  # checks
    description = load_description(args.robot or str(config_path('rdsr_two_module.yaml')),
                                   args.set)
    model = RobotModel(ladder_of(args.strains)[0].apply(description))
    names = [s.name for s in model.sensors]
    from ..cores.pss_calibration import recorded_noise, tare_offsets
    offsets = tare_offsets(args.calibration or '', names)
    noise = np.fmax(recorded_noise(args.calibration or '', names), args.sensor_noise)
    options = EstimatorOptions(unknowns=unknowns, sensor_noise=tuple(noise.tolist()),
                               rod_force_noise=args.rod_force_noise, prior_std=args.prior_std,
                               modulus_std=args.modulus_std)
    gravity = description.gravity if args.gravity is None else args.gravity
    estimator = TipLoadEstimator(model, gravity, args.tip_frame,
                                 SolverOptions(tolerance=args.tolerance), options,
                                 rod_compliance=ROD_COMPLIANCE[args.rod_compliance])
    rods = rod_command(args.rods, estimator.problem, description.name)
    measured = _measured_sensors(args, model)
    estimator.warm_up()     # loads the kernels
    if args.contact:
        return _contact(args, estimator, rods, measured, offsets, started)
    startup = time.perf_counter() - started
    estimate = estimator.estimate(rods, measured, args.rod_forces, offsets)
    spread = np.sqrt(np.diag(estimate.covariance))
    report = {
        'converged': estimate.converged,
        'reason': estimate.reason,
        'frame': args.tip_frame,
        'unknowns': list(unknowns),
        'wrench': dict(zip(WRENCH_NAMES, estimate.wrench.tolist())),
        'std': dict(zip(WRENCH_NAMES, spread.tolist())),
        'covariance': estimate.covariance.tolist(),
        'observability': {
            'singular_values': estimate.observability.singular_values.tolist(),
            'weak': list(estimate.observability.weak),
            'weak_std': options.weak_std},
        'modulus': _modulus_report(estimator, estimate),
        'iterations': estimate.iterations,
        'sensor_residual_rms_m': estimate.sensor_residual_rms,
        'tared': bool(np.any(offsets != 0.0)),
        'solve_time_s': estimate.solve_time_s,
        'startup_s': startup,
        'strains': {'preset': args.strains, 'set': ladder_of(args.strains)[0].label(),
                    'dof': model.dof},
    }
    if estimate.converged:
        report.update(shape_fields(model, estimate.result, rods, args.samples))
    if args.json:
        print_json(report)
    else:
        _print_estimate(report)
    return 0 if estimate.converged else 1


def _contact(args, estimator: TipLoadEstimator, rods, measured, offsets, started) -> int:
    """Estimate a point contact's place and force, print them; 0 converged, 1 not."""
    from ..inverse.contact import ContactEstimator
    contact = ContactEstimator(estimator.model, estimator.problem.scene.gravity,
                               estimator.solver.options, estimator.options,
                               rod_compliance=ROD_COMPLIANCE[args.rod_compliance])
    startup = time.perf_counter() - started
    estimate = contact.estimate(rods, measured, args.rod_forces, offsets)
    report = {
        'converged': estimate.converged, 'reason': estimate.reason,
        'contact': {'arc_length': estimate.arc_length, 'arc_length_std': estimate.arc_length_std,
                    'observable': estimate.observable, 'force': estimate.force.tolist(),
                    'covariance': estimate.covariance.tolist(), 'point': estimate.point.tolist(),
                    'candidates': estimate.candidates.tolist(), 'costs': estimate.costs.tolist()},
        'solve_time_s': estimate.solve_time_s, 'startup_s': startup,
    }
    if estimate.converged:
        report['modulus'] = _modulus_report(estimator, estimate.fit)
        report.update(shape_fields(estimator.model, estimate.fit.result, rods, args.samples))
    if args.json:
        print_json(report)
        return 0 if estimate.converged else 1
    state = 'converged' if estimate.converged else 'FAILED'
    print(f"{state}: {estimate.reason}; {1e3 * estimate.solve_time_s:.0f} ms over "
          f"{estimate.candidates.size} candidate places (start-up {startup:.2f} s)")
    if estimate.converged:
        spread = np.sqrt(np.diag(estimate.covariance))
        seen = ('observable' if estimate.observable else
                f'not observable: the data do not fix it to {1e3 * contact.place_std:g} mm')
        print(f'  contact at {1e3 * estimate.arc_length:.1f} mm along the body (std '
              f'{1e3 * estimate.arc_length_std:.1f} mm; {seen}), point (m): '
              + ', '.join(f'{v:.5f}' for v in estimate.point))
        for name, value, std in zip(WRENCH_NAMES[:3], estimate.force, spread):
            print(f'  {name} = {value:+.4f} N (std {std:.4f})')
    return 0 if estimate.converged else 1


def _modulus_report(estimator: TipLoadEstimator, estimate) -> dict:
    """Return each module's modulus scale, with its 95 % interval where it is estimated."""
    if not estimate.converged:
        return {}
    report = {name: {'scale': scale} for name, scale in
              zip(estimator.modulus_names, estimate.modulus_scale.tolist())}
    if estimate.modulus_covariance.size:
        for name, interval, ratio in zip(estimator.modulus_names, estimate.modulus_interval(),
                                         estimate.observability.modulus_resolution):
            report[name].update(interval=interval.tolist(), resolution=float(ratio))
    return report


def _measured_sensors(args, model: RobotModel) -> np.ndarray:
    """Return the measured lengths in the model's sensor order; ValueError names what is off."""
    from ..cores.estimator_core import check_plausible
    from ..cores.parameters import ESTIMATOR_PARAMETERS, with_defaults
    names = [sensor.name for sensor in model.sensors]
    if args.sensors is not None:
        given, where = args.sensors, '--sensors'
    else:
        given, where = read_yaml(args.sensors_file), args.sensors_file
        if not isinstance(given, dict):
            raise ValueError(f'{where}: expected a mapping sensor name: length in m')
        for name, value in given.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
                    value):
                raise ValueError(f'{where}: {name}: {value!r} is not a finite length in m')
    unknown = sorted(set(given) - set(names))
    missing = [n for n in names if n not in given]
    if unknown or missing:
        raise ValueError(f'{where}: unknown {unknown}, missing {missing}; expected '
                         f'{names[0]}..{names[-1]}')
    ratios = with_defaults(ESTIMATOR_PARAMETERS, {})
    return check_plausible(where, model, np.array([float(given[n]) for n in names]),
                           ratios['min_length_ratio'], ratios['max_length_ratio'])


def _print_estimate(report: dict) -> None:
    state = 'converged' if report['converged'] else 'FAILED'
    print(f"{state}: {report['reason']}; {report['iterations']} iterations, "
          f"{1e3 * report['solve_time_s']:.2f} ms (start-up {report['startup_s']:.2f} s)")
    if not report['converged']:
        return
    for name in report['unknowns']:
        unit = 'N' if name.startswith('f') else 'N m'
        print(f"  {name} = {report['wrench'][name]:+.4f} {unit} (std {report['std'][name]:.4f})")
    print(f"frame: {report['frame']}; sensor residual rms "
          f"{1e3 * report['sensor_residual_rms_m']:.4f} mm")
    for name, modulus in report['modulus'].items():
        interval = (f" (95 %: {modulus['interval'][0]:.3f}-{modulus['interval'][1]:.3f})"
                    if 'interval' in modulus else ' (not estimated)')
        print(f"  modulus of {name}: {modulus['scale']:.3f} x the description's{interval}")
    for weak in report['observability']['weak']:
        print(f'weakly observable: {weak} (the prior answers it, not the data)')
    print('tip position (m): ' + ', '.join(f'{v:.5f}' for v in report['tip_position']))
