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
The evaluation report of a replayed bag, as the paper's Figs. 5, 7 and 8 and eq. (19).

Tip error: model tip_pose against each tip/ground_truth of its command (a ground truth belongs
to the command in force at its stamp), per load; the sensed shape's (tip_pose/estimated, the
estimator's model at its estimated load, stamped with each measurement) against the ground
truth of the command in force at its stamp nearest it in time. Sensor
error: pss_lengths/error (measured - predicted) per sensor and load, and the RMSE, absolute
and relative to the measured length (eq. 19). Loads are read from the tip_wrench in force
at each command, in gram-force. Force error: tip_wrench/estimated (the estimator's) against
the tip_wrench in force, per axis and load, where both are in the same frame.
"""

from __future__ import annotations

import bisect
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from ..cores import messages as msgs
from ..cores.model_core import ModelCore
from ..cores.parameters import MODEL_PARAMETERS, with_defaults
from ..cores.topics import TOPICS, resolve
from ..maths.units import GRAM_FORCE
from .bag_io import BagError, BagReader
from .replay import offline

NEEDED = ('tip_pose', 'pss_lengths/predicted')
OPTIONAL = {'tip/ground_truth': 'no tip errors',
            'pss_lengths/error': 'no sensor errors (the bag has no DAQ samples)',
            'tip_wrench': 'every command counted at 0 gf',
            'session/phase': 'every command reported, the calibration phase included',
            'tip_pose/estimated': 'no sensed-shape tip errors (no tip-load estimates)'}


def collect(bag: str | Path, distro: str = 'jazzy', phase: str | None = 'evaluation',
            inputs: dict[str, str] | None = None,
            max_tip_force: float = math.inf) -> dict:
    """
    Gather per-command tip and sensor errors from a replayed bag.

    Sensor values are kept by name: the sensor node leaves implausible channels out of its
    errors. ``inputs`` gives the names the model read its commands and loads from (default: the
    topic table's); a load the model would refuse (not finite, or a force beyond
    ``max_tip_force``) and a message with a stamp that does not fit are skipped, as the cores
    skip them. ``missing`` lists, once each, the optional topics the bag lacks and their cost.
    """
    roles = {TOPICS[key].fully_qualified: key for key in (
        'tip_pose', 'tip/ground_truth', 'pss_lengths/predicted', 'pss_lengths/error',
        'session/phase', 'tip_wrench', 'rod_lengths', 'tip_wrench/estimated',
        'tip_pose/estimated')}
    for key, name in (inputs or {}).items():
        roles = {t: r for t, r in roles.items() if r != key}
        roles[resolve(name)] = key
    names_of = {r: t for t, r in roles.items()}
    tips, sensed, truths, predicted, errors, loads, forces = {}, {}, {}, {}, {}, {}, []
    load, active, names = 0.0, phase is None, {}
    known = ('', np.zeros(3))       # the tip load in force: frame, force (N)
    with BagReader(bag, distro) as reader:
        reader.require({names_of[key]: TOPICS[key].msgtype for key in NEEDED})
        present = {roles[t] for t in reader.topics if t in roles}
        reader.require({names_of[key]: TOPICS[key].msgtype for key in OPTIONAL if key in present})
        missing = [f'no {names_of[key]}: {cost}' for key, cost in OPTIONAL.items()
                   if key not in present]
        active = active or 'session/phase' not in present
        for message in reader.messages():
            topic = roles.get(message.topic)
            if topic is None:
                continue
            if topic == 'session/phase':
                active = reader.deserialize(message).data == phase
                continue
            msg = reader.deserialize(message)
            try:
                stamp = msgs.stamp_ns(msg)
            except ValueError:
                continue
            if topic == 'tip_wrench':
                frame, wrench = msgs.read_wrench(msg)
                force = wrench[:3]
                if np.all(np.isfinite(force)) and np.linalg.norm(force) <= max_tip_force:
                    load = float(np.linalg.norm(force) / GRAM_FORCE)
                    known = (frame, force)
            elif not active:
                continue
            elif topic == 'rod_lengths':
                loads[stamp] = 10.0 * round(load / 10.0)
            elif topic == 'tip_pose':
                tips[stamp] = msgs.read_pose(msg.pose)[:3, 3]
            elif topic == 'tip_pose/estimated':
                sensed[stamp] = msgs.read_pose(msg.pose.pose)[:3, 3]
            elif topic == 'tip/ground_truth':
                truths[stamp] = np.array([msg.point.x, msg.point.y, msg.point.z])
            elif topic == 'tip_wrench/estimated':
                frame, wrench = msgs.read_wrench(msg)
                if frame == known[0]:
                    forces.append((10.0 * round(load / 10.0), wrench[:3] - known[1]))
            else:
                by_name = dict(zip(*msgs.read_joint_positions(msg)))
                (predicted if topic == 'pss_lengths/predicted' else errors)[stamp] = by_name
                names.update(dict.fromkeys(by_name))
    return {'tips': tips, 'sensed_tips': sensed, 'truths': truths, 'predicted': predicted,
            'errors': errors, 'loads': loads, 'sensor_names': list(names), 'missing': missing,
            'force_errors': forces}


def summarize(data: dict, body_length: float) -> dict:
    """
    Numbers of the report: tip error per load, sensor RMSE per sensor and load (eq. 19).

    ``body_length`` (m) is the robot's straight length, which tip errors are relative to.
    """
    by_load_tip = _tip_errors(data, data['tips'])
    by_load_sensed = _tip_errors(data, data['sensed_tips'], held=True)
    names = data['sensor_names']
    by_load_sensor = defaultdict(lambda: {name: [] for name in names})   # (error, measured)
    for stamp, error in data['errors'].items():
        if stamp in data['predicted'] and stamp in data['loads']:
            pairs = by_load_sensor[data['loads'][stamp]]
            for name, value in error.items():
                if name in data['predicted'][stamp]:
                    pairs[name].append((value, data['predicted'][stamp][name] + value))
    tip = _tip_rows(by_load_tip, body_length)
    sensors = {}
    for load, per_sensor in sorted(by_load_sensor.items()):
        row = {'n': max(len(pairs) for pairs in per_sensor.values()), 'n_per_sensor': {},
               'rmse_mm': {}, 'rmse_percent': {}, 'mean_abs_error_mm': {}}
        for name, pairs in per_sensor.items():
            error, measured = (np.array(v) for v in zip(*pairs)) if pairs else ([], [])
            row['n_per_sensor'][name] = len(pairs)
            # A channel without a plausible sample has no error to report: None in JSON.
            row['rmse_mm'][name] = float(1e3 * np.sqrt(np.mean(error**2))) if pairs else None
            row['rmse_percent'][name] = (float(1e2 * np.sqrt(np.mean((error / measured) ** 2)))
                                         if pairs else None)
            row['mean_abs_error_mm'][name] = (float(1e3 * np.abs(error).mean()) if pairs
                                              else None)
        sensors[f'{load:g}'] = row
    if not tip and not sensors:
        raise BagError('nothing to report: no command with a ground truth or a sensor error')
    by_load_force = defaultdict(list)
    for load, error in data.get('force_errors', []):
        by_load_force[load].append(error)
    force = {}
    for load, values in sorted(by_load_force.items()):
        e = np.array(values)
        force[f'{load:g}'] = {'n': int(len(e)),
                              'rmse_n': dict(zip('xyz', np.sqrt(np.mean(e**2, axis=0)).tolist())),
                              'mean_n': dict(zip('xyz', e.mean(axis=0).tolist())),
                              'max_norm_n': float(np.linalg.norm(e, axis=1).max())}
    return {'tip_error': tip, 'sensed_tip_error': _tip_rows(by_load_sensed, body_length),
            'sensor_error': sensors, 'force_error': force,
            'missing': data.get('missing', []), 'body_length_m': body_length,
            '_raw': {'tip': {k: v for k, v in by_load_tip.items()},
                     'sensed_tip': dict(by_load_sensed),
                     'force': {k: np.array(v) for k, v in by_load_force.items()},
                     'sensor': {k: {name: [e for e, _ in pairs] for name, pairs in v.items()}
                                for k, v in by_load_sensor.items()}}}


def _tip_errors(data: dict, tips: dict, held: bool = False) -> dict[float, list[float]]:
    """
    Return per load the distances (m) of tips to the ground truth of their command.

    A ground truth belongs to the command in force at its stamp (the last at or before it):
    a session's truth has its command's stamp, a live camera's its own. Model tips (stamped
    with their command) are compared with each truth of their command; ``held``, sensed tips
    (stamped with their measurement, several per command) with the truth of the command in
    force at their stamp nearest them in time.
    """
    commands = sorted(data['loads'])

    def in_force(stamp: int) -> int | None:
        i = bisect.bisect_right(commands, stamp) - 1
        return commands[i] if i >= 0 else None

    truths_of = defaultdict(list)           # command stamp: the stamps of its truths, in order
    for stamp in sorted(data['truths']):
        command = in_force(stamp)
        if command is not None:
            truths_of[command].append(stamp)
    by_load = defaultdict(list)
    for stamp, tip in tips.items():
        command = in_force(stamp) if held else stamp
        truths = truths_of.get(command)
        if not truths or command not in data['loads']:
            continue
        if held:
            truths = [min(truths, key=lambda truth: abs(truth - stamp))]
        by_load[data['loads'][command]].extend(
            np.linalg.norm(tip - data['truths'][truth]) for truth in truths)
    return by_load


def _tip_rows(by_load: dict, body_length: float) -> dict:
    """Return per load (gf, as text) the count, mean, median and max (mm) of tip errors."""
    rows = {}
    for load, values in sorted(by_load.items()):
        v = 1e3 * np.array(values)
        rows[f'{load:g}'] = {'n': int(v.size), 'mean_mm': float(v.mean()),
                             'median_mm': float(np.median(v)), 'max_mm': float(v.max()),
                             'mean_percent_of_length': float(v.mean() / (1e3 * body_length)
                                                             * 100)}
    return rows


def compare_presets(bag: str | Path, data: dict, model_parameters: dict | None,
                    distro: str = 'jazzy', presets: tuple[str, ...] = ('paper', 'full', 'auto')
                    ) -> dict:
    """
    Tip and sensor errors of each strain preset on the commands and loads of a bag.

    Each preset's model core is driven with the bag's commands and loads, as the replay drives
    it; its tips are compared with the ground truth and its predicted sensor lengths with the
    measured ones (the replay's predicted plus error), per load, over the commands of ``data``
    (from ``collect``).
    """
    params = with_defaults(MODEL_PARAMETERS, offline(model_parameters))
    inputs = {resolve(params['rod_lengths_topic']): 'on_rod_lengths',
              resolve(params['tip_wrench_topic']): 'on_tip_wrench'}
    measured = {stamp: {name: data['predicted'][stamp][name] + value
                        for name, value in error.items() if name in data['predicted'][stamp]}
                for stamp, error in data['errors'].items() if stamp in data['predicted']}
    out = {}
    with BagReader(bag, distro) as reader:
        factory = msgs.MessageFactory.for_typestore(reader.typestore)
        for preset in presets:
            tips, predicted = {}, {}

            def publish(topic, msg, tips=tips, predicted=predicted):
                if topic == 'tip_pose':
                    tips[msgs.stamp_ns(msg)] = msgs.read_pose(msg.pose)[:3, 3]
                elif topic == 'pss_lengths/predicted':
                    predicted[msgs.stamp_ns(msg)] = dict(zip(*msgs.read_joint_positions(msg)))

            core = ModelCore(factory, publish, dict(params, strains=preset))
            for message in reader.messages():
                handler = inputs.get(message.topic)
                if handler is not None:
                    getattr(core, handler)(reader.deserialize(message))
            out[preset] = _preset_errors(data, tips, predicted, measured)
    return out


def _preset_errors(data: dict, tips: dict, predicted: dict, measured: dict) -> dict:
    """Return per load: tip error mean and max (mm), sensor RMSE over all sensors (mm)."""
    tip, sensor = _tip_errors(data, tips), defaultdict(list)
    for stamp, load in data['loads'].items():
        if stamp in predicted and stamp in measured:
            sensor[load] += [measured[stamp][n] - predicted[stamp][n] for n in measured[stamp]]
    rows = {}
    for load in sorted(set(tip) | set(sensor)):
        t, e = 1e3 * np.array(tip[load]), 1e3 * np.array(sensor[load])
        rows[f'{load:g}'] = {
            'tip_mean_mm': float(t.mean()) if t.size else None,
            'tip_max_mm': float(t.max()) if t.size else None,
            'sensor_rmse_mm': float(np.sqrt(np.mean(e**2))) if e.size else None}
    return rows


def write_report(bag: str | Path, out_dir: str | Path, body_length: float,
                 distro: str = 'jazzy', inputs: dict[str, str] | None = None,
                 max_tip_force: float = math.inf, model_parameters: dict | None = None,
                 presets: tuple[str, ...] = ()) -> dict:
    """
    Write the PNG figures, summary.json and summary.md of a replayed bag (see ``collect``).

    With ``presets``, also each strain preset's errors on the bag (``compare_presets``), run
    with ``model_parameters``.
    """
    out = Path(out_dir)
    data = collect(bag, distro, inputs=inputs, max_tip_force=max_tip_force)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(data, body_length)
    if presets:
        summary['strain_presets'] = compare_presets(bag, data, model_parameters, distro, presets)
    raw = summary.pop('_raw')
    names = data['sensor_names']
    _figures(out, raw, summary, names)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    (out / 'summary.md').write_text(_markdown(summary, names))
    return summary


def _figures(out: Path, raw: dict, summary: dict, names: list[str]) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    loads = sorted(raw['tip'])
    if loads:
        fig, ax = plt.subplots(figsize=(6, 4))
        sensed = [k for k in loads if k in raw['sensed_tip']]
        width = 0.35 if sensed else 0.5
        ax.boxplot([1e3 * np.array(raw['tip'][k]) for k in loads], widths=width,
                   positions=np.arange(len(loads)) - (width / 2 if sensed else 0.0),
                   patch_artist=True, boxprops={'facecolor': 'white'},
                   label='predicted (tip_pose)' if sensed else None)
        if sensed:
            ax.boxplot([1e3 * np.array(raw['sensed_tip'][k]) for k in sensed], widths=width,
                       positions=[loads.index(k) + width / 2 for k in sensed], patch_artist=True,
                       boxprops={'facecolor': 'C1'}, medianprops={'color': 'k'},
                       label='sensed (tip_pose/estimated)')
            ax.legend()
        ax.set_xticks(range(len(loads)), [f'{k:g} gf' for k in loads])
        ax.set_ylabel('tip position error (mm)')
        mm = 1e3 * summary['body_length_m']
        right = ax.secondary_yaxis('right',
                                   functions=(lambda e: e / mm * 100, lambda p: p * mm / 100))
        right.set_ylabel(f'% of body length ({mm:g} mm)')
        ax.set_title('Tip position error per load (cf. Fig. 5)')
        fig.tight_layout()
        fig.savefig(out / 'tip_error.png', dpi=120)
        plt.close(fig)
    if raw['force']:
        loads = sorted(raw['force'])
        fig, ax = plt.subplots(figsize=(7, 4))
        width = 0.8 / 3
        for j, axis in enumerate('xyz'):
            ax.boxplot([raw['force'][k][:, j] for k in loads], widths=0.8 * width,
                       positions=np.arange(len(loads)) + (j - 1) * width, patch_artist=True,
                       boxprops={'facecolor': f'C{j}'}, medianprops={'color': 'k'},
                       showfliers=False, label=f'f{axis}')
        ax.set_xticks(range(len(loads)), [f'{k:g} gf' for k in loads])
        ax.axhline(0.0, color='0.5', lw=0.8)
        ax.set_ylabel('estimated - known tip force (N)')
        ax.set_title('Tip-force estimate error per axis and load (base axes)')
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / 'force_error.png', dpi=120)
        plt.close(fig)
    if raw['sensor']:
        heaviest = max(raw['sensor'])
        fig, ax = plt.subplots(figsize=(9, 4))
        ax.boxplot([1e3 * np.array(raw['sensor'][heaviest][n]) for n in names])
        ax.set_xticks(range(1, len(names) + 1), names)
        ax.set_ylabel('sensor length error (mm)')
        ax.set_title(f'Sensor length error, measured - predicted, {heaviest:g} gf (cf. Fig. 7)')
        fig.tight_layout()
        fig.savefig(out / 'sensor_error.png', dpi=120)
        plt.close(fig)
        fig, ax = plt.subplots(figsize=(9, 4))
        loads = sorted(summary['sensor_error'])
        width = 0.8 / len(loads)
        for j, load in enumerate(loads):
            values = [summary['sensor_error'][load]['rmse_percent'][n] for n in names]
            values = [np.nan if v is None else v for v in values]
            ax.bar(np.arange(len(names)) + j * width, values, width, label=f'{load} gf')
        ax.set_xticks(np.arange(len(names)) + 0.4 - width / 2, names)
        ax.set_ylabel('RMSE (% of measured length, eq. 19)')
        ax.set_title('Sensor RMSE per load (cf. Fig. 8)')
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / 'sensor_rmse.png', dpi=120)
        plt.close(fig)


def _preset_cell(row: dict) -> str:
    if row.get('tip_mean_mm') is None:
        return 'n/a'
    sensor = row.get('sensor_rmse_mm')
    return (f"{row['tip_mean_mm']:.2f} / {row['tip_max_mm']:.2f}"
            + (f', sensors {sensor:.3f}' if sensor is not None else ''))


def _tip_table(summary: dict, key: str) -> list[str]:
    """Return the markdown table of a summary's tip errors per load (``tip_error``...)."""
    return ['| load (gf) | n | mean (mm) | median (mm) | max (mm) | mean (% of '
            f"{1e3 * summary['body_length_m']:g} mm) |", '|---|---|---|---|---|---|'] + [
        f"| {load} | {row['n']} | {row['mean_mm']:.2f} | {row['median_mm']:.2f} | "
        f"{row['max_mm']:.2f} | {row['mean_percent_of_length']:.2f} |"
        for load, row in summary[key].items()]


def _markdown(summary: dict, names: list[str]) -> str:
    lines = ['# Evaluation report', '', '## Tip position error (Fig. 5)', '']
    lines += _tip_table(summary, 'tip_error')
    if summary.get('sensed_tip_error'):
        lines += ['', '## Sensed-shape tip position error', '',
                  'tip_pose/estimated (the model at the estimated tip load, one per '
                  'measurement) against the ground truth of the command in force.', '']
        lines += _tip_table(summary, 'sensed_tip_error')
    lines += ['', '## Sensor RMSE, eq. (19) (Fig. 8)', '',
              '| sensor | ' + ' | '.join(f'{k} gf (mm, %)' for k in summary['sensor_error'])
              + ' |',
              '|---|' + '---|' * len(summary['sensor_error'])]
    for name in names:
        cells = [f"{row['rmse_mm'][name]:.2f}, {row['rmse_percent'][name]:.2f}"
                 if row['rmse_mm'][name] is not None else 'no plausible sample'
                 for row in summary['sensor_error'].values()]
        lines.append(f'| {name} | ' + ' | '.join(cells) + ' |')
    if summary.get('force_error'):
        lines += ['', '## Tip-force estimate error', '',
                  'tip_wrench/estimated against the tip_wrench in force, base axes: RMSE per axis '
                  '(N), mean (bias) per axis (N), and the largest error norm.', '',
                  '| load (gf) | n | RMSE x / y / z (N) | mean x / y / z (N) | max norm (N) |',
                  '|---|---|---|---|---|']
        for load, row in summary['force_error'].items():
            rmse = ' / '.join(f"{row['rmse_n'][a]:.3f}" for a in 'xyz')
            mean = ' / '.join(f"{row['mean_n'][a]:+.3f}" for a in 'xyz')
            lines.append(f"| {load} | {row['n']} | {rmse} | {mean} | {row['max_norm_n']:.3f} |")
    if summary.get('strain_presets'):
        lines += ['', '## Strain presets on this session', '',
                  'Each preset replayed on the same commands and loads: tip error against the '
                  'ground truth, mean / max (mm), and the sensor RMSE over all sensors (mm).', '',
                  '| preset | ' + ' | '.join(f'{load} gf' for load in summary['tip_error'])
                  + ' |', '|---|' + '---|' * len(summary['tip_error'])]
        for preset, rows in summary['strain_presets'].items():
            cells = [_preset_cell(rows.get(load, {})) for load in summary['tip_error']]
            lines.append(f'| {preset} | ' + ' | '.join(cells) + ' |')
    if summary.get('missing'):
        lines += ['', '## Not in the bag', ''] + [f'- {note}' for note in summary['missing']]
    lines += ['', 'Figures: tip_error.png, sensor_error.png, sensor_rmse.png'
              + (', force_error.png' if summary.get('force_error') else '') + '.', '']
    return '\n'.join(lines)
