"""The delays of the real system's loop, in simulated time (docs/simulator.md, Latency).

The paper's vehicle (§2, §4) streamed the Xtion over USB to an external PC that ran the dense
odometry and the velocity tracker (TeleKyb) and sent set-points to the MK's low-level board
over a serial line at 115 200 Bd, carried by XBee radios; the board's IMU samples came back
to the PC the same way, for the estimator. :class:`LatencyParams` holds those delays;
:class:`DelayLine` holds what is on its way, due at a physics step of the simulator (the IMU
samples' delay is the estimator's own, :func:`drone_link.estimation.onboard.imu_update`).

The simulator renders a frame at its exposure time ``t_c`` and computes its odometry at once,
but the result is applied at ``t_c + camera_s + compute time`` (the compute time: the budget
``odometry_budget_s`` of the computer that runs it, or the time the frame really took here).
The odometry handles one frame at a time: a frame that would still wait when the next one
arrives is dropped (a queue of one, newest first, like a ROS subscriber with queue size 1).
A slow estimator therefore delays and drops estimates; it never slows the simulated clock.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Generic, TypeVar

T = TypeVar("T")

SERIAL_BAUD = 115_200
"""Baud rate of the serial lines between the PC and the low-level board (paper §2)."""
SERIAL_BITS_PER_BYTE = 10
"""8N1: a start bit, 8 data bits, a stop bit."""
MK_FRAME_BYTES = 22
"""A MikroKopter serial frame of 11–12 data bytes: '#', address, command, 16 characters of
encoded data, 2 of checksum, '\\r' (docs/references.md [R-LATENCY-SERIAL]): one set-point, or
one IMU sample (3 gyro + 3 accelerometer readings of 16 bits)."""
IMU_SAMPLE_S = 0.001
"""Interval of the board's IMU samples [s] (≈ 1 kHz, :mod:`drone_link.sim.imu`)."""


def serial_frame_s(n_bytes: int, baud: int = SERIAL_BAUD) -> float:
    """Time [s] ``n_bytes`` take on a serial line of ``baud`` [Bd] at 8N1."""
    return n_bytes * SERIAL_BITS_PER_BYTE / baud


class OdometryTiming(StrEnum):
    """Compute time of one frame's odometry: a fixed budget (deterministic, the default) or
    the time the frame took on this machine (``MEASURED``; runs then differ)."""

    BUDGET = "budget"
    MEASURED = "measured"


class LatencyPreset(StrEnum):
    """``DEFAULT``: the paper's system (:meth:`LatencyParams.default`); ``NONE``: no delay."""

    DEFAULT = "default"
    NONE = "none"


@dataclass(frozen=True)
class LatencyParams:
    """Delays [s] of the loop (values and sources: docs/simulator.md, docs/references.md
    [R-LATENCY-CAMERA], [R-LATENCY-ODOMETRY], [R-LATENCY-SERIAL], [R-LATENCY-STATION]).

    ``camera_s``: exposure of a frame to its arrival on the computer that runs the odometry;
    ``odometry_budget_s``: that computer's time for one frame's odometry and eq. 2–5 (with
    ``odometry_timing`` ``BUDGET``); ``setpoint_period_s``: interval of the attitude set-points
    sent to the low-level board (0: every control step); ``setpoint_s``: their delay on the
    serial link; ``imu_period_s``: interval of the IMU samples the board sends to the PC's
    estimator (0: every sample); ``imu_s``: their delay on the link (the board's attitude
    controller uses every sample at once); ``station_s``: delay of an operator command from the
    station to the drone.
    """

    camera_s: float = 0.0
    odometry_budget_s: float = 0.0
    odometry_timing: OdometryTiming = OdometryTiming.BUDGET
    setpoint_period_s: float = 0.0
    setpoint_s: float = 0.0
    imu_period_s: float = 0.0
    imu_s: float = 0.0
    station_s: float = 0.0

    def __post_init__(self) -> None:
        values = (
            self.camera_s,
            self.odometry_budget_s,
            self.setpoint_period_s,
            self.setpoint_s,
            self.imu_period_s,
            self.imu_s,
            self.station_s,
        )
        if not all(math.isfinite(v) and 0.0 <= v <= 1.0 for v in values):
            raise ValueError(f"latencies must be in [0, 1] s: {self}")

    @classmethod
    def none(cls) -> LatencyParams:
        """No delay anywhere: every result is used in the step that produced it."""
        return cls()

    @classmethod
    def default(cls) -> LatencyParams:
        """The paper's system as far as it is known (estimates: docs/simulator.md). The IMU
        samples: one frame of :data:`MK_FRAME_BYTES` is 1.91 ms on the line, so the board can
        send every second sample of its 1 kHz IMU (2 ms), with the set-points' delay (the same
        frame over the other XBee pair)."""
        frame_s = serial_frame_s(MK_FRAME_BYTES)
        return cls(
            camera_s=0.050,
            odometry_budget_s=0.030,
            setpoint_period_s=0.010,
            setpoint_s=0.006,
            imu_period_s=IMU_SAMPLE_S * math.ceil(frame_s / IMU_SAMPLE_S),
            imu_s=0.006,
            station_s=0.005,
        )

    @classmethod
    def of_preset(
        cls, preset: LatencyPreset, timing: OdometryTiming = OdometryTiming.BUDGET
    ) -> LatencyParams:
        """:meth:`default` with the odometry ``timing``, or :meth:`none` (no odometry time
        either)."""
        if preset is LatencyPreset.NONE:
            return cls.none()
        return dataclasses.replace(cls.default(), odometry_timing=timing)

    @property
    def preset(self) -> str:
        """``none``, ``default`` or ``custom`` (for logs and summaries; the odometry timing
        is reported on its own)."""
        if self == LatencyParams.none():
            return LatencyPreset.NONE.value
        if dataclasses.replace(self, odometry_timing=OdometryTiming.BUDGET) == self.default():
            return LatencyPreset.DEFAULT.value
        return "custom"


class DelayLine(Generic[T]):
    """Items due at physics steps: :meth:`push` one due at step ``n``, :meth:`pop_due` those
    due by step ``n`` in due order (ties in push order)."""

    def __init__(self) -> None:
        self._heap: list[tuple[int, int, T]] = []
        self._order = itertools.count()

    def __len__(self) -> int:
        return len(self._heap)

    def push(self, n_due: int, item: T) -> None:
        """``item`` becomes due at physics step ``n_due``."""
        heapq.heappush(self._heap, (n_due, next(self._order), item))

    def next_due(self) -> int | None:
        """The step the next item is due at (None when empty)."""
        return self._heap[0][0] if self._heap else None

    def pop_due(self, n: int) -> list[T]:
        """Every item due at or before step ``n``, in due order."""
        out: list[T] = []
        while self._heap and self._heap[0][0] <= n:
            out.append(heapq.heappop(self._heap)[2])
        return out

    def clear(self) -> None:
        """Drop everything on its way."""
        self._heap.clear()


def steps_of(delay_s: float, dt: float) -> int:
    """A delay [s] in whole physics steps of ``dt`` [s], rounded up (a result is never
    early)."""
    return math.ceil(delay_s / dt - 1e-9)
