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

"""``report``: the evaluation report of a replayed bag; what replay --report shares of it."""

from __future__ import annotations

from ..gvs.description import load_description
from ..resources import config_path
from .options import DISTRO, node_parameters, report_folder

STRAIN_COMPARISON = ('paper', 'full', 'auto')     # the presets a report compares


def add_parser(sub) -> None:
    """Add the ``report`` subcommand."""
    rpt = sub.add_parser('report', help='write the evaluation report of a replayed bag')
    rpt.add_argument('bag')
    rpt.add_argument('--out', required=True, metavar='DIR')
    rpt.add_argument('--params', help='ROS parameter YAML: the robot the bag was replayed with '
                                      '(default: the bundled params.yaml)')
    rpt.add_argument('--distro', **DISTRO)


def report_options(args) -> dict:
    """Return what the report needs of the model node's parameters (robot, input names, bounds)."""
    params = node_parameters(args, 'model_node')
    path = params['robot_description'] or config_path('rdsr_two_module.yaml')
    return dict(body_length=load_description(path).length,
                inputs={'rod_lengths': params['rod_lengths_topic'],
                        'tip_wrench': params['tip_wrench_topic']},
                max_tip_force=params['max_tip_force'], model_parameters=params,
                presets=STRAIN_COMPARISON)


def print_report(summary: dict, folder: str) -> None:
    """Print the report's tip errors, predicted and sensed, and where it went."""
    for key, what in (('tip_error', 'tip error'), ('sensed_tip_error', 'sensed tip error')):
        for load, row in summary[key].items():
            print(f"  {load:>5} gf: {what} mean {row['mean_mm']:.2f} mm "
                  f"({row['mean_percent_of_length']:.2f} % of length), max {row['max_mm']:.2f} mm")
    print(f'report written to {folder}')


def run(args, started: float) -> int:
    """Write the evaluation report of a replayed bag."""
    from ..offline.report import write_report
    report_folder('--out', args.out)
    summary = write_report(args.bag, args.out, distro=args.distro, **report_options(args))
    for note in summary['missing']:     # (replay --report leaves them to the replay's notes)
        print(f'note: {note}')
    print_report(summary, args.out)
    return 0
