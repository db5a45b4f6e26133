"""The ``--camera SPEC`` options of the commands that read a real or recorded camera
(``camera-info``; ``drone --fc``), and the one place that opens the source they name."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from drone_link.camera.source import CameraSourceError
from drone_link.camera.spec import SPEC_FORMS, CameraKind, CameraSpec, SequenceOptions
from drone_link.cli.arguments import float_in

if TYPE_CHECKING:
    from drone_link.camera.source import CameraSource
    from drone_link.vehicle.camera_model import CameraModel


def camera_spec(text: str) -> CameraSpec:
    """``type=`` of ``--camera``: a spec of :mod:`drone_link.camera.spec`."""
    try:
        return CameraSpec.parse(text)
    except CameraSourceError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_camera_source_options(parser: argparse.ArgumentParser) -> None:
    """``--camera`` (required), ``--intrinsics``, ``--depth-scale``, ``--loop``."""
    parser.add_argument(
        "--camera",
        type=camera_spec,
        required=True,
        metavar="SPEC",
        help=f"the RGB-D source: {SPEC_FORMS} (realsense:FILE.db3 plays a RealSense "
        "recording, openni2:FILE.oni an OpenNI one; docs/real_vehicle.md)",
    )
    add_sequence_options(parser)


def add_sequence_options(parser: argparse.ArgumentParser) -> None:
    """``--intrinsics``, ``--depth-scale``, ``--loop`` of a ``sequence:DIR`` camera."""
    parser.add_argument(
        "--intrinsics",
        metavar="FX,FY,CX,CY",
        help="sequence:DIR only: the images' intrinsics in pixels, or a TUM preset fr1, fr2, "
        "fr3 (default: the vehicle camera's, scaled to the images)",
    )
    parser.add_argument(
        "--depth-scale",
        type=float_in(0.0, low_open=True),
        metavar="UNITS_PER_M",
        help="sequence:DIR only: depth PNG units per metre (default 5000, TUM; SUN3D and "
        "most others 1000)",
    )
    parser.add_argument(
        "--loop", action="store_true", help="sequence:DIR only: start again after the last frame"
    )


def sequence_options_from_args(
    args: argparse.Namespace, spec: CameraSpec
) -> SequenceOptions | None:
    """The sequence options given (None when none is given and the camera ``spec`` is no
    sequence, so that options given to another kind of camera are refused by the opener)."""
    given = args.intrinsics is not None or args.depth_scale is not None or args.loop
    if spec.kind is not CameraKind.SEQUENCE and not given:
        return None
    return SequenceOptions(args.intrinsics, args.depth_scale, args.loop)


def open_camera_from_args(
    args: argparse.Namespace, nominal: CameraModel, spec: CameraSpec | None = None
) -> CameraSource:
    """Open the camera ``spec`` (default ``--camera``) with the sequence options, the vehicle
    camera ``nominal`` giving the mode asked of a real camera and the depth range."""
    from drone_link.camera.spec import open_camera_source

    spec = args.camera if spec is None else spec
    return open_camera_source(
        spec, nominal=nominal, sequence=sequence_options_from_args(args, spec)
    )
