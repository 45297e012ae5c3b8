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
Identification data and output: a recorded session or a table in, a description overlay out.

A session bag (``simulate-session`` or a real recording) gives one observation per rod command
outside the calibration phase: the command, the tip load in force, the mean ground-truth tip
and, with a PSS calibration, the mean DAQ sample read as sensor lengths. A table (CSV) gives
one per load of a free-rod rig (the paper's Table I): the load in gf, hanging along -z, and
the tip's x and z in mm (y not measured). The fit is written back as the robot description
with the fitted values in, and the estimates in its header comment.
"""

from __future__ import annotations

import csv
import io
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import yaml

from ..cores import messages as msgs
from ..cores.parameters import TIP_LOAD
from ..cores.pss_calibration import load_calibration
from ..cores.topics import TOPICS
from ..inverse.identification import Fit, Observation, Parameter, with_values
from ..gvs.model import RobotModel
from ..maths.units import GRAM_FORCE
from ..resources import config_path
from .bag_io import BagError, BagReader

TABLE_COLUMNS = {'measured': ('X_m', 'Z_m'), 'model': ('X_e', 'Z_e')}
TABLE_REACH_MM = 1e4    # |X|, |Z| at most: a tip 10 m from its base is no soft robot's
# The heaviest plausible load (gf): the largest tip force any node can be set to accept.
TABLE_MAX_LOAD_GF = next(s.high for s in TIP_LOAD if s.name == 'max_tip_force') / GRAM_FORCE
SKIPPED_PHASE = 'calibration'


def table_robot(path: str | Path) -> str | None:
    """
    Return the robot description a table names in a ``# robot: FILE`` comment, or None.

    FILE is found beside the table, else among the bundled configurations.
    """
    try:
        lines = Path(path).read_text().splitlines()
    except (OSError, UnicodeDecodeError):
        return None         # read_table says why
    for line in lines:
        text = line.strip()
        if text.startswith('#') and text[1:].strip().startswith('robot:'):
            name = text[1:].strip()[len('robot:'):].strip()
            if not name:
                return None
            beside = Path(path).parent / name
            return str(beside if beside.is_file() else config_path(Path(name).name))
    return None


def read_table(path: str | Path, column: str = 'measured') -> list[Observation]:
    """
    Return the observations of a Table-I CSV (load_gf and X, Z columns in mm; # comments).

    ``column`` 'measured' fits X_m, Z_m; 'model' the paper's model column X_e, Z_e. The load
    hangs from the tip: (0, 0, -load g) N in base axes. ValueError names the row and column
    (and the range, for an implausible value: a tip beyond ``TABLE_REACH_MM``, a load beyond
    ``TABLE_MAX_LOAD_GF``).
    """
    if column not in TABLE_COLUMNS:
        raise ValueError(f'--column: {column!r}; accepted: {", ".join(TABLE_COLUMNS)}')
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f'{path}: cannot read ({getattr(err, "strerror", None) or err})')
    lines = [line for line in text.splitlines() if line.strip() and not line.lstrip()
             .startswith('#')]
    rows = list(csv.DictReader(io.StringIO('\n'.join(lines))))
    x_key, z_key = TABLE_COLUMNS[column]
    needed = ('load_gf', x_key, z_key)
    plausible = {'load_gf': (0.0, TABLE_MAX_LOAD_GF, 'gf'),
                 x_key: (-TABLE_REACH_MM, TABLE_REACH_MM, 'mm'),
                 z_key: (-TABLE_REACH_MM, TABLE_REACH_MM, 'mm')}
    header = list(rows[0]) if rows else []
    missing = [k for k in needed if k not in header]
    if not rows or missing:
        raise ValueError(f'{path}: expected a CSV with columns {", ".join(needed)} (mm, gf) and '
                         f'at least one row; missing {missing or "rows"}')
    out = []
    for i, row in enumerate(rows):
        values = {}
        for key in needed:
            try:
                values[key] = float(row[key])
            except (TypeError, ValueError):
                values[key] = math.nan
            if not math.isfinite(values[key]):
                raise ValueError(f'{path}: row {i + 1}, {key}: {row[key]!r} is not a number')
        if values['load_gf'] < 0.0:
            raise ValueError(f'{path}: row {i + 1}, load_gf: {values["load_gf"]} must be >= 0')
        for key, (low, high, unit) in plausible.items():
            if not low <= values[key] <= high:
                raise ValueError(f'{path}: row {i + 1}, {key}: {values[key]:g} {unit} outside '
                                 f'the plausible range [{low:g}, {high:g}] {unit}')
        out.append(Observation(
            rods=np.zeros(0),
            tip_wrench=np.array([0.0, 0.0, -values['load_gf'] * GRAM_FORCE, 0.0, 0.0, 0.0]),
            tip=1e-3 * np.array([values[x_key], math.nan, values[z_key]]),
            load_gf=values['load_gf']))
    return out


def read_session(bag: str | Path, model: RobotModel, calibration: str | Path | None = None,
                 distro: str = 'jazzy') -> list[Observation]:
    """
    Return one observation per rod command of a session bag, the calibration phase skipped.

    The tip is the mean of the ground-truth points and, with ``calibration``, the sensors the
    mean of the DAQ samples received while the command held, read as lengths through it.
    BagError if a topic the fit needs is missing.
    """
    topics = {TOPICS[name].fully_qualified: name
              for name in ('rod_lengths', 'tip_wrench', 'tip/ground_truth', 'session/phase')}
    if calibration is not None:
        topics[TOPICS['daq/voltages'].fully_qualified] = 'daq/voltages'
        calib = load_calibration(calibration)
        order = [calib.names.index(s.name) if s.name in calib.names else None
                 for s in model.sensors]
    names = [rod.name for rod in model.rods]
    seen: dict[str, list] = {name: [] for name in topics.values()}
    with BagReader(bag, distro) as reader:
        reader.require({name: TOPICS[key].msgtype for name, key in topics.items()
                        if key != 'session/phase'})
        for message in reader.messages():
            kind = topics.get(message.topic)
            if kind is not None:
                seen[kind].append((message.timestamp, reader.deserialize(message)))
    # Each command holds until the next; the phase and the load in force are the last ones
    # logged at or before it (a session logs them at the command's own time).
    commands = sorted(seen['rod_lengths'], key=lambda item: item[0])
    starts = np.array([stamp for stamp, _ in commands] + [np.iinfo(np.int64).max])
    points = [{'rods': None, 'wrench': np.zeros(6), 'tips': [], 'volts': [], 'phase': None}
              for _ in commands]
    for i, (stamp, msg) in enumerate(commands):
        try:
            points[i]['rods'] = msgs.values_by_name(msg, names)
        except ValueError as err:
            raise BagError(f'{bag}: rod_lengths at {stamp} ns: {err}')
    for kind, key, read in (('session/phase', 'phase', lambda m: m.data),
                            ('tip_wrench', 'wrench', lambda m: msgs.read_wrench(m)[1])):
        items = sorted(seen[kind], key=lambda item: item[0])
        stamps = np.array([stamp for stamp, _ in items], dtype=np.int64)
        for point, stamp in zip(points, starts):
            j = int(np.searchsorted(stamps, stamp, side='right')) - 1
            if j >= 0:
                point[key] = read(items[j][1])

    def point_of(msg):
        return [msg.point.x, msg.point.y, msg.point.z]

    for kind, key, read in (('tip/ground_truth', 'tips', point_of),
                            ('daq/voltages', 'volts', msgs.read_floats)):
        for stamp, msg in seen.get(kind, []):
            i = int(np.searchsorted(starts, stamp, side='right')) - 1
            if 0 <= i < len(points):
                points[i][key].append(read(msg))
    points = [point for point in points if point['phase'] != SKIPPED_PHASE]
    out = []
    for point in points:
        tip = (np.mean(point['tips'], axis=0) if point['tips'] else np.full(3, math.nan))
        sensors = None
        if calibration is not None and point['volts']:
            lengths = calib.lengths(np.mean(point['volts'], axis=0))
            sensors = np.array([lengths[k] if k is not None else math.nan for k in order])
        if np.all(np.isnan(tip)) and sensors is None:
            continue
        out.append(Observation(rods=point['rods'], tip_wrench=point['wrench'], tip=tip,
                               sensors=sensors,
                               load_gf=round(float(np.linalg.norm(point['wrench'][:3]))
                                             / GRAM_FORCE, 6)))
    if not out:
        raise BagError(f'{bag}: no rod command with a ground-truth tip outside the '
                       f'{SKIPPED_PHASE!r} phase')
    return out


def set_arguments(parameters: list[Parameter], values) -> list[str]:
    """Return the ``--set`` arguments that give a description the fitted values."""
    return [f'{key}={float(value):.9g}' for parameter, value in zip(parameters, values)
            for key in parameter.keys]


def write_overlay(out: str | Path, data: dict, parameters: list[Parameter], fit: Fit,
                  source: str) -> None:
    """
    Write the description with the fitted values in, atomically (a temporary file, renamed).

    The header comment holds the estimates, their 95 % intervals and the fit's residuals; the
    document itself is a description every ``--robot`` and the model node accept.
    """
    fitted = with_values(data, parameters, fit.values)
    lines = [f'# Robot description with parameters identified from {source}',
             f'# by `python -m rdsr_model identify` ({fit.reason}, {fit.iterations} iterations;',
             f'# noise {fit.noise}, whitened rms {fit.noise_scale:.4g}).',
             '# estimate, standard error, 95 % interval:']
    for name, value, std, (low, high) in zip(fit.names, fit.values, fit.std, fit.interval):
        if name in fit.unidentifiable:
            lines.append(f'#   {name} = {value:.6g} (unidentifiable: not moved)')
        else:
            lines.append(f'#   {name} = {value:.6g} +- {std:.3g} [{low:.6g}, {high:.6g}]')
    for i in range(len(fit.names)):
        for j in range(i + 1, len(fit.names)):
            if math.isfinite(fit.correlation[i, j]):
                lines.append(f'#   correlation {fit.names[i]} / {fit.names[j]}: '
                             f'{fit.correlation[i, j]:+.3f}')
    lines.append(f'# tip rms {1e3 * fit.tip_rms_m:.3f} mm'
                 + (f', sensor rms {1e3 * fit.sensor_rms_m:.4f} mm'
                    if math.isfinite(fit.sensor_rms_m) else ''))
    document = yaml.safe_dump(fitted, sort_keys=False, default_flow_style=None)
    text = '\n'.join(lines) + '\n' + document
    target = Path(out)
    handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=f'.{target.name}.')
    try:
        with os.fdopen(handle, 'w') as stream:
            stream.write(text)
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
