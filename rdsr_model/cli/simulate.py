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

"""``simulate-session``: a simulated recording session, as a bag."""

from __future__ import annotations

from .options import DISTRO


def add_parser(sub) -> None:
    """Add the ``simulate-session`` subcommand."""
    sim = sub.add_parser('simulate-session', help='make a simulated recording session bag')
    sim.add_argument('--out', required=True, help='the bag to write')
    sim.add_argument('--configurations', type=int, default=10,
                     help='random bent configurations, each under 4 tip loads (default 10; '
                          'about 0.1 s each)')
    sim.add_argument('--seed', type=int, default=0,
                     help='seed of the configurations, calibration and noise (default 0)')
    sim.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    sim.add_argument('--distro', **DISTRO)
    sim.add_argument('--overwrite', action='store_true')
    sim.add_argument('--quiet', action='store_true', help='no progress bar')


def run(args, started: float) -> int:
    """Write a simulated recording session."""
    from ..offline.session import SessionOptions, simulate_session
    if not 1 <= args.configurations <= 100000:
        raise ValueError(f'--configurations: {args.configurations}; accepted range [1, 100000]')
    if args.seed < 0:
        raise ValueError(f'--seed: {args.seed}; accepted: 0 or more')
    summary = simulate_session(args.out, SessionOptions(configurations=args.configurations,
                                                        seed=args.seed),
                               distro=args.distro, storage=args.storage, overwrite=args.overwrite,
                               progress=not args.quiet)
    print(f"wrote {args.out}: {len(summary['commands'])} commands "
          f"({args.configurations} configurations x 4 loads, plus the calibration phase)")
    return 0
