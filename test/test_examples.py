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

"""Every robot in examples/ solves, determined, as ``solve`` would."""

import json
import subprocess
import sys

import pytest

from support import CONFIG
from rdsr_model.gvs.checks import DETERMINED_CONDITION
from rdsr_model.gvs.description import load_description

EXAMPLES = sorted((CONFIG.parent / 'examples').glob('*.yaml'))


def test_there_are_examples():
    assert EXAMPLES


@pytest.mark.parametrize('path', EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_an_example_robot_solves_under_its_weight_and_a_tip_load(path):
    """Hanging (gravity along the backbone, +x), each rod 1 mm short, 0.5 N down, 0.2 across."""
    description = load_description(path)
    rods = [link.rods for link in description.soft_links if link.rods is not None]
    command = ','.join(f'{rod.rest_length - 1e-3!r}' for rod in rods if rod.actuated
                       for _ in range(rod.count))
    out = subprocess.run([sys.executable, '-m', 'rdsr_model', 'solve', '--robot', str(path),
                          '--rods', command, '--gravity', '9.81,0,0', '--tip-wrench',
                          '0.5,0,0.2,0,0,0', '--json'], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report['converged'] and report['stable']
    assert report['condition'] < DETERMINED_CONDITION
    assert not any('not determined' in warning for warning in report['warnings'])
