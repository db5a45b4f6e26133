"""Camera frames in the flight log as Foxglove's well-known image messages, JSON encoded.

Depth is always ``foxglove.RawImage`` with encoding ``16UC1`` (millimetres, little-endian,
0 = no reading): lossless, and the zstd chunk compression packs real Xtion/Kinect depth as
tightly as 16-bit PNG at level 6 for about a fifteenth of the CPU (docs/recording.md).
Colour is ``foxglove.CompressedImage`` (``format`` ``jpeg``) by default or ``foxglove.RawImage``
``rgb8`` when every frame must be kept losslessly. ``data`` is base64 text, as Foxglove's JSON
schemas require (``contentEncoding: base64``). Each message also carries the source time ``t``
[s] as a float so that replay restores it bit for bit; ``timestamp`` is ``t`` rounded to ns.
"""

from __future__ import annotations

import binascii
import json
from enum import StrEnum
from typing import Any

import cv2
import numpy as np
import pybase64

from drone_link.flightlog.errors import RecordingError
from drone_link.messages import CAMERA_FRAME_ID, CameraInfo, ColorImage, DepthImage

RAW_IMAGE = "foxglove.RawImage"
COMPRESSED_IMAGE = "foxglove.CompressedImage"
CAMERA_CALIBRATION = "foxglove.CameraCalibration"
CALIBRATION_TOPIC = "/camera/calibration"
"""The camera description in Foxglove's layout, written beside each ``/drone/camera_info``."""
FRAME_ID = CAMERA_FRAME_ID
"""``frame_id`` of both camera streams and the calibration: the optical frame C."""

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer"}},
}
_BYTES = {"type": "string", "contentEncoding": "base64"}
_T = {"type": "number", "description": "hapteleop: source timestamp [s] as a float"}

RAW_IMAGE_SCHEMA: dict[str, Any] = {
    "title": RAW_IMAGE,
    "description": "A raw image",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "width": {"type": "integer", "minimum": 0},
        "height": {"type": "integer", "minimum": 0},
        "encoding": {"type": "string"},
        "step": {"type": "integer", "minimum": 0},
        "data": _BYTES,
        "t": _T,
    },
}
COMPRESSED_IMAGE_SCHEMA: dict[str, Any] = {
    "title": COMPRESSED_IMAGE,
    "description": "A compressed image",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "data": _BYTES,
        "format": {"type": "string"},
        "t": _T,
    },
}
IMAGE_SCHEMAS = {RAW_IMAGE: RAW_IMAGE_SCHEMA, COMPRESSED_IMAGE: COMPRESSED_IMAGE_SCHEMA}
_NUMBERS = {"type": "array", "items": {"type": "number"}}
CAMERA_CALIBRATION_SCHEMA: dict[str, Any] = {
    "title": CAMERA_CALIBRATION,
    "description": "Camera calibration parameters",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "width": {"type": "integer", "minimum": 0},
        "height": {"type": "integer", "minimum": 0},
        "distortion_model": {"type": "string"},
        "D": _NUMBERS,
        "K": {**_NUMBERS, "minItems": 9, "maxItems": 9},
        "R": {**_NUMBERS, "minItems": 9, "maxItems": 9},
        "P": {**_NUMBERS, "minItems": 12, "maxItems": 12},
        "t": _T,
    },
}


class ColorFormat(StrEnum):
    """How colour frames are stored: ``JPEG`` (lossy, small) or ``RAW`` (``rgb8``, lossless)."""

    JPEG = "jpeg"
    RAW = "raw"


def _header(t: float, **fields: Any) -> str:
    ns = round(t * 1e9)
    sec, nsec = divmod(ns, 1_000_000_000)
    head = {"t": t, "timestamp": {"sec": sec, "nsec": nsec}, "frame_id": FRAME_ID, **fields}
    return json.dumps(head, separators=(",", ":"))


def encode_calibration(info: CameraInfo) -> bytes:
    """``foxglove.CameraCalibration`` JSON of a camera description (its first fields)."""
    body = {
        "width": info.width,
        "height": info.height,
        "distortion_model": info.distortion_model,
        "D": list(info.D),
        "K": list(info.K),
        "R": list(info.R),
        "P": list(info.P),
    }
    return _header(info.t, frame_id=info.frame_id, **body).encode()


def _with_data(header: str, payload: bytes | memoryview) -> bytes:
    return b"".join((header[:-1].encode(), b',"data":"', pybase64.b64encode(payload), b'"}'))


