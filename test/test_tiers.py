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

"""The two tiers: plain pytest leaves the slow tests out, --full adds them, -m slow runs those."""

import os
import subprocess
import sys

from support import CONFIG

SLOW = 'test/test_statics_numba.py::test_a_fresh_compile_and_a_cache_load_compute_the_same_bits'


def collected(*options: str) -> list[str]:
    # Not the options of the run around this one (colcon test passes its own, -q among them).
    env = {k: v for k, v in os.environ.items() if k != 'PYTEST_ADDOPTS'}
    out = subprocess.run(
        [sys.executable, '-m', 'pytest', '--collect-only', '-q', '-n', '0', '-p',
         'no:cacheprovider', 'test/test_statics_numba.py', *options],
        cwd=CONFIG.parent, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    return [line for line in out.stdout.splitlines() if '::' in line]


def test_the_quick_tier_leaves_the_slow_tests_out_and_full_adds_them():
    quick, full, slow = collected(), collected('--full'), collected('-m', 'slow')
    assert slow == [SLOW] and collected('-m', 'not linter') == quick
    assert SLOW not in quick and len(quick) > 30
    assert sorted(quick + slow) == sorted(full)
