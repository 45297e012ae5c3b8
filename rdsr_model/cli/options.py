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
What the subcommands share: argument types, option builders, range checks, the JSON writer.

The ranges are those of the node parameter table (``cores/parameters.py``): a command accepts
what the node accepts. Also here: a node's parameters from ``--params``, the ``--remap``
items and the ``--rods`` command.
"""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path

import numpy as np

from ..gvs.scene import ROD_COMPLIANCE
from ..gvs.statics import StaticsProblem
from ..gvs.strain_presets import PRESETS
from ..resources import config_path


STRAIN_TOLERANCES = ('strain_tolerance', 'strain_sensor_tolerance')
NEGATIVE_VALUES = re.compile(r'^-(\d|\.\d)[\d.eE+-]*(,[^,]*)*$')   # -9.81,0,0; -1e-3
DISTRO = dict(choices=('jazzy', 'humble'), default='jazzy',
              help='message definitions; humble writes version-8 bags')


class Parser(argparse.ArgumentParser):
    """One-line errors; a value such as -9.81,0,0 is a value, not an option."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse takes an argument for a value if it looks like a negative number; ours
        # are comma lists too (no option of ours looks like one).
        self._negative_number_matcher = NEGATIVE_VALUES

    def error(self, message):
        """Print one line (no usage) and exit 2."""
        self.exit(2, f'{self.prog}: error: {message}\n')


def floats(size: int | None = None):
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


def robot_options(parser) -> None:
    """Add the options that say which robot, command and scene: --robot, --rods, --gravity..."""
    parser.add_argument(
        '--robot', default=None, help='robot description YAML (default: bundled two-module)')
    parser.add_argument(
        '--rods', type=floats(),
        help='lengths of the actuated rods in m, comma-separated (omit for a robot without)')
    parser.add_argument('--gravity', type=floats(3), metavar='gx,gy,gz',
                        help="gravity (m/s^2, base frame); default: the description's scene")
    parser.add_argument('--set', action='append', default=[], metavar='dotted.key=value',
                        help='override a description key, e.g. '
                             'robot.links.module_1.body.density=1100')
    samples, tolerance = model_spec('backbone_samples'), model_spec('solver_tolerance')
    parser.add_argument('--samples', type=int, default=samples.default,
                        help=f'backbone samples ({samples.low:g} to {samples.high:g})')
    parser.add_argument('--tolerance', type=float, default=tolerance.default,
                        help=f'scaled residual tolerance ({tolerance.low:g} to '
                             f'{tolerance.high:g})')


def description_options(parser, set_help: str) -> None:
    """Add --robot and --set: the robot description, and a key of it overridden."""
    parser.add_argument('--robot', default=None,
                        help='robot description YAML (default: bundled two-module)')
    parser.add_argument('--set', action='append', default=[], metavar='dotted.key=value',
                        help=set_help)


def named_floats(text: str) -> dict[str, float]:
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


def strain_options(parser, custom: str, default: str | None = 'auto') -> None:
    """Add --strains and the strain tolerances, with the model node's table as the reference."""
    parser.add_argument('--strains', choices=PRESETS, default=default,
                        help='strain preset: auto (the cheapest within the strain tolerances of '
                             "full), paper (the paper's 18 DOF), full (all six strains); "
                             + custom)
    for name, what in zip(STRAIN_TOLERANCES, ('tip error', 'sensor-length error')):
        spec = model_spec(name)
        parser.add_argument(f"--{name.replace('_', '-')}", type=float, default=None,
                            metavar='M', help=f'auto: largest estimated {what} against full, m '
                            f'({spec.low:g} to {spec.high:g}; default {spec.default:g}'
                            + ('; 0: not used)' if spec.low == 0 else ')'))


def rod_compliance_option(parser) -> None:
    """Add --rod-compliance, the nodes' rod_compliance parameter (its table's help)."""
    parser.add_argument('--rod-compliance', choices=tuple(ROD_COMPLIANCE), default='auto',
                        help=model_spec('rod_compliance').description)


def strain_tolerances(args) -> dict:
    """Return the strain tolerances given on the command line, checked against the table."""
    out = {}
    for name in STRAIN_TOLERANCES:
        value = getattr(args, name, None)
        if value is not None:
            in_range(f"--{name.replace('_', '-')}", value, model_spec(name))
            out[name] = value
    return out


def model_spec(name: str, specs=None):
    """Return the parameter spec ``name`` (default, range) of the model node, or of ``specs``."""
    from ..cores.parameters import MODEL_PARAMETERS
    return next(spec for spec in specs or MODEL_PARAMETERS if spec.name == name)


def in_range(option: str, value, spec) -> None:
    """Raise ValueError unless ``value`` is within the range of the node parameter ``spec``."""
    if not spec.low <= value <= spec.high:
        raise ValueError(f'{option}: {value:g}; accepted range [{spec.low:g}, {spec.high:g}]')


def writable_file(option: str, path: str) -> None:
    """Raise ValueError unless ``path`` can be made a file: its folder exists, it is no folder."""
    target = Path(path)
    if target.is_dir():
        raise ValueError(f'{option} {path}: is a folder; expected a file name')
    if not target.parent.is_dir():
        raise ValueError(f'{option} {path}: folder {target.parent} does not exist')


def report_folder(option: str, path: str) -> None:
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


def print_json(report: dict) -> None:
    """Print a command's report as one strict JSON object (--json)."""
    print(json.dumps(strict_json(report), indent=2, allow_nan=False))


def node_parameters(args, node: str) -> dict:
    """Return a node's parameters from --params, with --strains and the strain tolerances."""
    from ..cores.parameters import NODE_PARAMETERS, load_ros_parameters
    params = load_ros_parameters(args.params or config_path('params.yaml'), node,
                                 NODE_PARAMETERS[node])
    if node == 'model_node':
        if getattr(args, 'strains', None) is not None:
            params['strains'] = args.strains
        params.update(strain_tolerances(args))
    return params


def remaps(items: list[str]) -> dict[str, str]:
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


def rod_command(rods, problem: StaticsProblem, robot: str) -> np.ndarray:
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
