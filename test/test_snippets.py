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
Every runnable snippet of the README and the docs runs (those after a ``<!-- run -->`` line).

Each runs in an empty directory, so its paths must work from anywhere: Python blocks with this
interpreter, shell blocks with bash, the venv's commands (``.venv/bin/...``) as this
interpreter's. The README's ``ros2 bag record`` line holds every input a replay reads.
"""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from support import CONFIG

ROOT = CONFIG.parent
PAGES = [ROOT / 'README.md', *sorted((ROOT / 'doc').rglob('*.md'))]
SNIPPET = re.compile(r'^<!-- run -->\n```(python|bash)\n(.*?)^```$', re.M | re.S)


def snippets():
    return [pytest.param(kind, code, id=f'{page.relative_to(ROOT)}:{n}')
            for page in PAGES
            for n, (kind, code) in enumerate(SNIPPET.findall(page.read_text()))]


def test_the_pages_have_runnable_snippets():
    assert len(snippets()) >= 4


@pytest.mark.slow
@pytest.mark.parametrize('kind, code', snippets())
def test_a_snippet_runs_from_any_directory(kind, code, tmp_path):
    if kind == 'python':
        command = [sys.executable, '-c', code]
    else:
        command = ['bash', '-euo', 'pipefail', '-c',
                   code.replace('.venv/bin/', str(Path(sys.executable).parent) + '/')]
    run = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]


def test_the_readme_records_every_input_a_replay_reads():
    from rdsr_model.cores.topics import TOPICS
    from rdsr_model.offline.replay import ABSENT, ESTIMATOR_INPUTS, OPTIONAL

    line = next(line for line in (ROOT / 'README.md').read_text().splitlines()
                if line.startswith('ros2 bag record '))
    recorded = set(line.split()[3:])
    inputs = {'rod_lengths', *ABSENT, *OPTIONAL, *ESTIMATOR_INPUTS.values()}
    assert recorded == {TOPICS[name].fully_qualified for name in inputs}
