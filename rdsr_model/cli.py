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

"""Command line: ``python -m rdsr_model solve ...``."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

from .gvs.checks import ValidityCheck, stability
from .gvs.description import load_description
from .gvs.model import RobotModel
from .gvs.sampling import ShapeSampler, pose_rows, sensor_lengths, strains_of
from .gvs.scene import Scene
from .gvs.solver import SolverOptions, StaticsSolver
from .gvs.statics import StaticsProblem
from .gvs.strain_presets import PRESETS, ladder_of
from .gvs.strain_selection import StrainSelector
from .inverse.tip_load import WRENCH_NAMES, EstimatorOptions, TipLoadEstimator
from .gvs.yaml_config import ConfigError, read_yaml
from .maths.rotations import matrix_to_quaternion
from .offline.bag_io import BagError
from .resources import config_path


STRAIN_COMPARISON = ('paper', 'full', 'auto')     # the presets a report compares
STRAIN_TOLERANCES = ('strain_tolerance', 'strain_sensor_tolerance')
NEGATIVE_VALUES = re.compile(r'^-(\d|\.\d)[\d.eE+-]*(,[^,]*)*$')   # -9.81,0,0; -1e-3
SHOWN_REJECTIONS = 10   # rejected inputs listed by replay


class _Parser(argparse.ArgumentParser):
    """One-line errors; a value such as -9.81,0,0 is a value, not an option."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse takes an argument for a value if it looks like a negative number; ours
        # are comma lists too (no option of ours looks like one).
        self._negative_number_matcher = NEGATIVE_VALUES

    def error(self, message):  # one line, exit 2
        self.exit(2, f'{self.prog}: error: {message}\n')


