"""Exception root of the drone side."""


class DroneLinkError(Exception):
    """Root of every error raised by :mod:`drone_link` that a user can act on."""
