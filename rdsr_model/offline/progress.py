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


"""A one-line progress bar on stderr, for the long offline work (replay, sessions, batches)."""

from __future__ import annotations

import sys

WIDTH = 25      # characters of the bar


class Progress:
    """
    ``label [#####    ] done/total unit, note`` on one stderr line, drawn only on a terminal.

    It is redrawn when the shown percentage or the note changes, and ends its line when done.
    """

    def __init__(self, label: str, total: int, unit: str, enabled: bool):
        self.label, self.unit = label, unit
        self.total = max(total, 1)
        self.enabled = enabled and sys.stderr.isatty()
        self._shown: tuple[int, str] | None = None

    def update(self, done: int, note: str = '') -> None:
        """Show ``done`` of the total, with ``note`` after it (e.g. '2 failed')."""
        percent = 100 * done // self.total
        if not self.enabled or self._shown == (percent, note):
            return
        self._shown = (percent, note)
        bar = '#' * (WIDTH * done // self.total)
        tail = f', {note}' if note else ''
        sys.stderr.write(f'\r{self.label} [{bar:<{WIDTH}}] {done}/{self.total} {self.unit}{tail}')
        if done >= self.total:
            sys.stderr.write('\n')
        sys.stderr.flush()