def _floats(size: int | None = None):
    """Make an argparse type: comma-separated finite numbers, ``size`` of them if given."""
    def parse(text: str) -> np.ndarray:
        count = f'{size} ' if size else ''
        if size is None and not text.strip():
            return np.zeros(0)
        try:
            values = np.array([float(v) for v in text.split(',')])
        except ValueError:
            raise argparse.ArgumentTypeError(
                f'expected {count}comma-separated numbers, got {text!r}')
        if (size and values.size != size) or not np.all(np.isfinite(values)):
            raise argparse.ArgumentTypeError(
                f'expected {count}finite comma-separated numbers, got {text!r}')
        return values

    return parse


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every subcommand."""
    parser = _Parser(prog='rdsr_model', description='GVS statics of rod-driven soft robots.')
    sub = parser.add_subparsers(dest='command', required=True, parser_class=_Parser)
    solve = sub.add_parser('solve', help='solve the statics for one rod-length command')
    _robot_options(solve)
    solve.add_argument(
        '--tip-wrench',
        type=_floats(6),
        metavar='fx,fy,fz,mx,my,mz',
        help='tip wrench (N, N m), base-frame axes unless --tip-frame tip',
    )
    solve.add_argument('--tip-frame', choices=('base', 'tip'), default='base')
    _strain_options(solve, "custom: the description's own strains")
    solve.add_argument('--json', action='store_true', help='print one JSON object')
    solve.add_argument('--plot', metavar='PNG', help='draw the backbone with the sensors marked')
    est = sub.add_parser('estimate', help='estimate the tip load from measured sensor lengths')
    _robot_options(est)
    est.add_argument('--sensors', type=_named_floats, metavar='S1=l1,...',
                     help='measured sensor lengths in m, by name')
    est.add_argument('--sensors-file', metavar='YAML',
                     help='measured sensor lengths in m, a mapping name: length')
    est.add_argument('--rod-forces', type=_floats(), metavar='f1,...',
                     help='measured forces of the actuated rods (N, positive pulls)')
    est.add_argument('--estimate', choices=('force', 'wrench'), default='force',
                     help='the tip force, or the force and the moment (default force)')
    est.add_argument('--unknowns', metavar='fx,fy,...',
                     help='estimate this subset of fx, fy, fz, mx, my, mz instead')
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
    est.add_argument('--json', action='store_true', help='print one JSON object')
    distro = dict(choices=('jazzy', 'humble'), default='jazzy',
                  help='message definitions; humble writes version-8 bags')
    rep = sub.add_parser('replay', help='replay a recorded bag through the node cores')
    rep.add_argument('in_bag')
    rep.add_argument('--out', required=True, help='output bag (written only when complete)')
    rep.add_argument('--report', metavar='DIR', help='also write the evaluation report here')
    rep.add_argument('--remap', action='append', default=[], metavar='OLD:=NEW',
                     help='rename a recorded topic to a live name, as ros2 bag play --remap, '
                          'e.g. /robot/rods:=rod_lengths')
    rep.add_argument('--ignore', action='append', default=[], metavar='TOPIC',
                     help='a topic of an input\'s type that is not that input (copied as is)')
    rep.add_argument('--params', help='ROS parameter YAML (default: the bundled params.yaml)')
    _strain_options(rep, "custom: the *_order parameters; default: the parameters' strains",
                    default=None)
    rep.add_argument('--calibration', help='PSS calibration YAML for the sensor core')
    rep.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    rep.add_argument('--distro', **distro)
    rep.add_argument('--overwrite', action='store_true')
    rep.add_argument('--skip-corrupt', action='store_true',
                     help='replay what can be read of a damaged bag; skipped messages are counted')
    rep.add_argument('--no-estimator', action='store_true',
                     help='do not run the tip-load estimator on the measured sensor lengths')
    rep.add_argument('--quiet', action='store_true', help='no progress bar')
    sim = sub.add_parser('simulate-session', help='make a simulated recording session bag')
    sim.add_argument('--out', required=True, help='the bag to write')
    sim.add_argument('--configurations', type=int, default=10,
                     help='random bent configurations, each under 4 tip loads (default 10; '
                          'about 0.1 s each)')
    sim.add_argument('--seed', type=int, default=0,
                     help='seed of the configurations, calibration and noise (default 0)')
    sim.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    sim.add_argument('--distro', **distro)
    sim.add_argument('--overwrite', action='store_true')
    sim.add_argument('--quiet', action='store_true', help='no progress bar')
    cal = sub.add_parser('calibrate', help='fit the PSS calibration from a calibration phase')
    cal.add_argument('bag')
    cal.add_argument('--out', required=True, help='calibration YAML to write')
    cal.add_argument('--params', help='ROS parameter YAML (default: the bundled params.yaml)')
    cal.add_argument('--remap', action='append', default=[], metavar='OLD:=NEW',
                     help="rename a recorded topic to a live name, as replay's --remap")
    _strain_options(cal, 'custom: the *_order parameters; default full: the calibration is '
                    'fitted to the most faithful model, offline time is cheap', default='full')
    cal.add_argument('--distro', **distro)
    _identify_parser(sub, distro)
    rpt = sub.add_parser('report', help='write the evaluation report of a replayed bag')
    rpt.add_argument('bag')
    rpt.add_argument('--out', required=True, metavar='DIR')
    rpt.add_argument('--params', help='ROS parameter YAML: the robot the bag was replayed with '
                                      '(default: the bundled params.yaml)')
    rpt.add_argument('--distro', **distro)
    _inverse_parser(sub)
    bat = sub.add_parser('batch', help='run a plan of many jobs on a Dask cluster '
                                       "(pip install '.[batch]')")
    bat.add_argument('plan', metavar='PLAN.yaml')
    bat.add_argument('--out', required=True, metavar='DIR',
                     help='one folder per job, and the summary over all jobs')
    bat.add_argument('--scheduler', metavar='ADDRESS',
                     help='a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a '
                          'LocalCluster on this machine)')
    bat.add_argument('--workers', type=int, help='LocalCluster worker processes (default: '
                                                 'one per core, at most one per job)')
    bat.add_argument('--connect-timeout', type=float, default=10.0, metavar='S',
                     help='give up reaching --scheduler after this long (default 10 s)')
    bat.add_argument('--quiet', action='store_true', help='no progress bar')
    return parser


def _identify_parser(sub, distro: dict) -> None:
    """Add the ``identify`` subcommand: material parameters fitted to a session or a table."""
    from .inverse.identification import IdentificationOptions
    defaults = IdentificationOptions()
    idf = sub.add_parser('identify', help='fit material parameters (moduli, densities) to a '
                                          'recorded session or a table of tip positions')
    idf.add_argument('data', metavar='BAG|TABLE',
                     help='a session bag, or a CSV table (load_gf, X, Z in mm: data/table_i.csv)')
    idf.add_argument('--params', required=True, metavar='KEY[,KEY...]',
                     help='dotted description keys to fit, * over list items, e.g. '
                          'robot.links.*.body.youngs_modulus,robot.links.*.body.density')
    idf.add_argument('--robot', default=None,
                     help='robot description YAML (default: bundled two-module)')
    idf.add_argument('--set', action='append', default=[], metavar='dotted.key=value',
                     help='override a description key first (also: a start value)')
    idf.add_argument('--gravity', type=_floats(3), metavar='gx,gy,gz',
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
    idf.add_argument('--distro', **distro)
    idf.add_argument('--json', action='store_true', help='print one JSON object')
    idf.add_argument('--quiet', action='store_true', help='no progress on stderr')


def _robot_options(parser) -> None:
    """Add the options that say which robot, command and scene: --robot, --rods, --gravity..."""
    parser.add_argument(
        '--robot', default=None, help='robot description YAML (default: bundled two-module)')
    parser.add_argument(
        '--rods', type=_floats(),
        help='lengths of the actuated rods in m, comma-separated (omit for a robot without)')
    parser.add_argument('--gravity', type=_floats(3), metavar='gx,gy,gz',
                        help="gravity (m/s^2, base frame); default: the description's scene")
    parser.add_argument('--set', action='append', default=[], metavar='dotted.key=value',
                        help='override a description key, e.g. '
                             'robot.links.module_1.body.density=1100')
    samples, tolerance = _model_spec('backbone_samples'), _model_spec('solver_tolerance')
    parser.add_argument('--samples', type=int, default=samples.default,
                        help=f'backbone samples ({samples.low:g} to {samples.high:g})')
    parser.add_argument('--tolerance', type=float, default=tolerance.default,
                        help=f'scaled residual tolerance ({tolerance.low:g} to '
                             f'{tolerance.high:g})')


def _named_floats(text: str) -> dict[str, float]:
    """Parse an argparse value: comma-separated NAME=number pairs, finite, each name once."""
    out = {}
    for item in text.split(','):
        key, sep, value = item.partition('=')
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not sep or not key.strip() or not math.isfinite(number) or key.strip() in out:
            raise argparse.ArgumentTypeError(
                f'expected NAME=number pairs, each name once, got {item!r}')
        out[key.strip()] = number
    return out


def _strain_options(parser, custom: str, default: str | None = 'auto') -> None:
    """Add --strains and the strain tolerances, with the model node's table as the reference."""
    parser.add_argument('--strains', choices=PRESETS, default=default,
                        help='strain preset: auto (the cheapest within the strain tolerances of '
                             "full), paper (the paper's 18 DOF), full (all six strains); "
                             + custom)
    for name, what in zip(STRAIN_TOLERANCES, ('tip error', 'sensor-length error')):
        spec = _model_spec(name)
        parser.add_argument(f"--{name.replace('_', '-')}", type=float, default=None,
                            metavar='M', help=f'auto: largest estimated {what} against full, m '
                            f'({spec.low:g} to {spec.high:g}; default {spec.default:g}'
                            + ('; 0: not used)' if spec.low == 0 else ')'))


