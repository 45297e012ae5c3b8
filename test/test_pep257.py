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

"""The standard ament pep257 check."""

import pytest

PATHS = ['rdsr_model', 'test', 'benchmarks', 'launch', 'setup.py']


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(package_root, monkeypatch):
    main = pytest.importorskip('ament_pep257.main', reason='ament_pep257 not installed').main
    monkeypatch.chdir(package_root)
    rc = main(argv=PATHS)
    assert rc == 0, 'Found code style errors / warnings'


@pytest.mark.linter
@pytest.mark.pep257
def test_public_api_has_docstrings(package_root, monkeypatch):
    """The package's public modules, classes, methods and functions all carry docstrings."""
    main = pytest.importorskip('ament_pep257.main', reason='ament_pep257 not installed').main
    monkeypatch.chdir(package_root)
    rc = main(argv=['rdsr_model', '--add-select', 'D100,D101,D102,D103,D104,D106'])
    assert rc == 0, 'Found public names without a docstring'
