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

"""``calibrate``: the PSS calibration fitted to a session's calibration phase."""

from __future__ import annotations

from .options import DISTRO, node_parameters, remaps, strain_options


def add_parser(sub) -> None:
    """Add the ``calibrate`` subcommand."""
    cal = sub.add_parser('calibrate', help='fit the PSS calibration from a calibration phase')
    cal.add_argument('bag')
    cal.add_argument('--out', required=True, help='calibration YAML to write')
    cal.add_argument('--params', help='ROS parameter YAML (default: the bundled params.yaml)')
    cal.add_argument('--remap', action='append', default=[], metavar='OLD:=NEW',
                     help="rename a recorded topic to a live name, as replay's --remap")
    strain_options(cal, 'custom: the *_order parameters; default full: the calibration is '
                   'fitted to the most faithful model, offline time is cheap', default='full')
    cal.add_argument('--distro', **DISTRO)


def run(args, started: float) -> int:
    """Fit the PSS calibration from a calibration phase."""
    from ..offline.calibration_fit import calibrate
    fit = calibrate(args.bag, args.out, distro=args.distro,
                    voltages_topic=node_parameters(args, 'sensor_node')['voltages_topic'],
                    model_parameters=node_parameters(args, 'model_node'), strains=args.strains,
                    remap=remaps(args.remap))
    gap = max(v['paper_estimate_max_gap_mm'] for v in fit.values())
    print('sensor  gain     offset    R^2')
    for name, v in fit.items():
        print(f"{name:<6} {v['gain']:8.4f} {v['offset']:+9.5f} {v['r_squared']:.5f}")
    print(f'the paper\'s rod-length/3 estimate differs from the model\'s sensor length by up to '
          f'{gap:.3f} mm over the calibration phase (it assumes a uniform stretch: all rods move '
          'together, but a hanging body stretches under its own weight, most near the base)')
    print(f'wrote {args.out}')
    return 0
