"""The values of the commands' options, checked in one place.

The argparse ``type=`` functions here check what a value *is* (a finite number in range, a seed,
an endpoint, so many comma-separated numbers) while argparse reads it, so a bad value is one line
(``hapteleop COMMAND: error: argument --seed: ...``) and exit 2, before any heavy import or
process start. What the file system holds (a missing input, an output that is a folder) is not a
usage error: :func:`input_file`, :func:`input_dir`, :func:`output_file` and :func:`output_dir`
check it at the start of a command's ``run`` and raise :class:`CommandError` (one line,
exit 1).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

from drone_link.errors import DroneLinkError
from drone_link.link.endpoints import Endpoints
from drone_link.link.impairment import ImpairmentError, LinkImpairment, RelayConfig


class CommandError(DroneLinkError):
    """A command's input is wrong (a missing file, an output that exists, ...): shown as one
    line, exit 1."""


SEED_MAX = 2**32 - 1
"""Largest ``--seed``: every numpy seeding interface (``default_rng``, ``SeedSequence``, the
legacy ``RandomState``) takes 0 … 2³² − 1."""


def _interval(low: float | None, high: float | None, low_open: bool, unit: str) -> str:
    unit = f" {unit}" if unit else ""
    if low is None and high is None:
        return ""
    if high is None:
        return f" {'>' if low_open else '>='} {low:g}{unit}"
    if low is None:
        return f" <= {high:g}{unit}"
    return f" in {'(' if low_open else '['}{low:g}, {high:g}]{unit}"


def float_in(
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    unit: str = "",
) -> Callable[[str], float]:
    """A ``type=`` for a finite float in ``[low, high]`` (``(low, high]`` with ``low_open``;
    None: unbounded on that side). NaN and ±inf are always refused."""
    wanted = "a finite number" + _interval(low, high, low_open, unit)

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {wanted}, got {text!r}") from None
        in_range = (
            math.isfinite(value)
            and (low is None or (value > low if low_open else value >= low))
            and (high is None or value <= high)
        )
        if not in_range:
            raise argparse.ArgumentTypeError(f"must be {wanted}, got {text!r}")
        return value

    return parse


def int_in(low: int, high: int | None = None) -> Callable[[str], int]:
    """A ``type=`` for an integer in ``low … high`` (None: no upper bound)."""
    wanted = f"an integer >= {low}" if high is None else f"an integer in {low}..{high}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {wanted}, got {text!r}") from None
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"must be {wanted}, got {text!r}")
        return value

    return parse


seed = int_in(0, SEED_MAX)
"""``type=`` of every ``--seed``."""


def comma_floats(text: str, count: int) -> tuple[float, ...] | None:
    """The ``count`` finite numbers of ``"a,b,..."``, or None when ``text`` is not exactly that
    many finite numbers (the caller words the error for its option)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        return None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        return None
    return values


def finite_floats(count: int, form: str) -> Callable[[str], tuple[float, ...]]:
    """A ``type=`` for ``count`` comma-separated finite numbers, shown to the user as ``form``
    (e.g. ``X,Y,YAW_DEG``)."""

    def parse(text: str) -> tuple[float, ...]:
        values = comma_floats(text, count)
        if values is None:
            raise argparse.ArgumentTypeError(
                f"wants {form} ({count} comma-separated finite numbers), got {text!r}"
            )
        return values

    return parse


def endpoint(text: str) -> Endpoints:
    """``type=`` of ``tcp://HOST:PORT`` (or ``HOST:PORT``): the drone's two ports, PORT and
    PORT+1 (:class:`~drone_link.link.endpoints.Endpoints` checks host and port). The port is
    required, so an endpoint is never completed by a guess."""
    rest = text.removeprefix("tcp://")
    if "://" in rest:
        raise argparse.ArgumentTypeError(f"only tcp:// endpoints are supported, got {text!r}")
    if ":" not in rest:
        raise argparse.ArgumentTypeError(f"wants tcp://HOST:PORT, got {text!r} (no port)")
    try:
        return Endpoints.parse(rest)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"bad endpoint {text!r}: {exc}") from None


def link_delay(text: str) -> RelayConfig:
    """A ``type=`` for ``--link-delay MS[,JITTER_MS[,LOSS_PCT]]``, the same for each direction."""
    try:
        impairment = LinkImpairment.parse(text)
    except ImpairmentError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return RelayConfig(uplink=impairment, downlink=impairment)


LINK_DELAY_HELP = (
    "put MS of one-way delay (each direction), JITTER_MS of jitter (standard deviation) "
    "and LOSS_PCT %% loss on the link, through an in-order relay (docs/protocol.md)"
)


def input_file(path: Path) -> Path:
    """``path``, an existing file (CommandError when it is missing or a folder)."""
    if path.is_dir():
        raise CommandError(f"{path} is a folder, not a file")
    if not path.is_file():
        raise CommandError(f"no such file: {path}")
    return path


def input_dir(path: Path) -> Path:
    """``path``, an existing folder (CommandError when it is missing or a file)."""
    if not path.is_dir():
        what = "not a folder" if path.exists() else "no such folder"
        raise CommandError(f"{path}: {what}")
    return path


def output_file(path: Path) -> Path:
    """``path``, a file to write (CommandError when it is a folder)."""
    if path.is_dir():
        raise CommandError(f"{path} is a folder: give the name of the file to write")
    return path


def output_dir(path: Path) -> Path:
    """``path``, a folder to write into, new or existing (CommandError when it is a file)."""
    if path.exists() and not path.is_dir():
        raise CommandError(f"{path} exists and is not a folder")
    return path
