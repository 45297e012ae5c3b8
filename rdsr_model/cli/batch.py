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

"""``batch``: a plan of many jobs on a Dask cluster (``rdsr_model/batch/`` schedules them)."""

from __future__ import annotations

from pathlib import Path

from ..batch.run import CONNECT_TIMEOUT_S


def add_parser(sub) -> None:
    """Add the ``batch`` subcommand."""
    bat = sub.add_parser('batch', help='run a plan of many jobs on a Dask cluster '
                                       "(pip install '.[batch]')")
    bat.add_argument('plan', metavar='PLAN.yaml')
    bat.add_argument('--out', required=True, metavar='DIR',
                     help='one folder per job, and the summary over all jobs')
    bat.add_argument('--scheduler', metavar='ADDRESS',
                     help='a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a '
                          'LocalCluster on this machine)')
    bat.add_argument('--workers', type=int, help='LocalCluster worker processes (default: '
                                                 'one per core, at most one per job)')
    bat.add_argument('--connect-timeout', type=float, default=CONNECT_TIMEOUT_S, metavar='S',
                     help='give up reaching --scheduler after this long (default '
                          f'{CONNECT_TIMEOUT_S:g} s)')
    bat.add_argument('--quiet', action='store_true', help='no progress bar')


def run(args, started: float, *, command) -> int:
    """Run a batch plan; exit 1 if a job failed. ``command(argv)`` runs each step of a job."""
    import importlib.util
    if importlib.util.find_spec('distributed') is None:
        raise ValueError("batch: needs Dask distributed: pip install '.[batch]'")
    from ..batch.run import SchedulerError, run_batch
    if not 0 < args.connect_timeout <= 3600:
        raise ValueError(f'--connect-timeout: {args.connect_timeout:g}; accepted range (0, 3600]')
    if args.workers is not None and args.scheduler:
        raise ValueError('--workers: sizes the embedded LocalCluster; not with --scheduler')
    try:
        summary = run_batch(args.plan, args.out, command=command, scheduler=args.scheduler,
                            workers=args.workers, progress=not args.quiet,
                            timeout=args.connect_timeout)
    except SchedulerError as err:
        raise ValueError(str(err))
    print(f"{summary['jobs']} jobs: {summary['ok']} ok ({summary['skipped']} complete before), "
          f"{summary['failed']} failed; {summary['elapsed_s']:.1f} s")
    for record in summary['records']:
        if record['status'] != 'ok':
            print(f"  failed: {record['id']}: {record['reason']}")
    for load, row in summary['per_load'].items():
        print(f"  {load:>5} gf: tip error mean {row['tip_mean_mm']:.2f} mm over "
              f"{row['jobs']} jobs (worst job {row['tip_worst_job_mean_mm']:.2f} mm)")
    print(f'summary written to {Path(args.out) / "summary.md"}')
    return 1 if summary['failed'] else 0
