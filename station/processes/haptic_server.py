"""The haptic servo loop in a process of its own: the server side of its IPC.

The GUI's Python threads share one GIL; a 1 kHz loop in the GUI process stalls whenever Qt
paints. So :class:`~station.processes.haptic_client.HapticProcess` spawns
(``multiprocessing`` *spawn*) a process that runs :func:`serve`: it owns the device, a
:class:`~station.link_client.LinkClient` (the station's one command session with the drone:
commands at 100 Hz and the operator's mode requests) and the loop
(:class:`~station.teleop.haptic_loop.HapticLoop`), on a thread under real-time scheduling
where the OS allows it (:mod:`station.processes.realtime`); on the mock, batches of up to 10
paced cycles run in one compiled call without the GIL (:mod:`station.processes.haptic_batch`).
It binds the control and state sockets of the IPC (:mod:`station.processes.haptic_ipc`), takes
at most :data:`CONTROL_PER_CHECK` control messages per check (every return of the cycles: at
least every 10 cycles), and publishes the states, commands, cue and status.

Times ``t`` of the messages are the station's wall clock [s, Unix], read as
``time.perf_counter`` plus an offset fixed at start (:class:`StationClock`), so pacing is
monotonic and the recorder can put them on the drone's clock.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import gc
import logging
import math
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import zmq

from drone_link.link.endpoints import Endpoints
from drone_link.link.security import ClientSecurity
from drone_link.messages import CameraInfo, DroneStatus, Estimate, ModeRequest
from drone_link.vehicle.info import CameraGeometry
from haptics.device import DeviceKind, HapticDevice
from haptics.errors import HapticsError
from haptics.mock import MockDevice, MockParams
from haptics.omega import OmegaConfig
from haptics.scripted_hand import ScriptedHand
from station.processes.child_process import ParentWatch, install_child_signals
from station.processes.haptic_batch import FLAG_ESTIMATE, FLAG_SIZE, MockBatch, PacedCycles
from station.processes.haptic_ipc import (
    CONTROL_MAX_BYTES,
    MODE_HISTORY,
    TOPIC_BATCH,
    TOPIC_CONTROL,
    TOPIC_ERROR,
    TOPIC_STATUS,
    HapticProcessError,
    LoopStatus,
    cue_to_dict,
    pack,
    states_of_rows,
    unpack,
)
from station.processes.realtime import LAST_CPU, pin_to_cpu, reduce_timer_slack, try_realtime
from station.teleop.cycle_kernel import ROW_CUE, ROW_DEADMAN, ROW_SENT, ROW_SIZE, ROW_T
from station.teleop.force_cue import cue_terms
from station.teleop.haptic_control import Control, ControlError, ControlKind, parse_control
from station.teleop.haptic_loop import HapticLoop, HapticLoopConfig
from station.teleop.period_stats import PeriodStats

GIL_SWITCH_S = 2e-4
"""The process's GIL switch interval [s] (Python's default 5 ms): how long the loop waits at
most for a link thread busy in Python code before the interpreter makes it let go."""

if TYPE_CHECKING:
    from station.link_client import LinkClient

CONTROL_PER_CHECK = 50
"""Control messages taken per check (at least every 10 cycles); the rest wait for the next."""
_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class HapticOptions:
    """What the user (or a script) chooses for the haptic process; the endpoints are not among
    them: whoever starts the process allocates those (:class:`HapticProcessConfig`).

    device         : which device to open (mock for training).
    loop           : rates, mapping gains, force cue, α, dead-man bit.
    forces_on      : enable forces at start (ramped in over the device's ramp time).
    scripted_hand  : mock only: a hand script, started by
        :meth:`~station.processes.haptic_client.HapticClient.start_script`.
    mock, omega    : parameters of the mock device and of the omega.6 driver.
    publish_hz, status_hz : rates of the state batches and of :class:`LoopStatus` [Hz].
    realtime_priority : SCHED_FIFO priority (1–99) of the loop thread where the OS allows it
        (Linux: root or an ``rtprio`` limit); None: normal scheduling. Falls back silently to
        normal scheduling; :attr:`LoopStatus.realtime` tells which one runs.
    loop_cpu       : CPU the loop thread is pinned to: :data:`LAST_CPU` (default) the
        highest-numbered CPU this process may use when it may use more than one (fewer
        periods > 5 ms than unpinned: docs/haptics.md, Loop timing),
        a number for that CPU, None for no pinning. Other threads (the
        link's, ZeroMQ's) are not pinned.
    """

    device: DeviceKind = DeviceKind.MOCK
    loop: HapticLoopConfig = field(default_factory=HapticLoopConfig)
    forces_on: bool = True
    scripted_hand: ScriptedHand | None = None
    mock: MockParams = field(default_factory=MockParams)
    omega: OmegaConfig = field(default_factory=OmegaConfig)
    publish_hz: float = 100.0
    status_hz: float = 10.0
    realtime_priority: int | None = 10
    loop_cpu: int | None = LAST_CPU


@dataclass(frozen=True)
class HapticProcessConfig:
    """Everything the haptic process is started with (picklable: it crosses the spawn).

    control_url, state_url : IPC endpoints the process binds (allocated by the starter:
        :class:`~station.processes.session.StationSession` puts them in its run directory).
    options        : what the user chose (:class:`HapticOptions`).
    link, security : the drone to command and the link's keys (None: no link, commands go
        nowhere; no CURVE).
    """

    control_url: str
    state_url: str
    options: HapticOptions = field(default_factory=HapticOptions)
    link: Endpoints | None = None
    security: ClientSecurity | None = None


class StationClock:
    """``time.perf_counter`` shifted to the wall clock at construction [s, Unix time]."""

    def __init__(self) -> None:
        self.offset_s = time.time() - time.perf_counter()
        """Station time minus ``time.perf_counter()`` [s] (the loop adds it to the pacer's
        ``perf_counter`` times instead of calling the clock: one Python call less a cycle)."""

    def __call__(self) -> float:
        return time.perf_counter() + self.offset_s


def _open_device(options: HapticOptions) -> HapticDevice:
    if options.device is DeviceKind.MOCK:
        return MockDevice(options.mock)
    from haptics.omega import OmegaDevice

    return OmegaDevice(options.omega)


class HapticServer:
    """State of the running haptic process (one thread owns everything)."""

    def __init__(self, config: HapticProcessConfig, parent_pid: int, stop: threading.Event) -> None:
        self.config = config
        self.stop = stop
        self.watch = ParentWatch(parent_pid)
        self.clock = StationClock()
        self.context = zmq.Context()
        self.control = self.context.socket(zmq.PULL)
        self.control.linger = 0
        self.control.maxmsgsize = CONTROL_MAX_BYTES
        self.control.bind(config.control_url)
        self.state = self.context.socket(zmq.PUB)
        self.state.linger = 0
        self.state.sndhwm = 100_000
        self.state.bind(config.state_url)
        self.device = _open_device(config.options)
        self.link: LinkClient | None = None
        self.loop: HapticLoop | None = None
        self._paced: tuple[PeriodStats, np.ndarray, PacedCycles] | None = None
        self.realtime = False
        self.cpu: int | None = None
        self.deadman_override: bool | None = None
        self.mode_seq = 0
        self.mode_requests: collections.deque[dict[str, Any]] = collections.deque(
            maxlen=MODE_HISTORY
        )
        self.hand_held = False
        self.rejected = 0
        self._next_reject_log = -math.inf

    def run(self, ready) -> None:
        from station.link_client import ClientConfig, LinkClient

        cfg = self.config
        try:
            self.device.open()
            if cfg.link is not None:
                topics = (Estimate.TOPIC, CameraInfo.TOPIC, DroneStatus.TOPIC, "/drone/heartbeat")
                self.link = LinkClient(
                    cfg.link, config=ClientConfig(topics=topics, history=1), security=cfg.security
                ).start()
            send = self.link.set_command if self.link is not None else None
            self.loop = HapticLoop(self.device, cfg.options.loop, send)
            self._paced = self._cycles(self.loop)
            if cfg.options.forces_on:
                self.device.enable_force(True, self.clock())
            ready.send(("ok", os.getpid()))
            try:
                self._serve()
            except HapticsError as exc:  # e.g. the device was unplugged: tell the GUI, exit 1
                self._send(pack(TOPIC_ERROR, {"text": f"haptic device: {exc}"}))
                raise
        finally:
            self.device.close()
            if self.link is not None:
                self.link.stop()
            self.context.destroy(linger=100)

    def _serve(self) -> None:
        cfg, loop = self.config.options, self.loop
        assert loop is not None and self._paced is not None
        stats, flags, cycles = self._paced
        publish_dt, status_dt = 1.0 / cfg.publish_hz, 1.0 / cfg.status_hz
        next_publish = next_status = 0.0
        # The cycles' rows since the last batch (preallocated; a batch at the latest when full).
        rows = np.zeros((max(16, 2 * math.ceil(cfg.loop.rate_hz / cfg.publish_hz)), ROW_SIZE))
        n_rows = 0
        commands: list[dict[str, Any]] = []
        last_estimate = last_camera = None
        # No automatic collections in the loop (a full one costs milliseconds): the young
        # generations are collected at the status rate below (cost: docs/haptics.md, Servo loop).
        gc.freeze()
        gc.disable()

        priority = cfg.realtime_priority
        self.realtime = try_realtime(priority)
        link_thread = self.link.thread_id if self.link is not None else None
        if priority is not None and self.realtime and link_thread is not None:
            # The link thread holds the GIL while it decodes: at normal scheduling another
            # process could preempt it there and the loop would wait for it (docs/haptics.md).
            try_realtime(max(1, priority - 1), link_thread)
        sys.setswitchinterval(GIL_SWITCH_S)
        reduce_timer_slack()
        self.cpu = pin_to_cpu(cfg.loop_cpu)
        cycle = 0
        while not self.stop.is_set():
            # Up to 10 paced cycles (one for a device behind an SDK); back here after a
            # command is due, or before a cycle when an estimate has arrived.
            n = cycles.run(rows, n_rows)
            n_rows += n
            cycle += n
            if n:
                row = rows[n_rows - 1]
                t = t_row = float(row[ROW_T])
                if row[ROW_SENT]:
                    commands.append(loop.deliver(row).to_dict())
            if cycles.pending:
                t = cycles.pending_t
                flags[FLAG_ESTIMATE] = 0.0
                assert self.link is not None
                got = self.link.latest(Estimate.TOPIC)
                if got is not None and got is not last_estimate:
                    last_estimate = got
                    if isinstance(got.message, Estimate):
                        loop.update_estimate(got.message, t)
            if not n:  # no cycle since the last checks: on to the pending one
                continue
            self._handle_control(t)
            if self.watch.gone(t):
                break
            if self.link is not None:
                status = self.link.latest(DroneStatus.TOPIC)
                if status is not None and isinstance(status.message, DroneStatus):
                    loop.update_mode(status.message.mode)
                camera = self.link.latest(CameraInfo.TOPIC)
                if camera is not None and camera is not last_camera:
                    last_camera = camera
                    if isinstance(camera.message, CameraInfo):
                        self._describe_camera(camera.message)
            if t_row >= next_publish or n_rows == len(rows):
                next_publish = max(next_publish + publish_dt, t_row)
                body = {
                    "states": states_of_rows(rows[:n_rows]),
                    "seq": cycle - n_rows,
                    "commands": commands,
                    "cue": {"t": t_row, **cue_to_dict(cue_terms(row, ROW_CUE))},
                }
                self._send(pack(TOPIC_BATCH, body))
                n_rows, commands = 0, []
            if t_row >= next_status:
                next_status = max(next_status + status_dt, t_row)
                if self.link is not None:
                    loop.on_round_trip(self.link.delay().rtt_p50_s)
                deadman = bool(row[ROW_DEADMAN])
                self._send(pack(TOPIC_STATUS, self._status(t_row, stats, cycles, deadman)))
                gc.collect(1)

    def _cycles(self, loop: HapticLoop) -> tuple[PeriodStats, np.ndarray, PacedCycles]:
        """The period statistics, the arrival flags and the paced cycles of ``loop`` (on the
        mock, the batch kernel is loaded here, before the process reports ready)."""
        stats = PeriodStats(capacity=max(1000, round(10.0 * loop.config.rate_hz)))  # 10 s
        # The link's I/O thread sets FLAG_ESTIMATE when an estimate arrives; the cycles
        # return to Python for it (docs/haptics.md, Servo loop).
        flags = np.zeros(FLAG_SIZE)
        if self.link is not None:
            self.link.flag_arrivals(Estimate.TOPIC, flags, FLAG_ESTIMATE)
        kind = MockBatch if loop.is_mock else PacedCycles
        return stats, flags, kind(loop, stats, flags, self.clock.offset_s)

    def _status(self, t: float, stats: PeriodStats, cycles: PacedCycles, deadman: bool) -> dict:
        loop = self.loop
        assert loop is not None
        s = stats.summary()
        passive = loop.passivity_state()
        status = LoopStatus(
            t=t,
            cycles=s.count,
            rate_hz=1.0 / s.p50_s if s.p50_s > 0 else math.nan,
            p50_s=s.p50_s,
            p99_s=s.p99_s,
            p999_s=s.p999_s,
            max_s=s.max_s,
            gaps=s.gaps,
            overruns=cycles.overruns,
            deadman=deadman,
            forces_on=self.device.force_enabled,
            link_lost=self.link.link_lost if self.link is not None else True,
            estimate_age_s=loop.estimate_age(t),
            realtime=self.realtime,
            cpu=self.cpu,
            rejected=self.rejected,
            alpha_rad=loop.config.alpha_rad,
            passivity=passive.active.value,
            energy_J=passive.energy_J,
            dissipated_J=passive.dissipated_J,
            delivered_J=passive.delivered_J,
        )
        return {**dataclasses.asdict(status), "modes": list(self.mode_requests)}

    def _describe_camera(self, info: CameraInfo) -> None:
        """A camera_info from the drone: map along its heading from now on (eq. 9)."""
        loop = self.loop
        assert loop is not None
        try:
            alpha = CameraGeometry.from_camera_info(info).heading_rad
        except ValueError as exc:
            self._send(pack(TOPIC_ERROR, {"text": f"haptic loop: bad camera_info: {exc}"}))
            return
        if loop.config.alpha_rad is None or not math.isclose(alpha, loop.config.alpha_rad):
            loop.set_config(dataclasses.replace(loop.config, alpha_rad=alpha))

    def _send(self, frames: list[bytes]) -> None:
        with contextlib.suppress(zmq.Again):
            self.state.send_multipart(frames, zmq.NOBLOCK)

    def _handle_control(self, t: float) -> None:
        control = self.control
        for _ in range(CONTROL_PER_CHECK):
            if not cast(int, control.getsockopt(zmq.EVENTS)) & zmq.POLLIN:
                return
            frames = control.recv_multipart(zmq.NOBLOCK)
            try:
                topic, body = unpack(frames)
                if topic != TOPIC_CONTROL:
                    raise ControlError(f"not a control message: topic {topic!r:.40}")
                self._apply(parse_control(body), t)
            except (ControlError, HapticProcessError) as exc:
                self._reject(str(exc), t)

    def _reject(self, reason: str, t: float) -> None:
        """Count, report (``error``) and log (at most once a second) a rejected message."""
        self.rejected += 1
        self._send(pack(TOPIC_ERROR, {"text": f"control message rejected: {reason}"}))
        if t >= self._next_reject_log:
            self._next_reject_log = t + 1.0
            _log.warning(
                "haptic process: control message rejected (%d so far): %s", self.rejected, reason
            )

    def _mock(self) -> MockDevice:
        if not isinstance(self.device, MockDevice):
            raise HapticProcessError("hand targets and the dead-man toggle are for the mock only")
        return self.device

    def _apply(self, control: Control, t: float) -> None:
        loop = self.loop
        assert loop is not None
        kind = control.kind
        if kind is ControlKind.HAND:
            mock = self._mock()
            mock.set_hand_target(control.p_D)
            self.hand_held = control.p_D is not None
            self._update_mock_buttons(mock)
        elif kind is ControlKind.DEADMAN:
            mock = self._mock()
            self.deadman_override = control.pressed
            self._update_mock_buttons(mock)
        elif kind is ControlKind.FORCES:
            self.device.enable_force(control.on, t)
        elif kind is ControlKind.CONFIG:  # the operator's gains; α stays the drone's
            assert control.config is not None
            loop.set_config(dataclasses.replace(control.config, alpha_rad=loop.config.alpha_rad))
        elif kind is ControlKind.MODE:
            if self.link is None:
                raise HapticProcessError("no drone link: mode requests cannot be sent")
            assert control.request is not None
            self.link.request_mode(control.request)
            self.mode_seq += 1
            entry = {
                "seq": self.mode_seq,
                **ModeRequest(t=t, request=control.request.value).to_dict(),
            }
            self.mode_requests.append(entry)
        elif kind is ControlKind.SCRIPT_START:
            self._mock()
            hand = self.config.options.scripted_hand
            if hand is None:
                raise HapticProcessError("no scripted hand configured")
            loop.start_script(hand, t)
        elif kind is ControlKind.STOP:
            self.stop.set()

    def _update_mock_buttons(self, mock: MockDevice) -> None:
        loop = self.loop
        assert loop is not None
        held = self.hand_held if self.deadman_override is None else self.deadman_override
        mock.set_buttons((1 << loop.config.deadman_button) if held else 0)


def serve(config: HapticProcessConfig, ready, parent_pid: int) -> None:
    stop = threading.Event()
    install_child_signals(stop)
    try:
        HapticServer(config, parent_pid, stop).run(ready)
    except Exception as exc:  # reported to the parent, which raises it as a user error
        with contextlib.suppress(OSError, BrokenPipeError):
            ready.send(("error", f"{type(exc).__name__}: {exc}"))
        raise
