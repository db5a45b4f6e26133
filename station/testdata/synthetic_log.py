"""Synthetic flight logs with every topic at its rate, for replay tests and benchmarks.

:func:`synthetic_flight` yields, in time order, what a flight records: IMU and haptic state at
1 kHz, command, ground truth and yaw rate at 100 Hz, estimate and obstacle at 30 Hz, status at
10 Hz, depth + colour frames at 30 Hz and the drone's camera description (the MK-Quadro's
camera at the frames' size) at 1 Hz (rates of :class:`LogRates`). Values are smooth
functions of time plus seeded noise; camera frames are cycled from the ``frames`` given (real
ones compress like real ones). :func:`write_synthetic_log` writes them with a
:class:`~drone_link.flightlog.FlightLogWriter`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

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
    Imu,
    Message,
    ModeRequest,
    ModeRequestKind,
    Obstacle,
    YawRate,
)
from drone_link.vehicle.description import default_vehicle
from drone_link.vehicle.info import camera_info

Item = Message | DepthImage | ColorImage
BASE_HZ = 1000
"""The generator's tick; every rate of :class:`LogRates` must be at most this."""


@dataclass(frozen=True)
class LogRates:
    """Rates of the topics [Hz] (0 leaves a topic out)."""

    imu_hz: float = 1000.0
    haptic_hz: float = 1000.0
    command_hz: float = 100.0
    ground_truth_hz: float = 100.0
    yaw_rate_hz: float = 100.0
    estimate_hz: float = 30.0
    obstacle_hz: float = 30.0
    status_hz: float = 10.0
    camera_hz: float = 30.0
    camera_info_hz: float = 1.0

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not 0.0 <= value <= BASE_HZ:
                raise ValueError(f"{name} must be in [0, {BASE_HZ}] Hz, got {value}")


@dataclass(frozen=True)
class FlightEvents:
    """What happens in a synthetic flight (the replay's timeline markers are tested on them).

    modes      : (from time [s], mode) in time order; the status is ``FLYING`` before the first.
    collisions : times [s] at which the status's collision count goes up by one.
    pushes     : (time t_p [s], peak [m/s]): ``v_obs`` x gains
                 ``−peak · exp(−((t − t_p) / PUSH_WIDTH_S)²)``.
    requests   : (time [s], :class:`ModeRequestKind`) of the operator's mode requests.
    """

    modes: tuple[tuple[float, FlightMode], ...] = ()
    collisions: tuple[float, ...] = ()
    pushes: tuple[tuple[float, float], ...] = ()
    requests: tuple[tuple[float, ModeRequestKind], ...] = ()

    def mode_at(self, t: float) -> FlightMode:
        """The flight mode at ``t`` [s]."""
        mode = FlightMode.FLYING
        for start, m in self.modes:
            if start <= t:
                mode = m
        return mode

    def push_at(self, t: float) -> float:
        """The pushes' share of ``v_obs`` x at ``t`` [m/s]."""
        return -sum(peak * math.exp(-(((t - tp) / PUSH_WIDTH_S) ** 2)) for tp, peak in self.pushes)


PUSH_WIDTH_S = 0.2
"""Width of a scripted push [s] (:class:`FlightEvents`)."""
NO_EVENTS = FlightEvents()


def _v(t: float) -> tuple[float, float, float]:
    return (0.3 * math.sin(0.5 * t), 0.2 * math.cos(0.3 * t), 0.05 * math.sin(t))


def _small(kind: str, t: float, rng: np.random.Generator, events: FlightEvents) -> Message:
    n = rng.normal(scale=0.01, size=3)
    vx, vy, vz = _v(t)
    noisy = (vx + n[0], vy + n[1], vz + n[2])
    if kind == "imu_hz":
        return Imu(t=t, gyro=(n[0], n[1], 0.1 * math.sin(t)), accel=(n[0], n[1], -9.81 + n[2]))
    if kind == "haptic_hz":
        p = (0.03 * math.sin(0.5 * t), 0.02 * math.cos(0.3 * t), 0.0)
        return HapticState(t=t, position=p, velocity=(n[0], n[1], 0.0), force=(-1.0, 0.5, 0.0),
                           buttons=1 if math.sin(0.1 * t) > -0.5 else 0)  # fmt: skip
    if kind == "command_hz":
        return Command(t=t, v_des=(vx, vy, vz), yaw_rate=0.1 * math.sin(t))
    if kind == "ground_truth_hz":
        return GroundTruth(t=t, v=(vx, vy, vz), position=(t * 0.01, 0.0, 1.0))
    if kind == "yaw_rate_hz":
        return YawRate(t=t, commanded=0.1 * math.sin(t), measured=0.1 * math.sin(t) + n[2])
    if kind == "estimate_hz":
        return Estimate(t=t, v=noisy, roll=0.01 * n[0], pitch=0.01 * n[1])
    if kind == "obstacle_hz":
        points = tuple((1.2 + 0.1 * k + n[0], 0.1 * k, 0.05) for k in range(3))
        v_obs = (-0.1 * abs(vx) + events.push_at(t), n[1], 0.0)
        return Obstacle(t=t, v_obs=v_obs, points=points)
    collisions = sum(1 for tc in events.collisions if tc <= t)
    mode = events.mode_at(t)
    return DroneStatus(t=t, mode=mode, collisions=collisions, detail=f"synthetic t={t:.1f}")


