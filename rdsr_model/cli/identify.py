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

"""``identify``: material parameters fitted to a recorded session or a table of tip positions."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..gvs.model import RobotModel
from ..gvs.strain_presets import PRESETS, ladder_of
from ..gvs.yaml_config import read_yaml
from ..resources import config_path
from .options import DISTRO, description_options, floats, print_json, writable_file


def add_parser(sub) -> None:
    """Add the ``identify`` subcommand: material parameters fitted to a session or a table."""
    from ..inverse.identification import IdentificationOptions
    defaults = IdentificationOptions()
    idf = sub.add_parser('identify', help='fit material parameters (moduli, densities) to a '
                                          'recorded session or a table of tip positions')
    idf.add_argument('data', metavar='BAG|TABLE',
                     help='a session bag, or a CSV table (load_gf, X, Z in mm: data/table_i.csv)')
    idf.add_argument('--params', required=True, metavar='KEY[,KEY...]',
                     help='dotted description keys to fit, * over list items, e.g. '
                          'robot.links.*.body.youngs_modulus,robot.links.*.body.density')
    description_options(idf, 'override a description key first (also: a start value)')
    idf.add_argument('--gravity', type=floats(3), metavar='gx,gy,gz',
                     help="gravity (m/s^2, base frame); default: a table the description's "
                          "scene, a bag the model node's parameters (--ros-params)")
    idf.add_argument('--ros-params', help='ROS parameter YAML whose model_node gravity a bag '
                                          'was recorded with (default: the bundled params.yaml)')
    idf.add_argument('--strains', choices=[p for p in PRESETS if p != 'auto'], default='full',
                     help="the fit's strain field (default full; custom: the description's own)")
    idf.add_argument('--column', choices=('measured', 'model'), default='measured',
                     help="a table's column to fit: measured (X_m, Z_m) or the paper's model "
                          '(X_e, Z_e)')
    idf.add_argument('--calibration', help='PSS calibration YAML: the bag\'s DAQ voltages read '
                                           'as sensor lengths join the fit')
    for name, unit in (('tip_noise', 'm'), ('sensor_noise', 'm')):
        idf.add_argument(f"--{name.replace('_', '-')}", type=float,
                         default=getattr(defaults, name), metavar=unit.upper(),
                         help=f'{name.replace("_", " ")}, standard deviation ({unit}; default '
                              f'{getattr(defaults, name):g})')
    idf.add_argument('--noise-known', action='store_true',
                     help='the noise levels are right: intervals from them, not scaled by the '
                          'residual variance')
    idf.add_argument('--rcond', type=float, default=defaults.rcond,
                     help='relative singular value below which a direction is unidentifiable '
                          f'(default {defaults.rcond:g})')
    idf.add_argument('--max-iterations', type=int, default=defaults.max_iterations)
    idf.add_argument('--out', metavar='YAML', help='write the description with the fitted values')
    idf.add_argument('--distro', **DISTRO)
    idf.add_argument('--json', action='store_true', help='print one JSON object')
    idf.add_argument('--quiet', action='store_true', help='no progress on stderr')


def run(args, started: float) -> int:
    """Fit description parameters to a session bag or a table; print (and write) the fit."""
    from ..inverse.identification import (Identification, IdentificationOptions, forward_tips,
                                          resolve_parameter, start_values)
    from ..gvs.description import apply_overrides, parse_description
    from ..offline.identification import (read_session, read_table, set_arguments, table_robot,
                                          write_overlay)
    if args.out:
        writable_file('--out', args.out)
    table = Path(args.data).suffix.lower() == '.csv'
    robot = args.robot or (table and table_robot(args.data)) or str(
        config_path('rdsr_two_module.yaml'))
    data = apply_overrides(read_yaml(robot), args.set)
    description = parse_description(data)
    actuated = sum(link.rods.count for link in description.soft_links
                   if link.rods is not None and link.rods.actuated)
    if table and actuated:
        raise ValueError(f'{args.data}: a table of tip positions under loads has no rod '
                         f'commands, so it fits a robot whose rods are free (actuated: false), '
                         f'such as the Table I rig (--robot config/rdsr_one_module.yaml); '
                         f'{description.name} has {actuated} actuated rods')
    names = [name.strip() for name in args.params.split(',')]
    if not all(names) or len(set(names)) != len(names):
        raise ValueError(f'--params {args.params!r}: expected distinct comma-separated keys')
    parameters = [resolve_parameter(data, name) for name in names]
    strains = ladder_of(args.strains)[0]
    options = IdentificationOptions(strains=strains, tip_noise=args.tip_noise,
                                    sensor_noise=args.sensor_noise, noise_known=args.noise_known,
                                    rcond=args.rcond, max_iterations=args.max_iterations)
    if table and args.calibration:
        raise ValueError('--calibration: reads DAQ voltages of a bag; a table has none')
    if table:
        observations = read_table(args.data, args.column)
        gravity = description.gravity
    else:
        model = RobotModel(strains.apply(description))
        observations = read_session(args.data, model, args.calibration, args.distro)
        from ..cores.parameters import MODEL_PARAMETERS, load_ros_parameters
        ros = load_ros_parameters(args.ros_params or config_path('params.yaml'), 'model_node',
                                  MODEL_PARAMETERS)
        gravity = np.asarray(ros['gravity'], dtype=float) * bool(ros['gravity_enabled'])
    if args.gravity is not None:
        gravity = args.gravity

    def progress(line: str) -> None:
        if not args.quiet:
            print(line, file=sys.stderr, flush=True)

    fit = Identification(data, parameters, observations, gravity, options, progress)
    try:
        result = fit.run()
    except RuntimeError as err:
        print(f'rdsr_model: identify failed: {err}', file=sys.stderr)
        return 1
    report = _fit_report(result, parameters, observations, set_arguments)
    if table:
        start = start_values(data, parameters)
        tips = forward_tips(data, parameters, start, observations, gravity, strains)
        paper = read_table(args.data, 'model')
        given = np.array([obs.tip for obs in paper])
        gap = (tips - given)[:, [0, 2]]
        report['forward'] = {
            'values': dict(zip(result.names, start.tolist())),
            'tips_mm': (1e3 * tips[:, [0, 2]]).tolist(),
            'rms_vs_paper_model_column_mm': float(1e3 * np.sqrt(np.mean(gap**2))),
            'max_vs_paper_model_column_mm': float(1e3 * np.max(np.linalg.norm(gap, axis=1)))}
    if args.out:
        write_overlay(args.out, data, parameters, result, args.data)
        report['out'] = args.out
    if args.json:
        print_json(report)
    else:
        _print_fit(report)
    return 0 if result.converged else 1


def _fit_report(fit, parameters, observations, set_arguments) -> dict:
    """Return what ``identify`` reports of a fit, as JSON-ready values (m, SI units)."""
    return {
        'converged': fit.converged, 'reason': fit.reason, 'iterations': fit.iterations,
        'time_s': fit.time_s, 'observations': len(observations),
        'parameters': {name: {'start': start, 'estimate': value, 'std': std,
                              'interval_95': list(interval),
                              'identifiable': name not in fit.unidentifiable}
                       for name, start, value, std, interval in zip(
                           fit.names, fit.start.tolist(), fit.values.tolist(), fit.std.tolist(),
                           fit.interval.tolist())},
        'correlation': fit.correlation.tolist(),
        'singular_values': fit.singular_values.tolist(),
        'unidentifiable': list(fit.unidentifiable), 'at_bound': list(fit.at_bound),
        'noise': fit.noise, 'whitened_rms': fit.noise_scale,
        'tip_rms_m': fit.tip_rms_m, 'sensor_rms_m': fit.sensor_rms_m,
        'rms_per_load': {f'{load:g}': row for load, row in fit.rms_per_load.items()},
        'predicted_tips': fit.predicted_tips.tolist(),
        'set': set_arguments(parameters, fit.values),
    }


def _print_fit(report: dict) -> None:
    state = 'converged' if report['converged'] else 'FAILED'
    print(f"{state}: {report['reason']}; {report['iterations']} iterations, "
          f"{report['time_s']:.2f} s, {report['observations']} observations")
    for name, row in report['parameters'].items():
        if row['identifiable']:
            low, high = row['interval_95']
            bound = ', at the bound of its range' if name in report['at_bound'] else ''
            print(f"  {name} = {row['estimate']:.6g} +- {row['std']:.3g} "
                  f"(95 %: {low:.6g} .. {high:.6g}; start {row['start']:.6g}{bound})")
        else:
            print(f"  {name} = {row['estimate']:.6g}: unidentifiable from these data (not moved)")
    names = list(report['parameters'])
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            value = report['correlation'][i][j]
            if value == value:
                print(f'  correlation {names[i]} / {names[j]}: {value:+.3f}')
    print(f"noise {report['noise']} (whitened rms {report['whitened_rms']:.3g}); tip rms "
          f"{1e3 * report['tip_rms_m']:.3f} mm"
          + (f", sensor rms {1e3 * report['sensor_rms_m']:.4f} mm"
             if report['sensor_rms_m'] == report['sensor_rms_m'] else ''))
    for load, row in report['rms_per_load'].items():
        sensors = (f", sensors {1e3 * row['sensors_m']:.4f} mm"
                   if row['sensors_m'] == row['sensors_m'] else '')
        print(f"  {load:>5} gf: tip rms {1e3 * row['tip_m']:.3f} mm{sensors} "
              f"({row['count']} observations)")
    if 'forward' in report:
        forward = report['forward']
        print('forward at ' + ', '.join(f'{k}={v:.6g}' for k, v in forward['values'].items())
              + f": rms {forward['rms_vs_paper_model_column_mm']:.2f} mm from the paper's "
              f"model column (max {forward['max_vs_paper_model_column_mm']:.2f} mm)")
    print('equivalent: ' + ' '.join(f'--set {item}' for item in report['set']))
    if 'out' in report:
        print(f"wrote {report['out']}")
