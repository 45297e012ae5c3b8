"""Locate the package's bundled config files (source tree, pip or colcon install)."""

from __future__ import annotations

import sys
from pathlib import Path

PACKAGE = 'rdsr_model'


def config_dir() -> Path:
    """config/ of the source tree, else share/rdsr_model/config of the install prefix."""
    candidates = [Path(__file__).resolve().parent.parent / 'config',
                  Path(sys.prefix) / 'share' / PACKAGE / 'config']
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config')
    except (ImportError, LookupError, ValueError):
        pass
    for path in candidates:
        if path.is_dir():
            return path
    raise FileNotFoundError(f'no config directory found; looked in {", ".join(map(str, candidates))}')


def config_path(name: str) -> Path:
    return config_dir() / name
