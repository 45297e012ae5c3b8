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
The two tiers, and the fixtures shared by the tests: the package root and the two bundled robots.

Plain ``pytest`` is the quick tier: every module, the physics checks against their references,
the cores, one live-node run, one replay and the CLI. ``pytest --full`` adds the tests marked
``slow``: fuzzing, long sweeps, every live-node case, batch runs with worker kills and a fresh
compile of the kernels. ``-m slow`` runs those alone (CI runs them so, and the quick tier under
``colcon test``: every test once).
"""

import pytest

from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from support import CONFIG


def pytest_addoption(parser):
    parser.addoption('--full', action='store_true',
                     help='the full tier: also the tests marked slow')


def _full(config) -> bool:
    """Tell whether the slow tests are in: --full, or a -m expression that names them."""
    return config.getoption('--full') or 'slow' in config.option.markexpr


def pytest_report_header(config):
    if not _full(config):
        return 'the quick tier: tests marked slow are left out (pytest --full runs them)'


def pytest_collection_modifyitems(config, items):
    """Leave the slow tests out of the quick tier (deselected and counted, not skipped)."""
    if _full(config):
        return
    slow = [item for item in items if item.get_closest_marker('slow')]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [item for item in items if not item.get_closest_marker('slow')]


@pytest.fixture(scope='session')
def package_root():
    return CONFIG.parent


@pytest.fixture(scope='session')
def two_module():
    return RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml'))


@pytest.fixture(scope='session')
def one_module():
    return RobotModel(load_description(CONFIG / 'rdsr_one_module.yaml'))
