"""Where the data files live: the ``assets/`` directory (arenas, vehicle descriptions).

Run from a checkout (or an editable install) it is ``<repo>/assets`` beside the packages; an
installed copy (``pip install .``) has it under the environment's data directory,
``<prefix>/share/hapteleop/assets`` (pyproject's ``data-files``). The environment variable
``HAPTELEOP_ASSETS`` overrides both (e.g. for a user's own arenas and vehicles).
"""

from __future__ import annotations

import os
import sysconfig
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
    if override:
        path = Path(override)
        if not path.is_dir():
            raise AssetError(f"assets directory {path} (from ${ASSETS_ENV}) does not exist")
        return path
    checkout = Path(__file__).resolve().parents[1] / "assets"
    installed = Path(sysconfig.get_path("data")) / "share" / "hapteleop" / "assets"
    for path in (checkout, installed):
        if path.is_dir():
            return path
    raise AssetError(f"no assets directory: neither {checkout} nor {installed} exists")


def asset_path(*parts: str) -> Path:
    """The existing file ``assets_dir() / parts...``; raises :class:`AssetError` if missing."""
    path = assets_dir().joinpath(*parts)
    if not path.is_file():
        raise AssetError(f"asset {path} does not exist")
    return path
