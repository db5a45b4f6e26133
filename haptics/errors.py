"""Exception root of the haptics package."""


class HapticsError(Exception):
    """Root of every error raised by :mod:`haptics` that a user can act on."""
