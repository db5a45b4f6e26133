"""Parsing of the commands' comma-separated number options (``--start=X,Y,Z`` and the like)."""

from __future__ import annotations


def comma_floats(text: str, count: int) -> tuple[float, ...] | None:
    """The ``count`` numbers of ``"a,b,..."``, or None when ``text`` is not exactly that many
    numbers (the caller words the error for its option)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        return None
    return values if len(values) == count else None
