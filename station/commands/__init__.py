"""Subcommands of the ``hapteleop`` CLI, one module each, discovered at start-up: the
operator side's here, the drone side's in :mod:`drone_link.commands`.

Every module defines ``NAME`` (the subcommand), ``HELP`` (one line), ``ORDER`` (its place in
``--help``, lower first), ``add_arguments(parser)`` and ``run(args) -> int``. Heavy imports
stay inside ``run`` so ``hapteleop --help`` is fast.

The modules of both packages are Qt-free. Subcommands that open windows live in ``ui/commands``
and are registered as entry points of the group ``hapteleop.commands`` (pyproject.toml), the
standard plugin mechanism, so the operator side never imports Qt itself.
"""

from __future__ import annotations

import importlib
import pkgutil
from importlib.metadata import entry_points
from types import ModuleType

import drone_link.commands

ENTRY_POINT_GROUP = "hapteleop.commands"


def command_modules() -> list[ModuleType]:
    """Every subcommand module of this package, of :mod:`drone_link.commands` and of the
    ``hapteleop.commands`` entry points, sorted by ``ORDER`` then ``NAME``."""
    packages = ((__name__, __path__), (drone_link.commands.__name__, drone_link.commands.__path__))
    modules = [
        importlib.import_module(f"{name}.{info.name}")
        for name, path in packages
        for info in pkgutil.iter_modules(path)
        if not info.name.startswith("_")
    ]
    modules += [ep.load() for ep in entry_points(group=ENTRY_POINT_GROUP)]
    return sorted(modules, key=lambda m: (m.ORDER, m.NAME))