def _strain_tolerances(args) -> dict:
    """Return the strain tolerances given on the command line, checked against the table."""
    out = {}
    for name in STRAIN_TOLERANCES:
        value = getattr(args, name, None)
        if value is not None:
            _in_range(f"--{name.replace('_', '-')}", value, _model_spec(name))
            out[name] = value
    return out


def _model_spec(name: str):
    from .cores.parameters import MODEL_PARAMETERS
    return next(spec for spec in MODEL_PARAMETERS if spec.name == name)


def _in_range(option: str, value, spec) -> None:
    """Raise ValueError unless ``value`` is within the range of the node parameter ``spec``."""
    if not spec.low <= value <= spec.high:
        raise ValueError(f'{option}: {value:g}; accepted range [{spec.low:g}, {spec.high:g}]')


def _writable_file(option: str, path: str) -> None:
    """Raise ValueError unless ``path`` can be made a file: its folder exists, it is no folder."""
    target = Path(path)
    if target.is_dir():
        raise ValueError(f'{option} {path}: is a folder; expected a file name')
    if not target.parent.is_dir():
        raise ValueError(f'{option} {path}: folder {target.parent} does not exist')


def _report_folder(option: str, path: str) -> None:
    """Raise ValueError if the report folder ``path`` exists as a file."""
    if Path(path).exists() and not Path(path).is_dir():
        raise ValueError(f'{option} {path}: exists and is not a folder')


