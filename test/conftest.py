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

"""Fixtures shared by the tests: the package root and the two bundled robots."""

import pytest

from rdsr_model.gvs.description import load_description
from rdsr_model.gvs.model import RobotModel
from support import CONFIG


@pytest.fixture(scope='session')
def package_root():
    return CONFIG.parent


@pytest.fixture(scope='session')
def two_module():
    return RobotModel(load_description(CONFIG / 'rdsr_two_module.yaml'))


@pytest.fixture(scope='session')
def one_module():
    return RobotModel(load_description(CONFIG / 'rdsr_one_module.yaml'))
