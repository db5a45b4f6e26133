"""The one interface every RGB-D camera source of the drone side implements.

A source delivers registered depth and colour frames with their capture time and describes
its camera (the intrinsics that ``/drone/camera_info`` publishes). Sources are opened from a
``--camera`` spec by the drone backend; the simulator's rendered camera, a recorded TUM
sequence and real drivers all look the same to the onboard estimator.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Protocol

from drone_link.errors import DroneLinkError

if TYPE_CHECKING:  # importing this module stays light: the CLI parses --camera with it
    from drone_link.messages import ColorImage, DepthImage
    from drone_link.vehicle.camera_model import CameraModel


class CameraSourceError(DroneLinkError):
    """A camera source cannot be opened or has stopped delivering; the message is one line."""


class CameraSourceEndedError(CameraSourceError):
    """A recorded source has delivered its last frame."""


class CameraSource(Protocol):
    """Registered RGB-D frames from one camera.

    ``read`` blocks for at most ``timeout_s`` and returns ``None`` when no frame arrived in
    that time (the caller decides when silence means the camera is gone); it raises
    :class:`CameraSourceError` when the source has ended or failed for good. Frame stamps
    ``t`` [s] are capture times on the backend's clock, increasing.
    """

    @property
    def camera(self) -> CameraModel:
        """The camera's model: image size, intrinsics, depth unit and range, frame rate."""
        ...

    def read(self, timeout_s: float) -> tuple[DepthImage, ColorImage] | None:
        """The next frame pair (same ``t``), or ``None`` after ``timeout_s`` without one."""
        ...

    def close(self) -> None:
        """Release the device or socket; idempotent."""
        ...


def requested_mode(
    nominal: CameraModel | None, default: tuple[int, int, int]
) -> tuple[int, int, int]:
    """Width, height [px] and rate [Hz] to ask of a real camera: the vehicle camera's
    (``nominal``), else ``default``."""
    if nominal is None:
        return default
    return nominal.width, nominal.height, round(nominal.rate_hz)


def with_depth_range(camera: CameraModel, nominal: CameraModel | None) -> CameraModel:
    """``camera`` with the depth range of ``nominal`` (the vehicle's description of the
    sensor; drivers do not report one), unchanged without it."""
    if nominal is None:
        return camera
    return replace(camera, depth_min_m=nominal.depth_min_m, depth_max_m=nominal.depth_max_m)