def strict_json(value):
    """Return the value with every non-finite float as None, so it dumps as RFC 8259 JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value


def _node_parameters(args, node: str) -> dict:
    """Return a node's parameters from --params, with --strains and the strain tolerances."""
    from .cores.parameters import (ESTIMATOR_PARAMETERS, MODEL_PARAMETERS, SENSOR_PARAMETERS,
                                   load_ros_parameters)
    specs = {'model_node': MODEL_PARAMETERS, 'sensor_node': SENSOR_PARAMETERS,
             'estimator_node': ESTIMATOR_PARAMETERS}[node]
    params = load_ros_parameters(args.params or config_path('params.yaml'), node, specs)
    if node == 'model_node':
        if getattr(args, 'strains', None) is not None:
            params['strains'] = args.strains
        params.update(_strain_tolerances(args))
    return params


def _report_options(args) -> dict:
    """Return what the report needs of the model node's parameters (robot, input names, bounds)."""
    params = _node_parameters(args, 'model_node')
    path = params['robot_description'] or config_path('rdsr_two_module.yaml')
    return dict(body_length=load_description(path).length,
                inputs={'rod_lengths': params['rod_lengths_topic'],
                        'tip_wrench': params['tip_wrench_topic']},
                max_tip_force=params['max_tip_force'], model_parameters=params,
                presets=STRAIN_COMPARISON)


def _remaps(items: list[str]) -> dict[str, str]:
    """Return the --remap OLD:=NEW items as {OLD: NEW}; ValueError names a bad one."""
    remap = {}
    for item in items:
        old, sep, new = item.partition(':=')
        if not sep or not old or not new:
            raise ValueError(f'--remap {item!r}: expected OLD:=NEW')
        if old in remap:
            raise ValueError(f'--remap {old}: given twice')
        remap[old] = new
    return remap


def replay_command(args) -> int:
    """Replay a bag through the node cores (and write the report)."""
    from .offline.replay import replay
    from .offline.report import write_report
    if args.report:
        _report_folder('--report', args.report)
    remap = _remaps(args.remap)
    sensor = _node_parameters(args, 'sensor_node')
    estimator = None if args.no_estimator else _node_parameters(args, 'estimator_node')
    if args.calibration:
        sensor['calibration'] = args.calibration
        if estimator is not None:
            estimator['calibration'] = args.calibration     # its tare, if it records one
    report = replay(args.in_bag, args.out, distro=args.distro, storage=args.storage, remap=remap,
                    ignore=args.ignore, model_parameters=_node_parameters(args, 'model_node'),
                    sensor_parameters=sensor, progress=not args.quiet,
                    estimator_parameters=estimator,
                    overwrite=args.overwrite, skip_corrupt=args.skip_corrupt)
    rejected = sum(report.rejected.values())
    print(f'replayed {report.messages} messages: {report.commands} commands, {report.solved} '
          f'solved, {rejected} inputs rejected {report.rejected or ""}'.rstrip())
    if not args.no_estimator:
        flagged = (f' ({report.implausible} implausible: they explain their data badly, see '
                   '/diagnostics; is the calibration right?)' if report.implausible else '')
        print(f'tip loads estimated: {report.estimated}{flagged}')
    for reason in report.reasons[:SHOWN_REJECTIONS]:
        print(f'  rejected: {reason}')
    if len(report.reasons) > SHOWN_REJECTIONS:
        print(f'  ... and {len(report.reasons) - SHOWN_REJECTIONS} more rejected')
    print('outputs: ' + ', '.join(f'{k} {v}' for k, v in sorted(report.outputs.items())))
    if report.damaged_chunks:
        print(f'skipped {report.damaged_chunks} damaged MCAP chunk(s) (CRC mismatch)')
    for what, counts in (('skipped, undecodable', report.skipped),
                         ('not readable, though metadata.yaml announces them', report.unread)):
        if counts:
            print(f'{what}: ' + ', '.join(f'{k} {v}' for k, v in sorted(counts.items())))
    if report.dropped:
        print('dropped, as outputs of an earlier run found in the input: '
              + ', '.join(f'{k} {v}' for k, v in sorted(report.dropped.items())))
    for note in report.notes:
        print(f'note: {note}')
    if args.report:
        summary = write_report(args.out, args.report, distro=args.distro, **_report_options(args))
        _print_report(summary, args.report)
    return 0


def _print_report(summary: dict, folder: str) -> None:
    """Print the report's tip errors and where it went."""
    for load, row in summary['tip_error'].items():
        print(f"  {load:>5} gf: tip error mean {row['mean_mm']:.2f} mm "
              f"({row['mean_percent_of_length']:.2f} % of length), max {row['max_mm']:.2f} mm")
    print(f'report written to {folder}')


