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

"""``solve``: the statics of one rod-length command, on a strain field chosen or selected."""

from __future__ import annotations

import time

import numpy as np

from ..gvs.checks import ValidityCheck, stability
from ..gvs.description import load_description
from ..gvs.model import RobotModel
from ..gvs.sampling import ShapeSampler, pose_rows, sensor_lengths, strains_of
from ..gvs.scene import ROD_COMPLIANCE, Scene
from ..gvs.solver import SolverOptions, StaticsSolver
from ..gvs.statics import StaticsProblem
from ..gvs.strain_presets import ladder_of
from ..gvs.strain_selection import StrainSelector
from ..maths.rotations import matrix_to_quaternion
from ..resources import config_path
from .options import (STRAIN_TOLERANCES, floats, in_range, model_spec, print_json, robot_options,
                      rod_command, rod_compliance_option, strain_options, strain_tolerances,
                      writable_file)


def add_parser(sub) -> None:
    """Add the ``solve`` subcommand."""
    solve = sub.add_parser('solve', help='solve the statics for one rod-length command')
    robot_options(solve)
    solve.add_argument(
        '--tip-wrench',
        type=floats(6),
        metavar='fx,fy,fz,mx,my,mz',
        help='tip wrench (N, N m), base-frame axes unless --tip-frame tip',
    )
    solve.add_argument('--tip-frame', choices=('base', 'tip'), default='base')
    rod_compliance_option(solve)
    strain_options(solve, "custom: the description's own strains")
    solve.add_argument('--json', action='store_true', help='print one JSON object')
    solve.add_argument('--plot', metavar='PNG', help='draw the backbone with the sensors marked')


def run(args, started: float) -> int:
    """Solve one command and print the result; ``started`` is the command's start time."""
    in_range('--samples', args.samples, model_spec('backbone_samples'))
    in_range('--tolerance', args.tolerance, model_spec('solver_tolerance'))
    if args.plot:
        writable_file('--plot', args.plot)
    given = strain_tolerances(args)
    tolerances = [given.get(name, model_spec(name).default) for name in STRAIN_TOLERANCES]
    robot = args.robot or str(config_path('rdsr_two_module.yaml'))
    description = load_description(robot, args.set)
    scene = Scene.from_description(description)
    if args.gravity is not None:
        scene = scene.with_changes(gravity=args.gravity)
    scene = scene.with_changes(rod_compliance=ROD_COMPLIANCE[args.rod_compliance])
    selector = StrainSelector(description, scene, SolverOptions(tolerance=args.tolerance),
                              ladder_of(args.strains), *tolerances)
    frame = args.tip_frame if args.tip_wrench is not None else None
    problem = selector.rung(0).solver(frame, args.tip_wrench).problem
    rods = rod_command(args.rods, problem, description.name)
    # Build every rung and load the compiled kernels, so that solve_time_s is the solve's own.
    for k in range(len(selector.ladder)):
        rung = selector.rung(k)
        StaticsSolver(StaticsProblem(rung.model, problem.scene)).warm_up()
    startup = time.perf_counter() - started
    begun = time.perf_counter()
    selection = selector.solve(rods, frame, args.tip_wrench)
    result, model = selection.result, selector.rung(selection.rung).model
    elapsed = time.perf_counter() - begun
    effect = selection.compliance_effect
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
        'effects': {'gravity': scene.has_gravity, 'tip_wrench': frame is not None,
                    'rod_stiffness': scene.rod_stiffness,
                    'rod_actuation': bool(result.problem.active_index.size),
                    'rod_compliance': bool(result.problem.rod_compliance),
                    'rod_compliance_tip_effect_m': effect},
        'strains': {'preset': args.strains, 'set': selection.strains.label(), 'dof': model.dof,
                    'estimated_tip_error_m': estimate and estimate.tip,
                    'estimated_sensor_error_m': estimate and estimate.sensors,
                    'tolerance_m': selector.tolerance,
                    'sensor_tolerance_m': selector.sensor_tolerance,
                    'decision_time_s': selection.decision_time_s},
    }
    if result.converged:
        report.update(shape_fields(model, result, rods, args.samples))
        beyond = selector.beyond_tolerance(estimate)
        if beyond:
            report['warnings'].insert(0, beyond)
        stretch = selector.rods.warning(result.problem)
        if stretch:
            report['warnings'].insert(0, stretch)
        if args.plot:
            from ..offline.plotting import plot_backbone

            plot_backbone(model, result.q, args.plot)
    if args.json:
        print_json(report)
    else:
        _print_summary(report)
    return 0 if result.converged else 1


def shape_fields(model: RobotModel, result, rods: np.ndarray, samples: int) -> dict:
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
        'warnings': ValidityCheck(model).warnings(q, result.rod_forces, result.condition),
    }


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
    effects = report['effects']
    effect = effects['rod_compliance_tip_effect_m']
    springs = effects['rod_compliance']
    print('rods: ' + ('free (none actuated)' if not effects['rod_actuation']
                      else 'axial springs' if springs else 'inextensible')
          + (f" (their stretch {'moves' if springs else 'would move'} the tip {1e3 * effect:.3f}"
             ' mm)' if effect is not None else ''))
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
