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
The package as it was at a git revision, imported beside today's, for same-run comparisons.

``git archive`` of the revision's ``rdsr_model`` into a scratch folder, renamed
``rdsr_model_before``: its modules import one another relatively, so the copy runs on its own
solver and kernels (compiled on first use: the first run takes a minute longer).
"""

from __future__ import annotations

import importlib
import io
import pathlib
import subprocess
import sys
import tarfile
import tempfile
import types

ROOT = pathlib.Path(__file__).resolve().parent.parent
NAME = 'rdsr_model_before'


def package(revision: str) -> types.ModuleType | None:
    """Return ``rdsr_model`` at ``revision`` as ``rdsr_model_before``; None without git."""
    if NAME in sys.modules:
        raise RuntimeError(f'{NAME} is imported already: one revision per run')
    try:
        archive = subprocess.run(['git', '-C', str(ROOT), 'archive', revision, 'rdsr_model'],
                                 check=True, capture_output=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    scratch = pathlib.Path(tempfile.mkdtemp(prefix='rdsr_before_'))
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(scratch)     # our own repository's files
    (scratch / 'rdsr_model').rename(scratch / NAME)
    sys.path.insert(0, str(scratch))
    return importlib.import_module(NAME)