def simulate_command(args) -> int:
    """Write a simulated recording session."""
    from .offline.session import SessionOptions, simulate_session
    if not 1 <= args.configurations <= 100000:
        raise ValueError(f'--configurations: {args.configurations}; accepted range [1, 100000]')
    if args.seed < 0:
        raise ValueError(f'--seed: {args.seed}; accepted: 0 or more')
    summary = simulate_session(args.out, SessionOptions(configurations=args.configurations,
                                                        seed=args.seed),
                               distro=args.distro, storage=args.storage, overwrite=args.overwrite,
                               progress=not args.quiet)
    print(f"wrote {args.out}: {len(summary['commands'])} commands "
          f"({args.configurations} configurations x 4 loads, plus the calibration phase)")
    return 0


def calibrate_command(args) -> int:
    """Fit the PSS calibration from a calibration phase."""
    from .offline.calibration_fit import calibrate
    fit = calibrate(args.bag, args.out, distro=args.distro,
                    voltages_topic=_node_parameters(args, 'sensor_node')['voltages_topic'],
                    model_parameters=_node_parameters(args, 'model_node'), strains=args.strains,
                    remap=_remaps(args.remap))
    gap = max(v['paper_estimate_max_gap_mm'] for v in fit.values())
    print('sensor  gain     offset    R^2')
    for name, v in fit.items():
        print(f"{name:<6} {v['gain']:8.4f} {v['offset']:+9.5f} {v['r_squared']:.5f}")
    print(f'the paper\'s rod-length/3 estimate differs from the model\'s sensor length by up to '
          f'{gap:.3f} mm over the calibration phase (it assumes a uniform stretch: all rods move '
          'together, but a hanging body stretches under its own weight, most near the base)')
    print(f'wrote {args.out}')
    return 0


def report_command(args) -> int:
    """Write the evaluation report of a replayed bag."""
    from .offline.report import write_report
    _report_folder('--out', args.out)
    summary = write_report(args.bag, args.out, distro=args.distro, **_report_options(args))
    for note in summary['missing']:     # (replay --report leaves them to the replay's notes)
        print(f'note: {note}')
    _print_report(summary, args.out)
    return 0


def batch_command(args) -> int:
    """Run a batch plan; exit 1 if a job failed."""
    import importlib.util
    if importlib.util.find_spec('distributed') is None:
        raise ValueError("batch: needs Dask distributed: pip install '.[batch]'")
    from .batch.run import SchedulerError, run_batch
    if not 0 < args.connect_timeout <= 3600:
        raise ValueError(f'--connect-timeout: {args.connect_timeout:g}; accepted range (0, 3600]')
    if args.workers is not None and args.scheduler:
        raise ValueError('--workers: sizes the embedded LocalCluster; not with --scheduler')
    try:
        summary = run_batch(args.plan, args.out, scheduler=args.scheduler,
                            workers=args.workers, progress=not args.quiet,
                            timeout=args.connect_timeout)
    except SchedulerError as err:
        raise ValueError(str(err))
    print(f"{summary['jobs']} jobs: {summary['ok']} ok ({summary['skipped']} complete before), "
          f"{summary['failed']} failed; {summary['elapsed_s']:.1f} s")
    for record in summary['records']:
        if record['status'] != 'ok':
            print(f"  failed: {record['id']}: {record['reason']}")
    for load, row in summary['per_load'].items():
        print(f"  {load:>5} gf: tip error mean {row['tip_mean_mm']:.2f} mm over "
              f"{row['jobs']} jobs (worst job {row['tip_worst_job_mean_mm']:.2f} mm)")
    print(f'summary written to {Path(args.out) / "summary.md"}')
    return 1 if summary['failed'] else 0


def identify_command(args) -> int:
    """Fit description parameters to a session bag or a table; print (and write) the fit."""
    from .inverse.identification import (Identification, IdentificationOptions, forward_tips,
                                         resolve_parameter, start_values)
    from .gvs.description import apply_overrides, parse_description
    from .offline.identification import read_session, read_table, set_arguments, write_overlay
    if args.out:
        _writable_file('--out', args.out)
    robot = args.robot or str(config_path('rdsr_two_module.yaml'))
    data = apply_overrides(read_yaml(robot), args.set)
    description = parse_description(data)
    names = [name.strip() for name in args.params.split(',')]
    if not all(names) or len(set(names)) != len(names):
        raise ValueError(f'--params {args.params!r}: expected distinct comma-separated keys')
    parameters = [resolve_parameter(data, name) for name in names]
    strains = ladder_of(args.strains)[0]
    options = IdentificationOptions(strains=strains, tip_noise=args.tip_noise,
                                    sensor_noise=args.sensor_noise, noise_known=args.noise_known,
                                    rcond=args.rcond, max_iterations=args.max_iterations)
    table = Path(args.data).suffix.lower() == '.csv'
    if table and args.calibration:
        raise ValueError('--calibration: reads DAQ voltages of a bag; a table has none')
    if table:
        observations = read_table(args.data, args.column)
        gravity = description.gravity
    else:
        model = RobotModel(strains.apply(description))
        observations = read_session(args.data, model, args.calibration, args.distro)
        from .cores.parameters import MODEL_PARAMETERS, load_ros_parameters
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
        print(json.dumps(strict_json(report), indent=2, allow_nan=False))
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