def encode_depth(img: DepthImage) -> bytes:
    """``foxglove.RawImage`` JSON of a depth frame (``16UC1``, mm)."""
    depth = np.ascontiguousarray(img.depth_mm, dtype="<u2")
    h, w = depth.shape
    header = _header(img.t, width=w, height=h, encoding="16UC1", step=2 * w)
    return _with_data(header, depth.data.cast("B"))


def encode_color(img: ColorImage, fmt: ColorFormat, jpeg_quality: int) -> bytes:
    """``foxglove.CompressedImage`` (JPEG) or ``foxglove.RawImage`` (``rgb8``) JSON."""
    rgb = np.ascontiguousarray(img.rgb)
    h, w = rgb.shape[:2]
    if fmt is ColorFormat.RAW:
        header = _header(img.t, width=w, height=h, encoding="rgb8", step=3 * w)
        return _with_data(header, rgb.data.cast("B"))
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    ok, jpeg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality])
    if not ok:
        raise RecordingError("OpenCV could not encode a colour frame as JPEG")
    return _with_data(_header(img.t, format="jpeg"), jpeg.data)


def check_depth(img: DepthImage) -> None:
    """Raise :class:`RecordingError` unless ``depth_mm`` is a 2-D uint16 array."""
    d = img.depth_mm
    if not isinstance(d, np.ndarray) or d.dtype != np.uint16 or d.ndim != 2:
        raise RecordingError(f"depth frame must be a 2-D uint16 array in mm, got {_describe(d)}")


def check_color(img: ColorImage) -> None:
    """Raise :class:`RecordingError` unless ``rgb`` is an H×W×3 uint8 array."""
    c = img.rgb
    if not isinstance(c, np.ndarray) or c.dtype != np.uint8 or c.ndim != 3 or c.shape[2] != 3:
        raise RecordingError(f"colour frame must be an H×W×3 uint8 array, got {_describe(c)}")


def _describe(a: Any) -> str:
    if isinstance(a, np.ndarray):
        return f"{a.dtype} array of shape {a.shape}"
    return type(a).__name__


def _pixels(raw: dict[str, Any]) -> bytes:
    try:
        return pybase64.b64decode(raw["data"], validate=True)
    except (KeyError, TypeError, binascii.Error) as exc:
        raise RecordingError(f"image message without valid base64 data: {exc}") from exc


def _source_time(raw: dict[str, Any]) -> float:
    if "t" in raw:
        return float(raw["t"])
    stamp = raw["timestamp"]
    return stamp["sec"] + stamp["nsec"] * 1e-9


def decode_image(topic: str, schema: str, raw: dict[str, Any]) -> DepthImage | ColorImage:
    """Typed frame of a decoded image message: :class:`DepthImage` on ``/camera/depth``,
    :class:`ColorImage` otherwise. Accepts ``16UC1`` and ``rgb8`` raw images and JPEG/PNG
    compressed ones; raises :class:`RecordingError` for anything else."""
    try:
        t = _source_time(raw)
        data = _pixels(raw)
        if schema == RAW_IMAGE:
            h, w, enc, step = raw["height"], raw["width"], raw["encoding"], raw["step"]
            if enc == "16UC1":
                rows = np.frombuffer(data, dtype="<u2").reshape(h, step // 2)
                depth = rows[:, :w].astype(np.uint16)
                return DepthImage(t=t, depth_mm=depth)
            if enc == "rgb8":
                rows = np.frombuffer(data, dtype=np.uint8).reshape(h, step)
                return ColorImage(t=t, rgb=rows[:, : 3 * w].reshape(h, w, 3).copy())
            raise RecordingError(f"unsupported raw image encoding {enc!r} on {topic}")
        if schema == COMPRESSED_IMAGE:
            buf = np.frombuffer(data, dtype=np.uint8)
            if topic == DepthImage.TOPIC:
                decoded = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
                if decoded is None or decoded.dtype != np.uint16:
                    raise RecordingError(f"{topic}: compressed depth is not a 16-bit image")
                return DepthImage(t=t, depth_mm=decoded)
            bgr = cv2.imdecode(buf, cv2.IMREAD_COLOR)
            if bgr is None:
                raise RecordingError(f"{topic}: could not decode {raw.get('format')!r} image")
            return ColorImage(t=t, rgb=cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    except (KeyError, TypeError, ValueError) as exc:
        raise RecordingError(f"{topic}: malformed {schema} message: {exc}") from exc
    raise RecordingError(f"{topic}: unsupported image schema {schema!r}")
