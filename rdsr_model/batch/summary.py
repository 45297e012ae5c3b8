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

"""The batch's summary over all jobs: summary.json, summary.md and summary.png."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def write_summary(out: str | Path, records: list[dict], elapsed_s: float,
                  scheduler: str) -> dict:
    """Write the summary of the job records (plan order) into OUT; return it."""
    out = Path(out)
    loads = sorted({load for r in records for load in r.get('tip_error', {})}, key=float)
    over = {}
    for load in loads:
        means = [r['tip_error'][load]['mean_mm'] for r in records
                 if load in r.get('tip_error', {})]
        sensors = [r['sensor_error'][load]['rmse_mean_mm'] for r in records
                   if load in r.get('sensor_error', {})]
        over[load] = {'jobs': len(means), 'tip_mean_mm': float(np.mean(means)),
                      'tip_worst_job_mean_mm': float(np.max(means)),
                      'sensor_rmse_mean_mm': float(np.mean(sensors)) if sensors else None}
    summary = {
        'scheduler': scheduler, 'elapsed_s': elapsed_s, 'jobs': len(records),
        'ok': sum(r['status'] == 'ok' for r in records),
        'failed': sum(r['status'] != 'ok' for r in records),
        'skipped': sum(bool(r.get('skipped')) for r in records),
        'per_load': over,
        'records': [{k: r[k] for k in ('id', 'kind', 'status', 'reason', 'seconds',
                                       'tip_error', 'sensor_error', 'identify', 'solve',
                                       'skipped')
                     if k in r} for r in records],
    }
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    (out / 'summary.md').write_text(_markdown(summary, loads))
    _plot(out / 'summary.png', summary['records'], loads)
    return summary


def _markdown(summary: dict, loads: list[str]) -> str:
    """Return the summary as Markdown tables: jobs, errors per load, identified parameters."""
    lines = [f"# Batch summary\n\n{summary['jobs']} jobs: {summary['ok']} ok, "
             f"{summary['failed']} failed, {summary['skipped']} complete before this run; "
             f"{summary['elapsed_s']:.1f} s on {summary['scheduler']}.\n",
             '| job | kind | status | s | reason |', '| --- | --- | --- | --- | --- |']
    for r in summary['records']:
        seconds = f"{r['seconds']:.1f}" if 'seconds' in r else ''
        lines.append(f"| {r['id']} | {r['kind']} | {r['status']}"
                     f"{' (skipped)' if r.get('skipped') else ''} | {seconds} | "
                     f"{r['reason']} |")
    if loads:
        lines += ['', '## Tip error mean / sensor-length rmse (mm) per load (gf)', '',
                  '| job | ' + ' | '.join(loads) + ' |', '| --- |' + ' --- |' * len(loads)]
        for r in summary['records']:
            if r.get('tip_error'):
                cells = [_cell(r, load) for load in loads]
                lines.append(f"| {r['id']} | " + ' | '.join(cells) + ' |')
        cells = [f"{row['tip_mean_mm']:.2f}" for row in summary['per_load'].values()]
        lines.append('| **all jobs** | ' + ' | '.join(cells) + ' |')
    solves = [r for r in summary['records'] if r.get('solve')]
    if solves:
        lines += ['', '## Solves (study cases)', '',
                  '| job | strains (DOF) | tip x, y, z (mm) | stable | iterations | solve (ms) |',
                  '| --- | --- | --- | --- | --- | --- |']
        for r in solves:
            p = r['solve']
            tip = ', '.join(f'{1e3 * v:.3f}' for v in p['tip_position'])
            lines.append(f"| {r['id']} | {p['strains']} ({p['dof']}) | {tip} | {p['stable']} "
                         f"| {p['iterations']} | {1e3 * p['solve_time_s']:.2f} |")
    fits = [r for r in summary['records'] if r.get('identify')]
    if fits:
        lines += ['', '## Identified parameters (95 % intervals)', '',
                  '| job | parameter | estimate | std | 95 % interval |',
                  '| --- | --- | --- | --- | --- |']
        for r in fits:
            for name, p in r['identify']['parameters'].items():
                low, high = p['interval_95']
                lines.append(f"| {r['id']} | {name} | {p['estimate']:.6g} | {p['std']:.3g} "
                             f"| {low:.6g} .. {high:.6g} |")
    return '\n'.join(lines) + '\n'


def _cell(record: dict, load: str) -> str:
    """Return one job's tip error mean / sensor rmse at one load, or a dash."""
    tip = record['tip_error'].get(load)
    sensor = record.get('sensor_error', {}).get(load)
    if tip is None:
        return '-'
    return f"{tip['mean_mm']:.2f}" + (f" / {sensor['rmse_mean_mm']:.3f}" if sensor else '')


def _plot(path: Path, records: list[dict], loads: list[str]) -> None:
    """Draw the tip and sensor errors per load over the jobs, and the fitted parameters."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fits = [(r['id'], name, p) for r in records if r.get('identify')
            for name, p in r['identify']['parameters'].items()]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    x = [float(load) for load in loads]
    for r in records:
        if r.get('tip_error'):
            axes[0].plot(x, [r['tip_error'].get(load, {}).get('mean_mm', np.nan)
                             for load in loads], 'o-', label=r['id'])
        if r.get('sensor_error'):
            axes[1].plot(x, [r['sensor_error'].get(load, {}).get('rmse_mean_mm', np.nan)
                             for load in loads], 'o-', label=r['id'])
    for ax, what in zip(axes[:2], ('tip error mean (mm)', 'sensor-length rmse, mean (mm)')):
        ax.set_xlabel('tip load (gf)')
        ax.set_ylabel(what)
        ax.grid(True, alpha=0.3)
    if 0 < len(records) <= 12 and loads:
        axes[0].legend(fontsize=7)
    for k, (job, name, p) in enumerate(fits):
        low, high = p['interval_95']
        axes[2].errorbar([p['estimate']], [k], fmt='o', capsize=3,
                         xerr=[[p['estimate'] - low], [high - p['estimate']]])
    axes[2].set_yticks(range(len(fits)),
                       [f'{job}\n{name.split(".")[-1]}' for job, name, _ in fits], fontsize=6)
    axes[2].set_xlabel('identified value, 95 % interval')
    axes[2].grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