def solve_command(args, started: float) -> int:
    """Solve one command and print the result; ``started`` is the command's start time."""
    _in_range('--samples', args.samples, _model_spec('backbone_samples'))
    _in_range('--tolerance', args.tolerance, _model_spec('solver_tolerance'))
    if args.plot:
        _writable_file('--plot', args.plot)
    given = _strain_tolerances(args)
    tolerances = [given.get(name, _model_spec(name).default) for name in STRAIN_TOLERANCES]
    robot = args.robot or str(config_path('rdsr_two_module.yaml'))
    description = load_description(robot, args.set)
    scene = Scene.from_description(description)
    if args.gravity is not None:
        scene = scene.with_changes(gravity=args.gravity)
    selector = StrainSelector(description, scene, SolverOptions(tolerance=args.tolerance),
                              ladder_of(args.strains), *tolerances)
    frame = args.tip_frame if args.tip_wrench is not None else None
    problem = selector.rung(0).solver(frame, args.tip_wrench).problem
    rods = _rod_command(args.rods, problem, description.name)
    # Build every rung and load the compiled kernels, so that solve_time_s is the solve's own.
    for k in range(len(selector.ladder)):
        rung = selector.rung(k)
        StaticsSolver(StaticsProblem(rung.model, problem.scene)).warm_up()
    startup = time.perf_counter() - started
    begun = time.perf_counter()
    selection = selector.solve(rods, frame, args.tip_wrench)
    elapsed = time.perf_counter() - begun
    result, model = selection.result, selector.rung(selection.rung).model
    estimate = selection.estimate
    report = {
        'converged': result.converged,
        'reason': result.reason,
        'iterations': result.iterations,
        'residual_norm': result.residual_norm,
        'residual_norm_unscaled': result.residual_norm_unscaled,
        'condition': result.condition,
        'solve_time_s': elapsed,
        'startup_s': startup,
        'continuation_steps': result.continuation_steps,
        'limit_points': list(result.limit_points),
        'strains': {'preset': args.strains, 'set': selection.strains.label(), 'dof': model.dof,
                    'estimated_tip_error_m': estimate and estimate.tip,
                    'estimated_sensor_error_m': estimate and estimate.sensors,
                    'tolerance_m': selector.tolerance,
                    'sensor_tolerance_m': selector.sensor_tolerance,
                    'decision_time_s': selection.decision_time_s},
    }
    if result.converged:
        report.update(_shape_fields(model, result, rods, args.samples))
        if args.plot:
            from .offline.plotting import plot_backbone

            plot_backbone(model, result.q, args.plot)
    if args.json:
        print(json.dumps(strict_json(report), indent=2, allow_nan=False))
    else:
        _print_summary(report)
    return 0 if result.converged else 1


def _shape_fields(model: RobotModel, result, rods: np.ndarray, samples: int) -> dict:
    """Return what a converged answer reports: tip, forces, sensors, backbone, q and checks."""
    q = result.q
    poses, tip = ShapeSampler(model, samples).poses(q)
    lengths = sensor_lengths(model, q)
    strains = strains_of(model, lengths)
    check = stability(result.problem, result.x, rods)
    return {
        'tip_position': tip[:3, 3].tolist(),
        'tip_orientation': matrix_to_quaternion(tip[:3, :3]).tolist(),
        'rod_forces': dict(zip([rod.name for rod in model.rods], result.rod_forces.tolist())),
        'sensor_lengths': dict(zip([s.name for s in model.sensors], lengths.tolist())),
        'sensor_strains': dict(zip([s.name for s in model.sensors], strains.tolist())),
        'backbone': pose_rows(poses).tolist(),
        'q': dict(zip(model.coordinate_names(), q.tolist())),
        'stable': check.stable,
        'min_stiffness_eigenvalue': check.min_eigenvalue,
        'warnings': ValidityCheck(model).warnings(q, result.rod_forces),
    }


