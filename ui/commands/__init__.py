"""Subcommands of the ``hapteleop`` CLI that open windows (Qt), registered as entry points of
the group ``hapteleop.commands`` (see :mod:`station.commands`)."""
