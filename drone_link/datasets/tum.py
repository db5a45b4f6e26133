"""Reader of RGB-D sequences in the TUM RGB-D benchmark layout (Sturm et al., IROS 2012).

Layout of a sequence directory::

    rgb.txt          "timestamp filename" per line, '#' comments (colour PNG or JPEG)
    depth.txt        "timestamp filename" per line (16-bit PNG, metres = value / depth_scale)
    groundtruth.txt  optional, "timestamp tx ty tz qx qy qz qw" (camera pose in the world)

Colour and depth are associated by nearest timestamp, at most ``max_difference`` [s] apart,
with the greedy scheme of the benchmark's ``associate.py``. Depth 0 and 65535 mean "no
reading" and become 0 m. Trajectories are ``(t, T)`` with ``t`` (N,) [s] and ``T`` (N, 4, 4)
the camera pose ``T_CW`` (camera coordinates to world, :mod:`drone_link.se3` naming).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from drone_link.datasets.association import associate
from drone_link.errors import DroneLinkError
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.se3 import T_from_tum, tum_from_T

TUM_INTRINSICS: dict[str, PinholeIntrinsics] = {
    "fr1": PinholeIntrinsics(517.3, 516.5, 318.6, 255.3),
    "fr2": PinholeIntrinsics(520.9, 521.0, 325.1, 249.7),
    "fr3": PinholeIntrinsics(535.4, 539.2, 320.1, 247.6),
}
"""Calibrated intrinsics of the TUM RGB-D cameras at 640×480 (benchmark web page; fr1/fr2
images are distorted and not rectified, which this pinhole model ignores)."""

TUM_DEPTH_SCALE = 5000.0
"""TUM depth PNG units per metre (other datasets, e.g. SUN3D, use 1000)."""


class DatasetError(DroneLinkError):
    """A dataset directory or file is missing or has the wrong layout."""


def parse_intrinsics(text: str) -> PinholeIntrinsics:
    """A TUM preset name (``fr1``, ``fr2``, ``fr3``) or ``"FX,FY,CX,CY"`` [px] at 640×480."""
    key = text.strip().lower()
    if key in TUM_INTRINSICS:
        return TUM_INTRINSICS[key]
    parts = key.split(",")
    try:
        fx, fy, cx, cy = (float(p) for p in parts)
    except ValueError as exc:
        raise DatasetError(
            f"intrinsics {text!r}: expected fr1, fr2, fr3 or four numbers FX,FY,CX,CY"
        ) from exc
    if not (fx > 0.0 and fy > 0.0 and np.isfinite([cx, cy]).all()):
        raise DatasetError(f"intrinsics {text!r}: focal lengths must be positive")
    return PinholeIntrinsics(fx, fy, cx, cy)


def read_file_list(path: Path) -> list[tuple[float, list[str]]]:
    """Lines ``timestamp field...`` of a TUM list file, sorted by time, comments skipped."""
    if not path.is_file():
        raise DatasetError(f"{path}: file not found")
    entries = []
    for lineno, raw in enumerate(path.read_text().splitlines(), start=1):
        line = raw.replace(",", " ").replace("\t", " ").strip()
        if not line or line.startswith("#"):
            continue
        fields = line.split()
        try:
            t = float(fields[0])
        except ValueError as exc:
            raise DatasetError(f"{path}:{lineno}: bad timestamp {fields[0]!r}") from exc
        if len(fields) < 2:
            raise DatasetError(f"{path}:{lineno}: expected 'timestamp data...'")
        entries.append((t, fields[1:]))
    entries.sort(key=lambda e: e[0])
    return entries


def read_trajectory(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(t, T_CW)`` of a TUM trajectory file: t (N,) [s], T (N, 4, 4)."""
    entries = read_file_list(path)
    t = np.empty(len(entries))
    T = np.empty((len(entries), 4, 4))
    for k, (stamp, fields) in enumerate(entries):
        if len(fields) != 7:
            raise DatasetError(f"{path}: line at t={stamp}: expected 'tx ty tz qx qy qz qw'")
        try:
            v = np.array([float(f) for f in fields])
        except ValueError as exc:
            raise DatasetError(f"{path}: line at t={stamp}: non-numeric pose") from exc
        if not np.isfinite(v).all() or np.linalg.norm(v[3:]) < 1e-9:
            raise DatasetError(f"{path}: line at t={stamp}: invalid pose")
        t[k] = stamp
        T[k] = T_from_tum(v[:3], v[3:])
    return t, T


def write_trajectory(path: Path, t: np.ndarray, T: np.ndarray) -> None:
    """Write ``(t, T)`` as a TUM trajectory (``timestamp tx ty tz qx qy qz qw``)."""
    lines = ["# timestamp tx ty tz qx qy qz qw"]
    for stamp, Tk in zip(t, T, strict=True):
        p, q = tum_from_T(Tk)
        lines.append(f"{stamp:.6f} " + " ".join(f"{x:.9f}" for x in (*p, *q)))
    path.write_text("\n".join(lines) + "\n")