def estimate_command(args, started: float) -> int:
    """Estimate the tip load from measured sensor lengths and print it."""
    _in_range('--samples', args.samples, _model_spec('backbone_samples'))
    _in_range('--tolerance', args.tolerance, _model_spec('solver_tolerance'))
    if (args.sensors is None) == (args.sensors_file is None):
        raise ValueError('--sensors, --sensors-file: give exactly one')
    unknowns = (tuple(u.strip() for u in args.unknowns.split(',')) if args.unknowns
                else WRENCH_NAMES[:3] if args.estimate == 'force' else WRENCH_NAMES)
    EstimatorOptions(unknowns=unknowns, sensor_noise=args.sensor_noise,
                     rod_force_noise=args.rod_force_noise, prior_std=args.prior_std)  # checks
    description = load_description(args.robot or str(config_path('rdsr_two_module.yaml')),
                                   args.set)
    model = RobotModel(ladder_of(args.strains)[0].apply(description))
    names = [s.name for s in model.sensors]
    from .cores.pss_calibration import recorded_noise, tare_offsets
    offsets = tare_offsets(args.calibration or '', names)
    noise = np.fmax(recorded_noise(args.calibration or '', names), args.sensor_noise)
    options = EstimatorOptions(unknowns=unknowns, sensor_noise=tuple(noise.tolist()),
                               rod_force_noise=args.rod_force_noise, prior_std=args.prior_std)
    gravity = description.gravity if args.gravity is None else args.gravity
    estimator = TipLoadEstimator(model, gravity, args.tip_frame,
                                 SolverOptions(tolerance=args.tolerance), options)
    rods = _rod_command(args.rods, estimator.problem, description.name)
    measured = _measured_sensors(args, model)
    estimator.warm_up()     # loads the kernels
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
        'iterations': estimate.iterations,
        'sensor_residual_rms_m': estimate.sensor_residual_rms,
        'tared': bool(np.any(offsets != 0.0)),
        'solve_time_s': estimate.solve_time_s,
        'startup_s': startup,
        'strains': {'preset': args.strains, 'set': ladder_of(args.strains)[0].label(),
                    'dof': model.dof},
    }
    if estimate.converged:
        report.update(_shape_fields(model, estimate.result, rods, args.samples))
    if args.json:
        print(json.dumps(strict_json(report), indent=2, allow_nan=False))
    else:
        _print_estimate(report)
    return 0 if estimate.converged else 1


def _measured_sensors(args, model: RobotModel) -> np.ndarray:
    """Return the measured lengths in the model's sensor order; ValueError names what is off."""
    from .cores.estimator_core import check_plausible
    from .cores.parameters import ESTIMATOR_PARAMETERS, with_defaults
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
    for weak in report['observability']['weak']:
        print(f'weakly observable: {weak} (the prior answers it, not the data)')
    print('tip position (m): ' + ', '.join(f'{v:.5f}' for v in report['tip_position']))


def _rod_command(rods, problem: StaticsProblem, robot: str) -> np.ndarray:
    """Return the --rods values; ValueError if missing, or given to a robot without rods."""
    names = problem.rod_names
    if rods is None:
        if names:
            raise ValueError(f'--rods: required for {robot}: {len(names)} lengths in m '
                             f'({", ".join(names)})')
        return np.zeros(0)
    if not names and rods.size:
        raise ValueError(f'--rods: {robot} has no actuated rods; omit --rods')
    return rods


def _print_summary(report: dict) -> None:
    state = 'converged' if report['converged'] else 'FAILED'
    print(
        f"{state}: {report['reason']}; {report['iterations']} iterations, "
        f"residual {report['residual_norm']:.2e}, {1e3 * report['solve_time_s']:.2f} ms "
        f"(start-up {report['startup_s']:.2f} s)"
    )
    strains = report['strains']
    estimate = strains['estimated_tip_error_m']
    print(f"strains: {strains['preset']}: {strains['set']} ({strains['dof']} DOF)"
          + (f", estimated errors against full: tip {1e3 * estimate:.3f} mm, sensors "
             f"{1e3 * strains['estimated_sensor_error_m']:.3f} mm"
             if estimate is not None else ''))
    if report['converged']:
        print(f"stability: {'stable' if report['stable'] else 'UNSTABLE'} (smallest scaled "
              f"stiffness eigenvalue {report['min_stiffness_eigenvalue']:.3g})")
        for warning in report['warnings']:
            print(f'warning: {warning}')
        print('tip position (m): ' + ', '.join(f'{v:.5f}' for v in report['tip_position']))
        print(
            'rod forces (N):   '
            + ', '.join(f'{k}={v:.4f}' for k, v in report['rod_forces'].items())
        )
        print(
            'sensor strains:   '
            + ', '.join(f'{k}={v:+.4f}' for k, v in report['sensor_strains'].items())
        )


