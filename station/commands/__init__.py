"""Subcommands of the ``hapteleop`` CLI, one module each, discovered at start-up.

Every module defines ``NAME`` (the subcommand), ``HELP`` (one line), ``ORDER`` (its place in
``--help``, lower first), ``add_arguments(parser)`` and ``run(args) -> int``. Heavy imports
stay inside ``run`` so ``hapteleop --help`` is fast.
"""

from __future__ import annotations

import importlib
import pkgutil
from types import ModuleType


def command_modules() -> list[ModuleType]:
    """Every subcommand module of this package, sorted by ``ORDER`` then ``NAME``."""
    modules = [
        importlib.import_module(f"{__name__}.{info.name}")
        for info in pkgutil.iter_modules(__path__)
        if not info.name.startswith("_")
    ]
    return sorted(modules, key=lambda m: (m.ORDER, m.NAME))