def synthetic_flight(
    seconds: float,
    rng: np.random.Generator,
    frames: Sequence[tuple[np.ndarray, np.ndarray]],
    rates: LogRates | None = None,
    events: FlightEvents = NO_EVENTS,
) -> Iterator[Item]:
    """Every message of a ``seconds`` long flight in time order; ``frames`` are (depth uint16
    mm, colour uint8 RGB) pairs cycled at ``camera_hz`` (none: no camera topics); ``events``
    shape the status, ``v_obs`` and the operator's requests."""
    rates = rates or LogRates()
    requests = sorted(events.requests)
    camera_kinds = ("camera_hz", "camera_info_hz")
    kinds = [(k, v) for k, v in vars(rates).items() if v > 0 and k not in camera_kinds]
    counts = dict.fromkeys([k for k, _ in kinds] + list(camera_kinds), 0)
    camera_hz = rates.camera_hz if frames else 0.0
    vehicle = default_vehicle()
    camera = vehicle.camera
    if frames:
        height, width = frames[0][0].shape
        camera = camera.resized(width, height)
    for i in range(round(seconds * BASE_HZ) + 1):
        t_tick = i / BASE_HZ
        due: list[tuple[float, str]] = []
        camera_rates = (("camera_hz", camera_hz), ("camera_info_hz", rates.camera_info_hz))
        for kind, hz in (*kinds, *camera_rates):
            while hz > 0 and counts[kind] / hz <= t_tick + 1e-12:
                due.append((counts[kind] / hz, kind))
                counts[kind] += 1
        while requests and requests[0][0] <= t_tick + 1e-12:
            t_request, request = requests.pop(0)
            due.append((t_request, f"request:{request.value}"))
        for t, kind in sorted(due):
            if kind.startswith("request:"):
                yield ModeRequest(t=t, request=kind.removeprefix("request:"))
            elif kind == "camera_hz":
                depth, rgb = frames[counts[kind] % len(frames)]
                yield DepthImage(t=t, depth_mm=depth)
                yield ColorImage(t=t, rgb=rgb)
            elif kind == "camera_info_hz":
                yield camera_info(t, camera, vehicle.mount)
            else:
                yield _small(kind, t, rng, events)


HAPTIC_BATCH = 10
"""Haptic states per batch message (the haptic process publishes 10 per 10 ms)."""


def write_synthetic_log(
    path: str | os.PathLike[str],
    items: Iterator[Item],
    options: WriterOptions | None = None,
    progress: Callable[[float], None] | None = None,
) -> int:
    """Write ``items`` (e.g. :func:`synthetic_flight`) to a new log at ``path`` (replaced if
    it exists), the haptic states in batches of :data:`HAPTIC_BATCH` as the recorder writes
    them; ``progress`` gets the time of every 1000th item [s]. Returns the items written."""
    n = 0
    haptic: list[dict[str, Any]] = []
    with FlightLogWriter(path, options=options, overwrite=True) as log:
        for item in items:
            if isinstance(item, DepthImage):
                log.write_depth(item)
            elif isinstance(item, ColorImage):
                log.write_color(item)
            elif isinstance(item, HapticState):
                haptic.append(item.to_dict())
                if len(haptic) == HAPTIC_BATCH:
                    log.write_haptic_batch(haptic, [s["t"] for s in haptic])
                    haptic = []
            else:
                log.write(item)
            n += 1
            if progress is not None and n % 1000 == 0:
                progress(item.t)
        if haptic:
            log.write_haptic_batch(haptic, [s["t"] for s in haptic])
    return n