# -- inverse -------------------------------------------------------------------------------
def _inverse_parser(sub) -> None:
    """Add the ``inverse`` subcommand: rod lengths for a tip target."""
    from .inverse.statics import ORIENTATIONS, InverseOptions
    inv = sub.add_parser('inverse', help='rod lengths that put the tip at a target')
    inv.add_argument('--tip', required=True, type=_floats(3), metavar='x,y,z',
                     help='target tip position (m, base frame)')
    inv.add_argument('--orientation', type=_floats(4),
                     metavar='qx,qy,qz,qw', help='target tip orientation (unit quaternion)')
    inv.add_argument('--orientation-mode', choices=ORIENTATIONS, default='full',
                     help="with --orientation: the full orientation or the tip's direction "
                          '(its x axis) alone (default full)')
    inv.add_argument('--tip-wrench', type=_floats(6),
                     metavar='fx,fy,fz,mx,my,mz',
                     help='current tip wrench (N, N m), base-frame axes unless --tip-frame tip')
    inv.add_argument('--tip-frame', choices=('base', 'tip'), default='base')
    inv.add_argument('--gravity', type=_floats(3), metavar='gx,gy,gz',
                     help="gravity (m/s^2, base frame); default: the description's scene")
    inv.add_argument('--from', dest='start', type=_floats(), metavar='l1,...',
                     help='current rod lengths (m): the start and the reference the answer '
                          'stays close to (default: the rest lengths)')
    inv.add_argument('--robot', default=None,
                     help='robot description YAML (default: bundled two-module)')
    inv.add_argument('--set', action='append', default=[], metavar='dotted.key=value',
                     help='override a description key')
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
    tolerance = _model_spec('solver_tolerance')
    inv.add_argument('--tolerance', type=float, default=tolerance.default,
                     help=f'statics: scaled residual tolerance ({tolerance.low:g} to '
                          f'{tolerance.high:g})')
    inv.add_argument('--json', action='store_true', help='print one JSON object')


def inverse_command(args, started: float) -> int:
    """Find rod lengths for a tip target and print them; exit 1 when not reached."""
    from .inverse.statics import InverseOptions, InverseStatics
    _in_range('--tolerance', args.tolerance, _model_spec('solver_tolerance'))
    options = InverseOptions(max_rod_force=args.max_rod_force,
                             min_length_ratio=args.min_length_ratio,
                             max_length_ratio=args.max_length_ratio,
                             force_weight=args.force_weight, orientation=args.orientation_mode)
    description = load_description(args.robot or str(config_path('rdsr_two_module.yaml')),
                                   args.set)
    model = RobotModel(ladder_of(args.strains)[0].apply(description))
    gravity = description.gravity if args.gravity is None else args.gravity
    inverse = InverseStatics(model, gravity, args.tip_frame,
                             SolverOptions(tolerance=args.tolerance), options)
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
        print(json.dumps(strict_json(report), indent=2, allow_nan=False))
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


def main(argv: list[str] | None = None) -> int:
    """Run one command; exit status 0 done, 1 not converged, 2 bad input."""
    started = time.perf_counter()
    parser = build_parser()
    args = parser.parse_args(argv)
    commands = {'replay': replay_command, 'simulate-session': simulate_command,
                'calibrate': calibrate_command, 'report': report_command,
                'identify': identify_command, 'batch': batch_command}
    try:
        if args.command == 'solve':
            return solve_command(args, started)
        if args.command == 'estimate':
            return estimate_command(args, started)
        if args.command == 'inverse':
            return inverse_command(args, started)
        return commands[args.command](args)
    except (ConfigError, ValueError, BagError) as err:
        print(f'rdsr_model: error: {err}', file=sys.stderr)
        return 2
    except BrokenPipeError:     # the reader (e.g. head) went away
        sys.stderr.close()
        return 0
    except OSError as err:      # a file or folder that cannot be written or read
        print(f'rdsr_model: error: {err.filename or ""}: {err.strerror or err}', file=sys.stderr)
        return 2
