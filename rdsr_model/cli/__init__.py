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
The command line: ``python -m rdsr_model <command> ...``, one module a subcommand.

Each command module (``solve``, ``estimate``, ``inverse``, ``identify``, ``replay``,
``calibrate``, ``simulate``, ``report``, ``batch``) has ``add_parser(sub)``, which adds its
subparser, and ``run(args, started)``, which runs it on the parsed options and returns the exit
status: 0 done, 1 not converged or failed, 2 bad input. ``options`` holds what they share
(argument types, option builders, range checks, the strict-JSON writer); ``commands`` the
registry of the commands, the parser, ``run_command`` (one argument list parsed and run: its
exit status, never SystemExit) and ``main``.

The package may import every layer but ``nodes``: ``maths``, ``gvs``, ``inverse``, ``cores``,
``offline``, ``batch`` and ``resources``; none of them imports it. The batch layer reaches the
commands only through ``run_command``, which the batch command's ``run`` is given by the registry
and hands on (as ``run_batch`` does, the batch run for Python callers).
"""

from .commands import build_parser, main, run_batch, run_command, run_job

__all__ = ['build_parser', 'main', 'run_batch', 'run_command', 'run_job']
