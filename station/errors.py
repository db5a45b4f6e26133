"""Exception root of the operator side."""


class StationError(Exception):
    """Root of every error raised by :mod:`station` that a user can act on."""
