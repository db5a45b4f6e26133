"""Fixtures of the flight-log tests: seeded sample flights, real camera frames, equality."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import pytest

from drone_link.flightlog import FlightLogWriter, WriterOptions
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    HapticState,
    Health,
    Imu,
    Obstacle,
    YawRate,
)


def _v(rng: np.random.Generator) -> tuple[float, float, float]:
    x, y, z = rng.normal(size=3).tolist()
    return (x, y, z)


def sample_flight(
    rng: np.random.Generator,
    seconds: float,
    *,
    frames: Sequence[tuple[np.ndarray, np.ndarray]] = (),
    camera_hz: float = 30.0,
) -> list[object]:
    """Every topic at its rate (IMU 1 kHz, haptic 500 Hz, command 100 Hz, ...) in write order;
    camera frames cycled from ``frames`` (depth mm, rgb) at ``camera_hz`` if given."""
    items: list[object] = []
    n_frames = round(seconds * camera_hz) if frames else 0
    k = 0
    for i in range(round(seconds * 1000)):
        t = i / 1000.0
        while k < n_frames and k / camera_hz <= t:
            depth, rgb = frames[k % len(frames)]
            items.append(DepthImage(t=k / camera_hz, depth_mm=depth))
            items.append(ColorImage(t=k / camera_hz, rgb=rgb))
            k += 1
        items.append(Imu(t=t, gyro=_v(rng), accel=_v(rng)))
        if i % 2 == 0:
            items.append(
                HapticState(t=t, position=_v(rng), velocity=_v(rng), force=_v(rng), buttons=i % 4)
            )
        if i % 10 == 0:
            items.append(Command(t=t, v_des=_v(rng), yaw_rate=float(rng.normal())))
            items.append(
                GroundTruth(t=t, v=_v(rng), position=_v(rng), roll=0.1, pitch=-0.2, yaw=3.0)
            )
            items.append(YawRate(t=t, commanded=float(rng.normal()), measured=0.5))
        if i % 33 == 0:
            items.append(
                Estimate(
                    t=t,
                    v=_v(rng),
                    roll=float(rng.normal()),
                    pitch=float(rng.normal()),
                    omega=_v(rng),
                    health=Health.DEGRADED if i % 66 else Health.OK,
                    confidence=float(rng.uniform()),
                )
            )
            items.append(Obstacle(t=t, v_obs=_v(rng), points=tuple(_v(rng) for _ in range(3))))
        if i % 500 == 0:
            items.append(DroneStatus(t=t, mode=FlightMode.FLYING, collisions=i, detail="ok ü"))
    return items


def write_items(path: Path, items: Sequence[object], **kwargs: object) -> Path:
    """Write ``items`` with a :class:`FlightLogWriter` (``kwargs`` go to the writer). The
    writer's wall clock stands still unless given: chunks then follow log time only, however
    slowly a loaded host writes them."""
    kwargs.setdefault("clock", lambda: 0.0)
    with FlightLogWriter(path, **kwargs) as w:  # type: ignore[arg-type]
        for item in items:
            w.write_item(item)
    return path


def same(a: object, b: object) -> bool:
    """Exact equality, comparing image arrays element-wise."""
    if type(a) is not type(b):
        return False
    if isinstance(a, DepthImage):
        return a.t == b.t and np.array_equal(a.depth_mm, b.depth_mm)  # type: ignore[attr-defined]
    if isinstance(a, ColorImage):
        return a.t == b.t and np.array_equal(a.rgb, b.rgb)  # type: ignore[attr-defined]
    return a == b


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20130516)


@pytest.fixture
def lossless() -> WriterOptions:
    """Every frame, raw colour: what the file holds is exactly what was written."""
    from drone_link.flightlog import ImagePolicy

    return WriterOptions(images=ImagePolicy.lossless())


def _load_sun3d(shared_data: Path, count: int | None) -> list[tuple[np.ndarray, np.ndarray]]:
    root = shared_data / "sun3d_fragment1"
    out = []
    for depth_path in sorted((root / "depth").glob("*.png"))[:count]:
        depth = cv2.imread(str(depth_path), cv2.IMREAD_UNCHANGED)
        bgr = cv2.imread(str(root / "rgb" / depth_path.name))
        out.append((depth, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)))
    if not out:
        pytest.skip(f"no SUN3D frames under {root}")
    return out


@pytest.fixture(scope="session")
def sun3d_frames(shared_data: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """The first 8 real SUN3D frames: (depth uint16 mm, rgb uint8)."""
    return _load_sun3d(shared_data, 8)


@pytest.fixture(scope="session")
def sun3d_all_frames(shared_data: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """All 50 real SUN3D frames (≈ 1.7 s of camera), for size measurements."""
    return _load_sun3d(shared_data, None)


@pytest.fixture
def small_frames(rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """Two small synthetic frames (80×60) for tests that need many images quickly."""
    return [
        (
            rng.integers(0, 4000, (60, 80), dtype=np.uint16),
            rng.integers(0, 256, (60, 80, 3), dtype=np.uint8),
        )
        for _ in range(2)
    ]


@pytest.fixture
def make_flight():
    """:func:`sample_flight`."""
    return sample_flight


@pytest.fixture
def write_log():
    """:func:`write_items`."""
    return write_items


@pytest.fixture
def same_item():
    """:func:`same`."""
    return same
