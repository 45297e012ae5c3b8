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

"""The standard ament copyright check."""

import pytest

PATHS = ['rdsr_model', 'test', 'benchmarks', 'launch', 'setup.py']


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright(package_root, monkeypatch):
    main = pytest.importorskip('ament_copyright.main', reason='ament_copyright not installed').main
    monkeypatch.chdir(package_root)
    rc = main(argv=PATHS)
    assert rc == 0, 'Found errors'
