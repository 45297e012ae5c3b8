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

"""``reference``: the references generated from the code's own tables (Markdown)."""

from __future__ import annotations

from pathlib import Path

WHAT = ('robot-description', 'ros-interface')


def add_parser(sub) -> None:
    """Add the ``reference`` subcommand."""
    cmd = sub.add_parser('reference', help='print a reference generated from the code: the '
                                           'robot-description keys, or the topics and node '
                                           'parameters (Markdown)')
    cmd.add_argument('what', choices=WHAT,
                     help='robot-description: every key, its unit, range, default and meaning; '
                          'ros-interface: every topic (type, QoS, frame) and node parameter')
    cmd.add_argument('--out', metavar='FILE', help='write it to FILE instead')


def run(args, started: float) -> int:
    """Print or write the reference."""
    from ..offline.reference import REFERENCES
    text = REFERENCES[args.what]()
    if args.out:
        Path(args.out).write_text(text)
        print(f'{args.what} reference written to {args.out}')
    else:
        print(text, end='')
    return 0
