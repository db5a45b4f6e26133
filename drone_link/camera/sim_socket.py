"""The simulated camera on a local socket: ``hapteleop fc-sim`` publishes its rendered RGB-D
frames, the companion side reads them (``--camera sim:ENDPOINT``) as it would read a USB
camera.

One ZeroMQ PUB → SUB pair, the publisher binds. Each frame is one single-part message::

    b"rgbd" | header length (uint32, little-endian) | header | depth | rgb

``header`` is a MessagePack map ``{"proto": 1, "t": s, "width": px, "height": px, "fx", "fy",
"cx", "cy": px, "depth_scale_m": m}``, ``depth`` the uint16 depth image (little-endian,
row-major, 0 = no reading) and ``rgb`` the registered uint8 colour image (R G B). ``t`` is
the capture time on the board's clock [s]. The reader conflates (``ZMQ_CONFLATE``, which is
why the message is single-part): it keeps only the newest frame, so a slow reader skips
frames instead of working through old ones that queued up in ZeroMQ's or the kernel's
buffers (they had held seconds of frames, taken where the vehicle no longer is).
"""

from __future__ import annotations

import contextlib
import math
import struct

import msgpack
import numpy as np
import zmq

from drone_link.camera.source import CameraSourceError
from drone_link.messages import ColorImage, DepthImage
from drone_link.vehicle.camera_model import CameraModel

TOPIC = b"rgbd"
PROTO = 1
_INTRINSICS = ("fx", "fy", "cx", "cy", "depth_scale_m")


class SimCameraPublisher:
    """The simulator's end: binds ``endpoint`` (``tcp://127.0.0.1:PORT`` or ``ipc://PATH``)."""

    def __init__(self, endpoint: str, camera: CameraModel) -> None:
        self.camera = camera
        self._context = zmq.Context()
        self._socket = self._context.socket(zmq.PUB)
        self._socket.linger = 0
        self._socket.sndhwm = 2
        try:
            self._socket.bind(endpoint)
        except zmq.ZMQError as exc:
            self.close()
            raise CameraSourceError(f"cannot bind the camera socket {endpoint}: {exc}") from exc
        self.endpoint = endpoint
        self._header = {"proto": PROTO, "width": camera.width, "height": camera.height}
        self._header.update({key: getattr(camera, key) for key in _INTRINSICS})

    def publish(self, depth: DepthImage, color: ColorImage) -> None:
        """Send one registered frame pair (dropped when no reader keeps up)."""
        header = msgpack.packb({**self._header, "t": float(color.t)})
        message = b"".join(
            (
                TOPIC,
                struct.pack("<I", len(header)),
                header,
                np.ascontiguousarray(depth.depth_mm, dtype="<u2").tobytes(),
                np.ascontiguousarray(color.rgb, dtype=np.uint8).tobytes(),
            )
        )
        with contextlib.suppress(zmq.Again):  # no reader keeps up: the frame is dropped
            self._socket.send(message, zmq.NOBLOCK, copy=False)

    def close(self) -> None:
        """Close the socket; idempotent."""
        self._context.destroy(linger=0)


class SimCameraSource:
    """The companion's end, a :class:`~drone_link.camera.source.CameraSource`: connects to
    ``endpoint`` and checks every frame against ``camera``, the model the vehicle describes
    (a different size or intrinsics is a :class:`CameraSourceError`)."""

    def __init__(self, endpoint: str, camera: CameraModel) -> None:
        self._camera = camera
        self.endpoint = endpoint
        self._context = zmq.Context()
        self._socket = self._context.socket(zmq.SUB)
        self._socket.linger = 0
        self._socket.setsockopt(zmq.CONFLATE, 1)
        self._socket.setsockopt(zmq.SUBSCRIBE, TOPIC)
        try:
            self._socket.connect(endpoint)
        except zmq.ZMQError as exc:
            self.close()
            raise CameraSourceError(f"bad camera endpoint {endpoint!r}: {exc}") from exc
        self._last_t = -math.inf

    @property
    def camera(self) -> CameraModel:
        """The camera's model (the vehicle's, which every frame is checked against)."""
        return self._camera

    def read(self, timeout_s: float) -> tuple[DepthImage, ColorImage] | None:
        """The newest frame pair, or None after ``timeout_s`` [s] without one."""
        if not self._socket.poll(max(0, math.ceil(timeout_s * 1e3))):
            return None
        return self._decode(self._socket.recv())

    def _decode(self, message: bytes) -> tuple[DepthImage, ColorImage] | None:
        k = self._camera
        start = len(TOPIC) + 4
        try:
            (n,) = struct.unpack_from("<I", message, len(TOPIC))
            header = msgpack.unpackb(message[start : start + n])
            t = float(header["t"])
            size = (int(header["width"]), int(header["height"]))
            intrinsics = tuple(float(header[key]) for key in _INTRINSICS)
            proto = header["proto"]
        except (ValueError, KeyError, TypeError, struct.error, msgpack.UnpackException) as exc:
            raise CameraSourceError(f"camera {self.endpoint}: bad header ({exc})") from exc
        if proto != PROTO:
            raise CameraSourceError(f"camera {self.endpoint}: protocol {proto}, expected {PROTO}")
        expected = tuple(float(getattr(k, key)) for key in _INTRINSICS)
        if size != (k.width, k.height) or not np.allclose(intrinsics, expected, rtol=1e-9):
            raise CameraSourceError(
                f"camera {self.endpoint} sends {size[0]}x{size[1]} with fx, fy, cx, cy, "
                f"depth scale {intrinsics}; the vehicle describes {k.width}x{k.height} with "
                f"{expected} (same --vehicle on both sides?)"
            )
        pixels = k.width * k.height
        body = memoryview(message)[start + n :]
        if len(body) != 5 * pixels:
            raise CameraSourceError(f"camera {self.endpoint}: image sizes do not match")
        if t <= self._last_t:
            return None
        self._last_t = t
        depth = np.frombuffer(body[: 2 * pixels], dtype="<u2").reshape(k.height, k.width)
        rgb = np.frombuffer(body[2 * pixels :], dtype=np.uint8).reshape(k.height, k.width, 3)
        return DepthImage(t, depth.astype(np.uint16)), ColorImage(t, rgb)

    def close(self) -> None:
        """Close the socket; idempotent."""
        self._context.destroy(linger=0)
