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


"""The progress bar of the offline tools (replay, simulated sessions, batches)."""

import io

from rdsr_model.offline.progress import Progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_bar_is_redrawn_only_when_its_figure_changes(monkeypatch):
    terminal = Terminal()
    monkeypatch.setattr('sys.stderr', terminal)
    bar = Progress('batch', 400, 'jobs', True)
    for done in range(401):
        bar.update(done, '0 failed' if done <= 300 else '1 failed')   # 301: still 75 %
    frames = terminal.getvalue().split('\r')[1:]
    assert len(frames) == 101 + 1      # each percent once, and once more for the new note
    assert frames[0] == 'batch [                         ] 0/400 jobs, 0 failed'
    assert frames[-1] == 'batch [#########################] 400/400 jobs, 1 failed\n'


def test_no_bar_unless_wanted_and_on_a_terminal(monkeypatch):
    for stream, enabled in ((Terminal(), False), (io.StringIO(), True)):
        monkeypatch.setattr('sys.stderr', stream)
        bar = Progress('replay', 10, 'messages', enabled)
        for done in range(11):
            bar.update(done)
        assert stream.getvalue() == ''
