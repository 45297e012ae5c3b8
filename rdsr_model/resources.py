"""Locate the package's bundled config files (source tree, pip or colcon install)."""

from __future__ import annotations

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
    """config/ of the source tree, else share/rdsr_model/config of the install prefix or ament index."""
    candidates = [Path(__file__).resolve().parent.parent / 'config',
                  Path(sys.prefix) / 'share' / PACKAGE / 'config']
    for path in candidates:
        if path.is_dir():
            return path
    share = _ament_share()
    if share is not None and (share / 'config').is_dir():
        return share / 'config'
    raise FileNotFoundError(f'no config directory found; looked in {", ".join(map(str, candidates))} '
                            'and the ament index')


def config_path(name: str) -> Path:
    return config_dir() / name
