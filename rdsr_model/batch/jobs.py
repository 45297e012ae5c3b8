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
One job, run where a worker is: its CLI commands into a scratch folder, then one rename.

The job's folder appears complete or not at all: the commands write into ``.scratch/``, the
record ``job.json`` is written last, and the scratch folder is renamed to ``jobs/<id>``. A
job that fails is renamed to ``failed/<id>`` with its reason, and is run again next time.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import threading
import time
import uuid
from pathlib import Path

RECORD = 'job.json'
_STDOUT = threading.Lock()      # sys.stdout is one per process: one job's command at a time


def folders(out: str | Path) -> dict[str, Path]:
    """Return the batch's folders: complete jobs, failed jobs and scratch."""
    out = Path(out)
    return {'jobs': out / 'jobs', 'failed': out / 'failed', 'scratch': out / '.scratch'}


def complete(out: str | Path, job_id: str) -> dict | None:
    """Return the record of a completed job, or None if it has not completed."""
    record = folders(out)['jobs'] / job_id / RECORD
    try:
        return json.loads(record.read_text())
    except (OSError, ValueError):
        return None


def run_job(job: dict, out: str, command) -> dict:
    """
    Run the job's commands; return its record (also written as its folder's job.json).

    ``command(argv)`` runs one command line and returns its exit status: the CLI's
    ``run_command``, handed in (this layer imports no CLI).
    """
    where = folders(out)
    scratch = where['scratch'] / f"{job['id']}-{uuid.uuid4().hex[:8]}"
    scratch.mkdir(parents=True)
    final = where['jobs'] / job['id']
    record = {'id': job['id'], 'kind': job['kind'], 'fields': job['fields'], 'steps': [],
              'status': 'ok', 'reason': '', 'host': os.uname().nodename}
    started = time.perf_counter()
    for k, template in enumerate(job['steps']):
        argv = [a.replace('{job}', str(scratch)) for a in template]
        stdout, stderr = io.StringIO(), io.StringIO()
        begun = time.perf_counter()
        with _STDOUT, contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            try:
                status = command(argv)
            except (Exception, SystemExit) as err:  # a bug, not bad input: the batch goes on
                # (SystemExit too: a step that exits must not take its worker with it)
                status = 3
                print(f'{type(err).__name__}: {err}', file=stderr)
        name = f'{k}-{argv[0]}'
        (scratch / f'{name}.out').write_text(stdout.getvalue())
        (scratch / f'{name}.err').write_text(stderr.getvalue())
        record['steps'].append({'command': [a.replace('{job}', str(final)) for a in template],
                                'exit': status, 'seconds': time.perf_counter() - begun})
        if status != 0:
            lines = [line for line in (stderr.getvalue() + stdout.getvalue()).splitlines()
                     if line.strip()]
            record['status'] = 'failed'
            record['reason'] = (f'{argv[0]} exited {status}: '
                                + (lines[-1] if lines else 'no message'))
            break
        if argv[0] == 'identify':
            record['identify'] = _identify_results(stdout.getvalue())
        if argv[0] == 'solve':
            record['solve'] = _solve_results(stdout.getvalue())
    record['seconds'] = time.perf_counter() - started
    if record['status'] == 'ok':
        record.update(_report_results(scratch / 'report' / 'summary.json'))
    _commit(scratch, where['failed' if record['status'] == 'failed' else 'jobs'] / job['id'],
            record)
    if record['status'] == 'ok':
        shutil.rmtree(where['failed'] / job['id'], ignore_errors=True)
    return record


def _commit(scratch: Path, final: Path, record: dict) -> None:
    """Write the record last, then rename the scratch folder into place (atomically)."""
    (scratch / RECORD).write_text(json.dumps(record, indent=2, allow_nan=False))
    final.parent.mkdir(parents=True, exist_ok=True)
    if final.exists():          # an earlier failure of this job, or a lost race: replaced
        shutil.rmtree(final)
    os.rename(scratch, final)


def _identify_results(text: str) -> dict:
    """Return what the summary needs of identify's JSON: estimates, intervals, rms."""
    report = json.loads(text)
    return {'converged': report['converged'], 'iterations': report['iterations'],
            'observations': report['observations'], 'tip_rms_m': report['tip_rms_m'],
            'sensor_rms_m': report['sensor_rms_m'],
            'parameters': {name: {k: row[k] for k in ('estimate', 'std', 'interval_95',
                                                      'identifiable')}
                           for name, row in report['parameters'].items()}}


def _solve_results(text: str) -> dict:
    """Return what the summary needs of solve's JSON: the tip, the strains, stability, time."""
    report = json.loads(text)
    return {'tip_position': report['tip_position'], 'strains': report['strains']['set'],
            'dof': report['strains']['dof'], 'stable': report['stable'],
            'solve_time_s': report['solve_time_s'], 'iterations': report['iterations']}


def _report_results(path: Path) -> dict:
    """Return the tip and sensor errors per load of a report's summary.json (none: {})."""
    try:
        summary = json.loads(path.read_text())
    except OSError:
        return {}
    tip = {load: {k: row[k] for k in ('n', 'mean_mm', 'max_mm')}
           for load, row in summary['tip_error'].items()}
    sensor = {}
    for load, row in summary['sensor_error'].items():
        values = list(row['rmse_mm'].values())
        sensor[load] = {'n': row['n'], 'rmse_mean_mm': sum(values) / len(values),
                        'rmse_max_mm': max(values)}
    return {'tip_error': tip, 'sensor_error': sensor}
