"""``--camera SPEC``: which camera source the drone side reads, parsed and opened.

Specs::

    sim:ENDPOINT        the simulator's rendered frames on a local socket (fc-sim serves them)
    sequence:DIR        a TUM-format RGB-D folder replayed at its timestamps (sequence.py)
    realsense[:SERIAL]  an Intel RealSense through pyrealsense2, the first one or by serial;
                        realsense:FILE.db3 (or .bag) plays a RealSense recording instead
    openni2[:URI]       an OpenNI2 camera (the paper's Asus Xtion), the first one or by URI;
                        openni2:FILE.oni plays an OpenNI recording

Every failure (a bad spec, a missing driver, no camera plugged in, a camera that will not
start) is a :class:`~drone_link.camera.source.CameraSourceError` with one line. The drivers
are imported only when their spec is opened, so the default install needs none of them.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING

from drone_link.camera.source import CameraSource, CameraSourceError
from drone_link.errors import DroneLinkError

if TYPE_CHECKING:  # parsing a spec imports neither numpy nor OpenCV (the CLI's --camera)
    from drone_link.vehicle.camera_model import CameraModel

SIM_SOCKET_MODULE = "drone_link.camera.sim_socket"
"""The module of the simulator's camera socket (it comes with ``fc-sim``); it provides
``SimCameraSource(endpoint, camera)``, ``camera`` the vehicle's model its frames are checked
against."""

SPEC_FORMS = "sim:ENDPOINT, sequence:DIR, realsense[:SERIAL], openni2[:URI]"
"""The spec forms, as error messages and ``--help`` name them."""


class CameraKind(Enum):
    """Where the frames come from."""

    SIM = "sim"
    SEQUENCE = "sequence"
    REALSENSE = "realsense"
    OPENNI2 = "openni2"


_NEEDS_ARGUMENT = {CameraKind.SIM: "ENDPOINT", CameraKind.SEQUENCE: "DIR"}


@dataclass(frozen=True)
class CameraSpec:
    """A parsed ``--camera`` value: the kind and its argument (None: the first device)."""

    kind: CameraKind
    argument: str | None = None

    @classmethod
    def parse(cls, text: str) -> CameraSpec:
        """``KIND[:ARGUMENT]`` (module docstring); CameraSourceError on anything else."""
        name, sep, argument = text.strip().partition(":")
        try:
            kind = CameraKind(name.lower())
        except ValueError:
            raise CameraSourceError(
                f"camera {text!r}: unknown kind {name!r} (use {SPEC_FORMS})"
            ) from None
        if sep and not argument:
            raise CameraSourceError(f"camera {text!r}: nothing after '{name}:'")
        if kind in _NEEDS_ARGUMENT and not argument:
            raise CameraSourceError(f"camera {text!r}: wants {name}:{_NEEDS_ARGUMENT[kind]}")
        return cls(kind, argument or None)

    def __str__(self) -> str:
        return self.kind.value if self.argument is None else f"{self.kind.value}:{self.argument}"


@dataclass(frozen=True)
class SequenceOptions:
    """How a ``sequence:DIR`` is read: ``intrinsics`` (``FX,FY,CX,CY`` [px] or a TUM preset;
    None: the vehicle camera's), depth PNG units per metre (None: TUM's 5000), replay in a
    loop."""

    intrinsics: str | None = None
    depth_scale: float | None = None
    loop: bool = False


def open_camera_source(
    spec: str | CameraSpec,
    *,
    nominal: CameraModel | None = None,
    sequence: SequenceOptions | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> CameraSource:
    """Open the source of ``spec``. ``nominal`` is the vehicle's camera: the mode (size, rate)
    asked of a real camera and the depth range; the intrinsics published are the device's
    own. ``sequence`` applies to ``sequence:DIR`` only. Frame stamps are on ``clock`` [s]."""
    parsed = spec if isinstance(spec, CameraSpec) else CameraSpec.parse(spec)
    if sequence is not None and parsed.kind is not CameraKind.SEQUENCE:
        raise CameraSourceError(
            f"camera {parsed}: intrinsics, depth scale and loop apply to sequence:DIR only"
        )
    if parsed.kind is CameraKind.SEQUENCE:
        from drone_link.camera.sequence import open_sequence
        from drone_link.datasets.tum import TUM_DEPTH_SCALE, parse_intrinsics

        options = sequence or SequenceOptions()
        try:
            intrinsics = (
                None if options.intrinsics is None else parse_intrinsics(options.intrinsics)
            )
        except DroneLinkError as exc:
            raise CameraSourceError(str(exc)) from exc
        assert parsed.argument is not None
        return open_sequence(
            Path(parsed.argument),
            intrinsics=intrinsics,
            nominal=nominal,
            depth_scale=TUM_DEPTH_SCALE if options.depth_scale is None else options.depth_scale,
            loop=options.loop,
            clock=clock,
        )
    if parsed.kind is CameraKind.REALSENSE:
        from drone_link.camera.realsense import open_realsense

        return open_realsense(parsed.argument, nominal=nominal, clock=clock)
    if parsed.kind is CameraKind.OPENNI2:
        from drone_link.camera.openni2 import open_openni2

        return open_openni2(parsed.argument, nominal=nominal, clock=clock)
    return _open_sim(parsed, nominal)


def _open_sim(spec: CameraSpec, nominal: CameraModel | None) -> CameraSource:
    """The simulator's camera socket, imported only now (it comes with fc-sim)."""
    if nominal is None:
        raise CameraSourceError(f"camera {spec}: the simulator's camera needs the vehicle's")
    try:
        module = importlib.import_module(SIM_SOCKET_MODULE)
    except ModuleNotFoundError as exc:
        if exc.name != SIM_SOCKET_MODULE:
            raise
        raise CameraSourceError(
            f"camera {spec}: this build has no simulator camera socket ({SIM_SOCKET_MODULE})"
        ) from None
    source: CameraSource = module.SimCameraSource(spec.argument, nominal)
    return source