@dataclass(frozen=True)
class TumSequence:
    """An associated RGB-D sequence: frame ``k`` is ``rgb_paths[k]`` with ``depth_paths[k]``.

    ``t`` (N,) holds the colour timestamps [s], ``t_depth`` (N,) those of the associated depth
    maps (up to ``max_difference`` apart: unsynchronised cameras); ``groundtruth`` is
    ``(t, T_CW)`` or None.
    """

    root: Path
    t: np.ndarray
    rgb_paths: tuple[Path, ...]
    depth_paths: tuple[Path, ...]
    depth_scale: float
    groundtruth: tuple[np.ndarray, np.ndarray] | None
    t_depth: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.rgb_paths)

    def read_gray(self, k: int) -> np.ndarray:
        """Colour frame ``k`` as grey float32 in [0, 1], (H, W)."""
        img = cv2.imread(str(self.rgb_paths[k]), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise DatasetError(f"{self.rgb_paths[k]}: cannot read colour image")
        return img.astype(np.float32) * np.float32(1.0 / 255.0)

    def read_rgb(self, k: int) -> np.ndarray:
        """Colour frame ``k`` as RGB uint8, (H, W, 3)."""
        img = cv2.imread(str(self.rgb_paths[k]), cv2.IMREAD_COLOR)
        if img is None:
            raise DatasetError(f"{self.rgb_paths[k]}: cannot read colour image")
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)

    def read_depth(self, k: int) -> np.ndarray:
        """Depth frame ``k`` in metres as float32 (H, W); 0 where there is no reading."""
        raw = cv2.imread(str(self.depth_paths[k]), cv2.IMREAD_UNCHANGED)
        if raw is None:
            raise DatasetError(f"{self.depth_paths[k]}: cannot read depth image")
        if raw.dtype != np.uint16 or raw.ndim != 2:
            raise DatasetError(
                f"{self.depth_paths[k]}: depth must be a 16-bit single-channel PNG, "
                f"got {raw.dtype} with shape {raw.shape}"
            )
        depth = raw.astype(np.float32) * np.float32(1.0 / self.depth_scale)
        depth[raw == 65535] = 0.0
        return depth


def load_sequence(
    root: Path, depth_scale: float = TUM_DEPTH_SCALE, max_difference: float = 0.02
) -> TumSequence:
    """Read the lists of the sequence in ``root`` and associate colour with depth."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"{root}: not a directory")
    if not depth_scale > 0.0:
        raise DatasetError(f"depth scale must be positive, got {depth_scale}")
    rgb = read_file_list(root / "rgb.txt")
    depth = read_file_list(root / "depth.txt")
    pairs = associate([e[0] for e in rgb], [e[0] for e in depth], max_difference)
    if not pairs:
        raise DatasetError(f"{root}: no colour frame has a depth frame within {max_difference} s")
    rgb_paths = tuple(root / rgb[i][1][0] for i, _ in pairs)
    depth_paths = tuple(root / depth[j][1][0] for _, j in pairs)
    for p in (rgb_paths[0], depth_paths[0], rgb_paths[-1], depth_paths[-1]):
        if not p.is_file():
            raise DatasetError(f"{p}: listed in {root} but missing")
    gt_path = root / "groundtruth.txt"
    groundtruth = read_trajectory(gt_path) if gt_path.is_file() else None
    return TumSequence(
        root=root,
        t=np.array([rgb[i][0] for i, _ in pairs]),
        rgb_paths=rgb_paths,
        depth_paths=depth_paths,
        depth_scale=float(depth_scale),
        groundtruth=groundtruth,
        t_depth=np.array([depth[j][0] for _, j in pairs]),
    )


class TumSequenceWriter:
    """Writes an RGB-D sequence in the layout :func:`load_sequence` reads: ``rgb/`` and
    ``depth/`` PNGs named by timestamp, ``rgb.txt``, ``depth.txt`` and, at :meth:`close`,
    ``groundtruth.txt``. Depth PNGs hold metres × ``depth_scale`` (TUM: 5000), 0 = no reading.
    The lists are written only at :meth:`close`, so an interrupted run leaves no sequence
    that looks complete."""

    def __init__(self, root: Path, depth_scale: float = TUM_DEPTH_SCALE) -> None:
        if not depth_scale > 0.0:
            raise DatasetError(f"depth scale must be positive, got {depth_scale}")
        self.root = Path(root)
        self.depth_scale = float(depth_scale)
        for sub in ("rgb", "depth"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)
        self._entries: list[tuple[float, str]] = []

    def add(self, t: float, rgb: np.ndarray, depth_m: np.ndarray) -> None:
        """Frame at time ``t`` [s]: colour (H×W×3 uint8 RGB) and depth [m] (H×W, 0 = none)."""
        name = f"{t:.6f}.png"
        units = np.rint(np.asarray(depth_m, dtype=np.float64) * self.depth_scale)
        if units.max(initial=0.0) >= 65535.0:
            raise DatasetError(
                f"t={t:.6f}: depth {float(depth_m.max()):.2f} m does not fit a 16-bit PNG at "
                f"scale {self.depth_scale:g}"
            )
        for path, image in (
            (self.root / "rgb" / name, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)),
            (self.root / "depth" / name, units.astype(np.uint16)),
        ):
            if not cv2.imwrite(str(path), image):
                raise DatasetError(f"{path}: cannot write")
        self._entries.append((t, name))

    def close(self, groundtruth: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Write the lists and, if given, the ground truth ``(t, T_CW)``."""
        for sub, what in (("rgb", "color images"), ("depth", "depth maps")):
            lines = [f"# {what}", "# timestamp filename"]
            lines += [f"{t:.6f} {sub}/{name}" for t, name in self._entries]
            (self.root / f"{sub}.txt").write_text("\n".join(lines) + "\n")
        if groundtruth is not None:
            write_trajectory(self.root / "groundtruth.txt", *groundtruth)
