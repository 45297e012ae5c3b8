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
import sys

import numpy as np

from .description import DescriptionError, load_description
from .model import RobotModel, matrix_to_quaternion
from .resources import config_path
from .scene import Scene
from .sensors import sensor_lengths, sensor_strains
from .shape import ShapeSampler, pose_rows
from .solver import SolverOptions, StaticsSolver
from .statics import StaticsProblem


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f'{self.prog}: error: {message}\n')


def _floats(size: int, name: str):
    def parse(text: str) -> np.ndarray:
        try:
            values = np.array([float(v) for v in text.split(',')])
        except ValueError:
            raise argparse.ArgumentTypeError(
                f'{name}: expected {size} comma-separated numbers, got {text!r}'
            )
        if values.size != size or not np.all(np.isfinite(values)):
            raise argparse.ArgumentTypeError(
                f'{name}: expected {size} finite comma-separated numbers, got {text!r}'
            )
        return values

    return parse


def _rod_list(text: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in text.split(',')])
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'--rods: expected comma-separated lengths in m, got {text!r}'
        )
    return values


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog='rdsr_model', description='GVS statics of rod-driven soft robots.')
    sub = parser.add_subparsers(dest='command', required=True, parser_class=_Parser)
    solve = sub.add_parser('solve', help='solve the statics for one rod-length command')
    solve.add_argument(
        '--robot', default=None, help='robot description YAML (default: bundled two-module)'
    )
    solve.add_argument(
        '--rods', required=True, type=_rod_list, help='rod lengths in m, comma-separated'
    )
    solve.add_argument(
        '--tip-wrench',
        type=_floats(6, '--tip-wrench'),
        metavar='fx,fy,fz,mx,my,mz',
        help='tip wrench (N, N m), base-frame axes unless --tip-frame tip',
    )
    solve.add_argument('--tip-frame', choices=('base', 'tip'), default='base')
    solve.add_argument(
        '--gravity',
        type=_floats(3, '--gravity'),
        metavar='gx,gy,gz',
        help="gravity (m/s^2, base frame); default: the description's scene",
    )
    solve.add_argument(
        '--set',
        action='append',
        default=[],
        metavar='dotted.key=value',
        help='override a description key, e.g. robot.links.module_1.body.density=1100',
    )
    solve.add_argument('--samples', type=int, default=34, help='backbone samples (>= 2)')
    solve.add_argument('--tolerance', type=float, default=SolverOptions.tolerance)
    solve.add_argument('--json', action='store_true', help='print one JSON object')
    solve.add_argument('--plot', metavar='PNG', help='draw the backbone with the sensors marked')
    return parser


def solve_command(args) -> int:
    robot = args.robot or str(config_path('rdsr_two_module.yaml'))
    description = load_description(robot, args.set)
    model = RobotModel(description)
    scene = Scene.from_description(
        description, tip_wrench=args.tip_wrench, tip_frame=args.tip_frame
    )
    if args.gravity is not None:
        scene = scene.with_changes(gravity=args.gravity)
    problem = StaticsProblem(model, scene)
    solver = StaticsSolver(problem, SolverOptions(tolerance=args.tolerance))
    result = solver.solve(args.rods)
    report = {
        'converged': result.converged,
        'reason': result.reason,
        'iterations': result.iterations,
        'residual_norm': result.residual_norm,
        'residual_norm_unscaled': result.residual_norm_unscaled,
        'condition': result.condition,
        'solve_time_s': result.solve_time_s,
        'continuation_steps': result.continuation_steps,
    }
    if result.converged:
        q = result.q
        samples, tip = ShapeSampler(model, args.samples).poses(q)
        lengths = sensor_lengths(model, q)
        strains = sensor_strains(model, q)
        report.update(
            {
                'tip_position': tip[:3, 3].tolist(),
                'tip_orientation': matrix_to_quaternion(tip[:3, :3]).tolist(),
                'rod_forces': dict(
                    zip([rod.name for rod in model.rods], result.rod_forces.tolist())
                ),
                'sensor_lengths': dict(zip([s.name for s in model.sensors], lengths.tolist())),
                'sensor_strains': dict(zip([s.name for s in model.sensors], strains.tolist())),
                'backbone': pose_rows(samples).tolist(),
                'q': dict(zip(model.coordinate_names(), q.tolist())),
            }
        )
        if args.plot:
            from .plotting import plot_backbone

            plot_backbone(model, q, args.plot)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        _print_summary(report)
    return 0 if result.converged else 1


def _print_summary(report: dict) -> None:
    state = 'converged' if report['converged'] else 'FAILED'
    print(
        f"{state}: {report['reason']}; {report['iterations']} iterations, "
        f"residual {report['residual_norm']:.2e}, {1e3 * report['solve_time_s']:.2f} ms"
    )
    if report['converged']:
        print('tip position (m): ' + ', '.join(f'{v:.5f}' for v in report['tip_position']))
        print(
            'rod forces (N):   '
            + ', '.join(f'{k}={v:.4f}' for k, v in report['rod_forces'].items())
        )
        print(
            'sensor strains:   '
            + ', '.join(f'{k}={v:+.4f}' for k, v in report['sensor_strains'].items())
        )


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == 'solve':
            if args.samples < 2:
                parser.error(f'--samples: {args.samples}; accepted range [2, ...)')
            return solve_command(args)
    except (DescriptionError, ValueError) as err:
        print(f'rdsr_model: error: {err}', file=sys.stderr)
        return 2
    return 2
