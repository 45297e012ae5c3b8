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

"""Locate the package's bundled config files (source tree, pip or colcon install); BLAS threads."""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = 'rdsr_model'


def _ament_share() -> Path | None:
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE))
    except (ImportError, LookupError, ValueError, OSError):
        return None


def config_dir() -> Path:
    """config/ of the source tree, else of the install prefix, else of the ament index."""
    candidates = [
        Path(__file__).resolve().parent.parent / 'config',
        Path(sys.prefix) / 'share' / PACKAGE / 'config',
    ]
    for path in candidates:
        if path.is_dir():
            return path
    share = _ament_share()
    if share is not None and (share / 'config').is_dir():
        return share / 'config'
    raise FileNotFoundError(
        f'no config directory found; looked in {", ".join(map(str, candidates))} '
        'and the ament index'
    )


def config_path(name: str) -> Path:
    """Return the path of a bundled config file."""
    return config_dir() / name


def package_version() -> str:
    """
    Return the version in package.xml: its one source (setup.py reads it too).

    The source tree's package.xml, else the install's (share/rdsr_model), else the installed
    distribution's metadata, which setup.py took from it.
    """
    from xml.etree import ElementTree

    for path in (Path(__file__).resolve().parent.parent / 'package.xml',
                 Path(sys.prefix) / 'share' / PACKAGE / 'package.xml'):
        if path.is_file():
            return ElementTree.parse(path).getroot().findtext('version').strip()
    from importlib.metadata import version

    return version(PACKAGE)


BLAS_THREADS = ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS')


def one_blas_thread() -> None:
    """
    Run BLAS on one thread unless the environment says otherwise; call before numpy loads.

    The package's matrices are small (tens of rows): BLAS threads only add latency, and on a
    busy machine an OpenBLAS pool turned 5 us solves into milliseconds (a replay of the
    bundled session took 212 s instead of 5.5 s). The nodes and the command line call it.
    """
    for variable in BLAS_THREADS:
        os.environ.setdefault(variable, '1')
