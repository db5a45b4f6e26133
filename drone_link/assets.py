"""Where the repository's data files live: the ``assets/`` directory (arenas, ...).

The directory is ``<repo>/assets`` beside the packages; the environment variable
``HAPTELEOP_ASSETS`` overrides it (e.g. for an installed copy or a user's own arenas).
"""

from __future__ import annotations

import os
from pathlib import Path

from drone_link.errors import DroneLinkError

ASSETS_ENV = "HAPTELEOP_ASSETS"
"""Environment variable that names another assets directory."""


class AssetError(DroneLinkError, OSError):
    """An asset directory or file is missing."""


def assets_dir() -> Path:
    """The assets directory: ``$HAPTELEOP_ASSETS`` if set, else ``<repo>/assets``.

    Raises :class:`AssetError` when the directory does not exist.
    """
    override = os.environ.get(ASSETS_ENV)
    path = Path(override) if override else Path(__file__).resolve().parents[1] / "assets"
    if not path.is_dir():
        source = f"${ASSETS_ENV}" if override else "the repository"
        raise AssetError(f"assets directory {path} (from {source}) does not exist")
    return path


def asset_path(*parts: str) -> Path:
    """The existing file ``assets_dir() / parts...``; raises :class:`AssetError` if missing."""
    path = assets_dir().joinpath(*parts)
    if not path.is_file():
        raise AssetError(f"asset {path} does not exist")
    return path
