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
The command line assembled: the registry of subcommands, their parser, one runner, ``main``.

``run_command(argv)`` parses one argument list and runs its command, returning the exit status
and never raising SystemExit; ``main`` and every step of a batch job go through it.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time

from ..batch.run import CONNECT_TIMEOUT_S
from ..gvs.yaml_config import ConfigError
from ..offline.bag_io import BagError
from ..resources import package_version
from . import (batch, calibrate, estimate, identify, inverse, reference, replay, report,
               simulate, solve)
from .options import Parser


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every subcommand."""
    parser = Parser(prog='rdsr_model', description='GVS statics of rod-driven soft robots.')
    parser.add_argument('--version', action='version', version=f'rdsr_model {package_version()}')
    sub = parser.add_subparsers(dest='command', required=True, parser_class=Parser)
    for add_parser, _ in COMMANDS.values():
        add_parser(sub)
    return parser


def run_command(argv: list[str]) -> int:
    """
    Run one command line; return its exit status: 0 done, 1 not converged, 2 bad input.

    Raises no SystemExit: argparse's exit (``--help`` 0; a bad argument 2, after its one-line
    message on stderr) is returned as the status.
    """
    started = time.perf_counter()
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:      # argparse has printed its help or its one-line error
        return stop.code if isinstance(stop.code, int) else 0 if stop.code is None else 2
    try:
        return COMMANDS[args.command][1](args, started)
    except (ConfigError, ValueError, BagError) as err:
        print(f'rdsr_model: error: {err}', file=sys.stderr)
        return 2
    except BrokenPipeError:     # the reader (e.g. head) went away
        sys.stderr.close()
        return 0
    except OSError as err:      # a file or folder that cannot be written or read
        print(f'rdsr_model: error: {err.filename or ""}: {err.strerror or err}', file=sys.stderr)
        return 2


def main(argv: list[str] | None = None) -> int:
    """Run one command (default: this process's arguments); exit status as ``run_command``."""
    return run_command(sys.argv[1:] if argv is None else argv)


def run_batch(plan_path, out, *, scheduler: str | None = None, workers: int | None = None,
              progress: bool = True, execute=None, timeout: float = CONNECT_TIMEOUT_S) -> dict:
    """
    Run a batch plan with these commands as its jobs' steps; write and return the summary.

    ``batch.run.run_batch`` with ``run_command``: a Dask scheduler address (default an embedded
    LocalCluster of ``workers`` processes), a progress bar, and the scheduler's connect timeout.
    ``execute(job, out)``, if given, runs each whole job instead (returning its record).
    """
    from ..batch.run import run_batch
    return run_batch(plan_path, out, command=run_command, scheduler=scheduler, workers=workers,
                     progress=progress, execute=execute, timeout=timeout)


def run_job(job: dict, out: str) -> dict:
    """Run one job of a plan here with these commands as its steps (``batch.jobs.run_job``)."""
    from ..batch.jobs import run_job
    return run_job(job, out, run_command)


# name -> (add its parser to the subparsers, run it on the parsed options and the start time:
# the exit status), in the order of the help. The batch command is handed run_command for its
# jobs' steps: the batch layer imports no CLI.
COMMANDS = {
    'solve': (solve.add_parser, solve.run),
    'estimate': (estimate.add_parser, estimate.run),
    'replay': (replay.add_parser, replay.run),
    'simulate-session': (simulate.add_parser, simulate.run),
    'calibrate': (calibrate.add_parser, calibrate.run),
    'identify': (identify.add_parser, identify.run),
    'report': (report.add_parser, report.run),
    'inverse': (inverse.add_parser, inverse.run),
    'batch': (batch.add_parser, functools.partial(batch.run, command=run_command)),
    'reference': (reference.add_parser, reference.run),
}
