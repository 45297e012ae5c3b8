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

"""The documentation site builds with warnings as errors, and its references cover the code."""

import importlib.util
import subprocess
import sys

import pytest

from support import CONFIG

ROOT = CONFIG.parent


@pytest.mark.slow
def test_the_docs_build_without_warnings_and_the_references_are_whole(tmp_path):
    if importlib.util.find_spec('sphinx') is None:
        pytest.skip('sphinx is not installed (pip install .[docs])')
    out = tmp_path / 'html'
    run = subprocess.run([sys.executable, '-m', 'sphinx', '-W', '-q', '-b', 'html',
                          str(ROOT / 'doc'), str(out)], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    import rdsr_model
    from rdsr_model.cli.commands import COMMANDS
    from rdsr_model.cores.parameters import NODE_PARAMETERS
    from rdsr_model.cores.topics import TOPICS

    api = (out / 'reference' / 'generated' / 'api.html').read_text()
    assert all(f'id="rdsr_model.{module}.{name}"' in api
               for name, module in rdsr_model._API.items())
    cli = (out / 'reference' / 'cli.html').read_text()
    assert all(f'id="rdsr_model-{command}"' in cli for command in COMMANDS)
    ros = (out / 'reference' / 'ros-interface.html').read_text()
    assert all(name in ros for name in TOPICS)
    assert all(spec.name in ros for specs in NODE_PARAMETERS.values() for spec in specs)
