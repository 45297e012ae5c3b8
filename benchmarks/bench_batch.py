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
Batch throughput: replays of the sample session, serial against a LocalCluster.

The serial baseline runs the same jobs one after another in this process (warm: the kernels
compiled once), through the same ``run_job`` the workers run. The batch runs them on a
LocalCluster of ``--workers`` processes. Printed: jobs per second both ways and their ratio,
the time per job, the data moved per job (the task sent, the record returned, the bag read
and the folder written on the shared storage) and an estimate of cluster scaling from those.

``python benchmarks/bench_batch.py [--jobs 8] [--workers 2] [--report]``
"""

from __future__ import annotations

import os

for _var in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_var, '1')     # as Dask sets them for its workers: a fair baseline

import argparse  # noqa: E402
import pickle  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import yaml  # noqa: E402

from rdsr_model.batch.plan import load_plan  # noqa: E402
from rdsr_model.cli import run_batch, run_job  # noqa: E402

SAMPLE = Path(__file__).resolve().parent.parent / 'data' / 'sample_session'


def size_of(path: Path) -> int:
    """Return the bytes of the files under ``path``."""
    return sum(p.stat().st_size for p in path.rglob('*') if p.is_file())


def main() -> None:
    """Time the plan serially and on the cluster; print the table and the scaling estimate."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--jobs', type=int, default=8)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--report', action='store_true', help='replays with the report')
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix='bench_batch_'))
    plan = work / 'plan.yaml'
    plan.write_text(yaml.safe_dump({'jobs': [
        {'kind': 'replay', 'name': f'r{k}', 'bag': str(SAMPLE), 'report': args.report}
        for k in range(args.jobs)]}))
    jobs = load_plan(plan)['jobs']
    run_job(dict(jobs[0], id='warm-up'), str(work / 'serial'))     # compile the kernels
    started = time.perf_counter()
    serial = [run_job(job, str(work / 'serial')) for job in jobs]
    serial_s = time.perf_counter() - started
    begun = time.perf_counter()
    summary = run_batch(plan, work / 'batch', workers=args.workers, progress=False)
    batch_s = time.perf_counter() - begun
    assert summary['ok'] == args.jobs, summary['records']
    per_job = statistics.median(r['seconds'] for r in serial)
    on_workers = statistics.median(r['seconds'] for r in summary['records'])
    task = len(pickle.dumps((jobs[0], str(work / 'batch'))))
    record = len(pickle.dumps(serial[0]))          # what a worker returns
    bag = size_of(SAMPLE)
    written = size_of(work / 'batch' / 'jobs' / jobs[0]['id'])
    print(f'{args.jobs} replays of {SAMPLE.name} ({"with" if args.report else "no"} report)')
    print(f'serial (one process, warm): {serial_s:7.2f} s  {args.jobs / serial_s:.3f} jobs/s  '
          f'median job {per_job:.2f} s')
    print(f'LocalCluster, {args.workers} workers: {batch_s:7.2f} s  {args.jobs / batch_s:.3f} '
          f'jobs/s  median job {on_workers:.2f} s (cluster start and worker imports included)')
    print(f'ratio batch / serial jobs/s: {serial_s / batch_s:.2f}')
    print(f'data per job: task {task} B to the worker, record {record} B back; on the shared '
          f'storage {bag / 1e6:.2f} MB read, {written / 1e6:.2f} MB written')
    overhead = batch_s - args.jobs * on_workers / args.workers
    print(f'fixed cost of the batch (start, imports, summary): {overhead:.1f} s')
    for bandwidth in (100e6, 1e9):
        limit = bandwidth * on_workers / (bag + written)
        print(f'scaling: W workers do W / {on_workers:.2f} s jobs/s until the storage bound: '
              f'{bandwidth / 1e6:.0f} MB/s shared storage carries {limit:.0f} workers')
    print(f'per task the scheduler costs ~1 ms against {on_workers:.1f} s of work: it is not '
          f'the bound below ~{on_workers / 1e-3:.0f} workers')
    shutil.rmtree(work)


if __name__ == '__main__':
    main()
