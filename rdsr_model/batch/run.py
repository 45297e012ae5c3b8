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
The scheduling: a plan's jobs as tasks on a Dask cluster, an embedded one by default.

Without a scheduler address a ``LocalCluster`` of worker processes (one thread each: the jobs
hold the GIL) is started on 127.0.0.1; with one, that cluster is used as it is. Completed jobs
are skipped, so a rerun resumes. A job whose worker dies is run again up to the plan's
``retries`` times (on an embedded cluster; a remote scheduler applies its own
``distributed.scheduler.allowed-failures``), then recorded as failed. Dask is imported here,
lazily: only when a batch runs.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import os
import shutil
import time
from pathlib import Path

from ..offline.progress import Progress
from .jobs import RECORD, complete, folders, run_job
from .plan import PlanError, load_plan
from .summary import write_summary

CONNECT_TIMEOUT_S = 10.0


class SchedulerError(RuntimeError):
    """The scheduler address cannot be reached (the message is one line naming it)."""


def run_batch(plan_path: str | Path, out: str | Path, *, command=None,
              scheduler: str | None = None, workers: int | None = None, progress: bool = True,
              execute=None, timeout: float = CONNECT_TIMEOUT_S) -> dict:
    """
    Run the plan's jobs not yet complete into OUT; write and return the summary.

    ``command(argv)`` runs one step of a job and returns its exit status, raising nothing for
    bad input: the CLI's ``run_command`` (this layer imports no CLI), a module-level function,
    sent to the workers by reference. ``execute(job, out)`` runs one job on a worker and
    returns its record (default: ``run_job`` with ``command``).
    """
    if execute is None:
        if command is None:
            raise TypeError('run_batch: give command (e.g. rdsr_model.cli.run_command) or '
                            'execute')
        execute = functools.partial(run_job, command=command)
    plan = load_plan(plan_path)
    if workers is not None and not 1 <= workers <= 1024:
        raise PlanError(f'--workers: {workers}; accepted range [1, 1024]')
    out = Path(out)
    where = folders(out)
    for folder in where.values():
        folder.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(where['scratch'])     # what a killed run left half-written
    where['scratch'].mkdir()
    records, todo = {}, []
    for job in plan['jobs']:
        done = complete(out, job['id'])
        if done is not None and done.get('steps') is not None:
            records[job['id']] = dict(done, skipped=True)
        else:
            todo.append(job)
    started = time.perf_counter()
    if todo:
        with _client(scheduler, workers or min(len(todo), os.cpu_count() or 1),
                     plan['retries'], timeout) as client:
            records.update(_run(client, todo, out, plan['retries'], execute, progress))
    elapsed = time.perf_counter() - started
    ordered = [records[job['id']] for job in plan['jobs']]
    return write_summary(out, ordered, elapsed, scheduler or 'local')


def _run(client, todo: list[dict], out: Path, retries: int, execute, progress: bool) -> dict:
    """
    Run one task per job and collect the records as they complete.

    No more tasks are out than the cluster has threads: a task waiting on a worker would be
    counted as lost, too, when that worker dies running another job.
    """
    from distributed import as_completed
    bar = Progress('batch', len(todo), 'jobs', progress)
    pending, running, records, failed = list(todo), {}, {}, 0
    finished = as_completed()

    def submit_more():
        slots = max(1, sum(client.nthreads().values()))
        while pending and len(running) < slots:
            job = pending.pop(0)
            future = client.submit(execute, job, str(out), key=f"rdsr-{job['id']}", pure=False)
            running[future] = job
            finished.add(future)

    bar.update(0, '0 failed')
    submit_more()
    for future in finished:
        job = running.pop(future)
        try:
            record = future.result()
        except Exception as err:    # the worker died past the retries, or execute raised
            record = _lost(out, job, err, retries)
        future.release()            # not recomputed when its worker is lost later
        failed += record['status'] != 'ok'
        records[job['id']] = record
        bar.update(len(records), f'{failed} failed')
        submit_more()
    return records


def _lost(out: Path, job: dict, err: Exception, retries: int) -> dict:
    """Record a job no worker could finish as failed, with the reason."""
    reason = ' '.join(str(err).split()) or type(err).__name__
    if type(err).__name__ == 'KilledWorker':
        reason = f'its worker died {retries + 1} times (retries {retries}): {reason}'
    record = {'id': job['id'], 'kind': job['kind'], 'fields': job['fields'], 'steps': [],
              'status': 'failed', 'reason': reason}
    folder = folders(out)['failed'] / job['id']
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    (folder / RECORD).write_text(json.dumps(record, indent=2))
    return record


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int, retries: int, timeout: float):
    """Yield a Dask client: of the cluster at ``scheduler``, or of an embedded LocalCluster."""
    import dask
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as err:
            raise SchedulerError(f'--scheduler {scheduler}: cannot reach the scheduler '
                                 f"({' '.join(str(err).split())[:200]})") from None
        with client:
            yield client
        return
    with dask.config.set({'distributed.scheduler.allowed-failures': retries}):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host='127.0.0.1', dashboard_address=None,
                               silence_logs=logging.ERROR)
    with cluster, Client(cluster) as client:
        yield client
