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

"""``replay``: a recorded bag through the node cores into a new bag (and the report)."""

from __future__ import annotations

from .options import DISTRO, node_parameters, remaps, report_folder, strain_options
from .report import print_report, report_options

SHOWN_REJECTIONS = 10   # rejected inputs listed by replay


def add_parser(sub) -> None:
    """Add the ``replay`` subcommand."""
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
    strain_options(rep, "custom: the *_order parameters; default: the parameters' strains",
                   default=None)
    rep.add_argument('--calibration', help='PSS calibration YAML for the sensor core')
    rep.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    rep.add_argument('--distro', **DISTRO)
    rep.add_argument('--overwrite', action='store_true')
    rep.add_argument('--skip-corrupt', action='store_true',
                     help='replay what can be read of a damaged bag; skipped messages are counted')
    rep.add_argument('--no-estimator', action='store_true',
                     help='do not run the tip-load estimator on the measured sensor lengths')
    rep.add_argument('--quiet', action='store_true', help='no progress bar')


def run(args, started: float) -> int:
    """Replay a bag through the node cores (and write the report)."""
    from ..offline.replay import replay
    from ..offline.report import write_report
    if args.report:
        report_folder('--report', args.report)
    remap = remaps(args.remap)
    sensor = node_parameters(args, 'sensor_node')
    estimator = None if args.no_estimator else node_parameters(args, 'estimator_node')
    if args.calibration:
        sensor['calibration'] = args.calibration
        if estimator is not None:
            estimator['calibration'] = args.calibration     # its tare, if it records one
    report = replay(args.in_bag, args.out, distro=args.distro, storage=args.storage, remap=remap,
                    ignore=args.ignore, model_parameters=node_parameters(args, 'model_node'),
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
        summary = write_report(args.out, args.report, distro=args.distro, **report_options(args))
        print_report(summary, args.report)
    return 0
