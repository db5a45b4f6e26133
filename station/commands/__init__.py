"""Subcommands of the ``hapteleop`` CLI, one module each, discovered at start-up.

Every module defines ``NAME`` (the subcommand), ``HELP`` (one line), ``ORDER`` (its place in
``--help``, lower first), ``add_arguments(parser)`` and ``run(args) -> int``. Heavy imports
stay inside ``run`` so ``hapteleop --help`` is fast.

The modules of this package are Qt-free. Subcommands that open windows live in ``ui/commands``
and are registered as entry points of the group ``hapteleop.commands`` (pyproject.toml), the
standard plugin mechanism, so the operator side never imports Qt itself.
"""

from __future__ import annotations

import importlib
import pkgutil
from importlib.metadata import entry_points
from types import ModuleType

ENTRY_POINT_GROUP = "hapteleop.commands"


def command_modules() -> list[ModuleType]:
    """Every subcommand module of this package and of the ``hapteleop.commands`` entry points,
    sorted by ``ORDER`` then ``NAME``."""
    modules = [
        importlib.import_module(f"{__name__}.{info.name}")
        for info in pkgutil.iter_modules(__path__)
        if not info.name.startswith("_")
    ]
    modules += [ep.load() for ep in entry_points(group=ENTRY_POINT_GROUP)]
    return sorted(modules, key=lambda m: (m.ORDER, m.NAME))
