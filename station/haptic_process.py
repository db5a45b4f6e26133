"""The haptic servo loop in a process of its own, and its small IPC to the GUI and recorder.

The GUI's Python threads share one GIL; a 1 kHz loop in the GUI process stalls whenever Qt
paints. So :class:`HapticProcess` spawns (``multiprocessing`` *spawn*) a process that owns the
device, a :class:`~station.link_client.LinkClient` (the station's one command session with the
drone: commands at 100 Hz and the operator's mode requests) and the loop
(:class:`~station.haptic_loop.HapticLoop`), paced by :class:`~station.haptic_loop.Pacer`.

IPC (ZeroMQ, ``ipc://`` or loopback ``tcp://``; every payload one MessagePack map with
``"v"`` = :data:`IPC_VERSION`):

* control, GUI → loop, PUSH → PULL at ``control_url``: ``[b"control", {kind, ...}]`` with
  ``kind`` a :class:`~station.haptic_control.ControlKind` — the trainee's hand target on the
  mock device (the mock's dead-man bit is held while the hand holds the pad unless set
  explicitly), dead-man, force enable, loop configuration (gains, α), mode requests, start of
  a scripted hand, stop. Each is checked (:func:`~station.haptic_control.parse_control`)
  before it acts; a rejected one is reported on ``error``, logged (at most once a second)
  and counted in :attr:`LoopStatus.rejected`; at most :data:`CONTROL_PER_CHECK` are taken
  per check (100 Hz) and larger than :data:`CONTROL_MAX_BYTES` are dropped by ZeroMQ, so a
  flood cannot stall the loop;
* state, loop → GUI and recorder, PUB at ``state_url``, at ``publish_hz`` (100 Hz):
  ``[b"batch", {states, commands, cue}]`` with every :class:`HapticState` of the period
  (1 kHz, :func:`state_to_dict`), the commands sent to the link and the cue terms of the
  last cycle (with its ``t``); at ``status_hz`` (10 Hz) ``[b"status", {LoopStatus fields,
  modes}]`` with the last :data:`MODE_HISTORY` mode requests handed to the link
  (:class:`ModeRequest` fields and a sequence number ``seq`` from 1), repeated so that a
  subscriber that joined late (the recorder) still gets the first ones; ``[b"error",
  {text}]`` for rejected control messages.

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
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import msgpack
import zmq

from drone_link.link.endpoints import Endpoints
from drone_link.link.security import ClientSecurity
from drone_link.messages import (
    CameraInfo,
    Command,
    Estimate,
    HapticState,
    MessageError,
    ModeRequest,
    ModeRequestKind,
)
from drone_link.vehicle.info import CameraGeometry
from haptics.device import DeviceKind, HapticDevice
from haptics.errors import HapticsError
from haptics.mock import MockDevice, MockParams
from haptics.omega import OmegaConfig
from haptics.scripted_hand import ScriptedHand
from station.child_process import ChildProcess, ParentWatch, install_child_signals
from station.errors import StationError
from station.force_cue import CueTerms
from station.haptic_control import Control, ControlError, ControlKind, parse_control
from station.haptic_loop import HapticLoop, HapticLoopConfig, Pacer, PeriodStats

if TYPE_CHECKING:
    from station.link_client import LinkClient

IPC_VERSION = 1
"""Version of the control/state IPC layout (independent of the package version)."""
LAST_CPU = -1
"""``HapticProcessConfig.loop_cpu``: the highest-numbered CPU allowed (no pinning on one)."""
MODE_HISTORY = 64
"""Mode requests repeated in every status message (a flight has a handful)."""
TOPIC_CONTROL, TOPIC_BATCH, TOPIC_STATUS, TOPIC_ERROR = b"control", b"batch", b"status", b"error"
CONTROL_PER_CHECK = 50
"""Control messages taken per check (every 10 cycles); the rest wait for the next check."""
CONTROL_MAX_BYTES = 1 << 16
"""Largest control message [bytes] (a loop configuration is ≈ 0.5 KB)."""
_log = logging.getLogger(__name__)


class HapticProcessError(StationError):
    """The haptic process could not start, or a control request is invalid."""


@dataclass(frozen=True)
class HapticProcessConfig:
    """Everything the haptic process needs (picklable: it crosses the spawn).

    device         : which device to open (mock for training).
    loop           : rates, mapping gains, force cue, α, dead-man bit.
    control_url, state_url : IPC endpoints the process binds.
    link, security : the drone to command (None: no link, commands go nowhere).
    forces_on      : enable forces at start (ramped in over the device's ramp time).
    scripted_hand  : mock only: a hand script, started by :meth:`HapticClient.start_script`.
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

    control_url: str
    state_url: str
    device: DeviceKind = DeviceKind.MOCK
    loop: HapticLoopConfig = field(default_factory=HapticLoopConfig)
    link: Endpoints | None = None
    security: ClientSecurity | None = None
    forces_on: bool = True
    scripted_hand: ScriptedHand | None = None
    mock: MockParams = field(default_factory=MockParams)
    omega: OmegaConfig = field(default_factory=OmegaConfig)
    publish_hz: float = 100.0
    status_hz: float = 10.0
    realtime_priority: int | None = 10
    loop_cpu: int | None = LAST_CPU


@dataclass(frozen=True)
class LoopStatus:
    """Health of the running loop (10 Hz): period statistics [s] over the last 10 s, gaps
    above 5 ms and overruns since start, dead-man / force / link state, estimate age [s],
    whether the loop thread runs with real-time (SCHED_FIFO) priority, the CPU it is
    pinned to (None: not pinned), the control messages rejected since start, and the camera
    heading α [rad] of eq. 9 the loop maps with (None until the drone's ``/drone/camera_info``
    has arrived: no motion, no cue)."""

    t: float
    cycles: int
    rate_hz: float
    p50_s: float
    p99_s: float
    p999_s: float
    max_s: float
    gaps: int
    overruns: int
    deadman: bool
    forces_on: bool
    link_lost: bool
    estimate_age_s: float
    realtime: bool
    cpu: int | None = None
    rejected: int = 0
    alpha_rad: float | None = None
    passivity: str = "off"
    """The passivity layer in use (:class:`station.passivity.PassivityMode`)."""
    energy_J: float = 0.0
    """Its energy left [J]; ``dissipated_J`` what it took out, ``delivered_J`` the net energy
    the cue's mismatch term gave the hand since the start [J]."""
    dissipated_J: float = 0.0
    delivered_J: float = 0.0


class StationClock:
    """``time.perf_counter`` shifted to the wall clock at construction [s, Unix time]."""

    def __init__(self) -> None:
        self._offset = time.time() - time.perf_counter()

    def __call__(self) -> float:
        return time.perf_counter() + self._offset


def pack(topic: bytes, body: Mapping[str, Any]) -> list[bytes]:
    """``[topic, msgpack({"v": IPC_VERSION, **body})]``."""
    return [topic, msgpack.packb({"v": IPC_VERSION, **body}, use_bin_type=True)]


def unpack(frames: list[bytes]) -> tuple[bytes, dict[str, Any]]:
    """Inverse of :func:`pack`; raises :class:`HapticProcessError` on a foreign message."""
    if len(frames) != 2:
        raise HapticProcessError(f"expected 2 frames, got {len(frames)}")
    try:
        body = msgpack.unpackb(frames[1], raw=False)
    except (ValueError, msgpack.UnpackException) as exc:
        raise HapticProcessError(f"undecodable IPC payload: {exc}") from exc
    if not isinstance(body, dict) or body.get("v") != IPC_VERSION:
        raise HapticProcessError(f"IPC payload of another version: {body!r:.80}")
    return frames[0], body


_CUE_FIELDS = tuple(f.name for f in dataclasses.fields(CueTerms))


def cue_to_dict(cue: CueTerms) -> dict[str, Any]:
    """JSON/msgpack-ready :class:`CueTerms` (tuples as lists)."""
    return {
        k: list(v) if isinstance(v, tuple) else v
        for k, v in ((k, getattr(cue, k)) for k in _CUE_FIELDS)
    }


def state_to_dict(s: HapticState) -> dict[str, Any]:
    """``s.to_dict()`` as MessagePack encodes it (vectors as tuples), built without
    ``dataclasses.fields`` for every state of the 1 kHz loop."""
    return {
        "t": s.t,
        "position": s.position,
        "velocity": s.velocity,
        "force": s.force,
        "buttons": s.buttons,
    }


def pin_to_cpu(cpu: int | None) -> int | None:
    """Pin the calling thread to ``cpu`` (:data:`LAST_CPU`: the highest allowed, only when
    more than one is allowed); the CPU pinned to, or None (not pinned, or not permitted)."""
    if cpu is None or not hasattr(os, "sched_setaffinity"):
        return None
    allowed = os.sched_getaffinity(0)
    if cpu == LAST_CPU:
        if len(allowed) < 2:
            return None
        cpu = max(allowed)
    try:
        os.sched_setaffinity(0, {cpu})
    except (OSError, ValueError):
        return None
    return cpu


def reduce_timer_slack() -> None:
    """Let the calling thread's sleeps end within 1 µs of their deadline instead of Linux's
    default 50 µs timer slack (SCHED_FIFO has none); nothing elsewhere."""
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(29, 1000, 0, 0, 0)  # PR_SET_TIMERSLACK, ns


def try_realtime(priority: int | None) -> bool:
    """Put the calling thread under SCHED_FIFO at ``priority``; False where not permitted."""
    if priority is None or not hasattr(os, "sched_setscheduler"):
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, ValueError):
        return False
    return True


# --- the child --------------------------------------------------------------------------
def _open_device(config: HapticProcessConfig) -> HapticDevice:
    if config.device is DeviceKind.MOCK:
        return MockDevice(config.mock)
    from haptics.omega import OmegaDevice

    return OmegaDevice(config.omega)


class _Child:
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
        self.device = _open_device(config)
        self.link: LinkClient | None = None
        self.loop: HapticLoop | None = None
        self.script_t0: float | None = None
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
                topics = (Estimate.TOPIC, CameraInfo.TOPIC, "/drone/status", "/drone/heartbeat")
                self.link = LinkClient(
                    cfg.link, config=ClientConfig(topics=topics, history=1), security=cfg.security
                ).start()
            send = self.link.set_command if self.link is not None else None
            self.loop = HapticLoop(self.device, cfg.loop, send)
            if cfg.forces_on:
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
        cfg, loop, clock = self.config, self.loop, self.clock
        assert loop is not None
        pacer = Pacer(1.0 / cfg.loop.rate_hz, cfg.loop.spin_s, clock=clock)
        stats = PeriodStats(capacity=max(1000, round(10.0 * cfg.loop.rate_hz)))  # 10 s
        publish_dt, status_dt = 1.0 / cfg.publish_hz, 1.0 / cfg.status_hz
        next_publish = next_status = 0.0
        states: list[dict[str, Any]] = []
        commands: list[dict[str, Any]] = []
        last_estimate = last_camera = None
        # No automatic collections in the loop (a full one costs milliseconds): the young
        # generations are collected at the status rate below (cost: docs/haptics.md, Servo loop).
        gc.freeze()
        gc.disable()

        self.realtime = try_realtime(cfg.realtime_priority)  # this thread only, not the link's
        reduce_timer_slack()
        self.cpu = pin_to_cpu(cfg.loop_cpu)
        cycle = 0
        while not self.stop.is_set():
            t = pacer.wait()
            stats.tick(t)
            cycle += 1
            if cycle % 10 == 0:
                self._handle_control(t)
                if self.watch.gone(t):
                    break
            hand = cfg.scripted_hand
            if (
                self.script_t0 is not None
                and hand is not None
                and isinstance(self.device, MockDevice)
            ):
                hand.apply(self.device, t - self.script_t0)
            if self.link is not None:
                got = self.link.latest(Estimate.TOPIC)
                if got is not None and got is not last_estimate:
                    last_estimate = got
                    if isinstance(got.message, Estimate):
                        loop.update_estimate(got.message, t)
                if cycle % 10 == 0:
                    camera = self.link.latest(CameraInfo.TOPIC)
                    if camera is not None and camera is not last_camera:
                        last_camera = camera
                        if isinstance(camera.message, CameraInfo):
                            self._describe_camera(camera.message)
            out = loop.step(t)
            states.append(state_to_dict(out.state))
            if out.sent:
                commands.append(out.command.to_dict())
            if t >= next_publish:
                next_publish = max(next_publish + publish_dt, t)
                cue = {"t": t, **cue_to_dict(out.cue)}
                body = {"states": states, "commands": commands, "cue": cue}
                self._send(pack(TOPIC_BATCH, body))
                states, commands = [], []
            if t >= next_status:
                next_status = max(next_status + status_dt, t)
                if self.link is not None:
                    loop.on_round_trip(self.link.stats().delay.rtt_p50_s)
                self._send(pack(TOPIC_STATUS, self._status(t, stats, pacer, out.deadman)))
                gc.collect(1)

    def _status(self, t: float, stats: PeriodStats, pacer: Pacer, deadman: bool) -> dict:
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
            overruns=pacer.overruns,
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
            if self.config.scripted_hand is None:
                raise HapticProcessError("no scripted hand configured")
            self.script_t0 = t
        elif kind is ControlKind.STOP:
            self.stop.set()

    def _update_mock_buttons(self, mock: MockDevice) -> None:
        loop = self.loop
        assert loop is not None
        held = self.hand_held if self.deadman_override is None else self.deadman_override
        mock.set_buttons((1 << loop.config.deadman_button) if held else 0)


def _child_main(config: HapticProcessConfig, ready, parent_pid: int) -> None:
    stop = threading.Event()
    install_child_signals(stop)
    try:
        _Child(config, parent_pid, stop).run(ready)
    except Exception as exc:  # reported to the parent, which raises it as a user error
        with contextlib.suppress(OSError, BrokenPipeError):
            ready.send(("error", f"{type(exc).__name__}: {exc}"))
        raise


# --- the parent's handle ----------------------------------------------------------------
class HapticProcess(ChildProcess):
    """The haptic process: ``start`` returns once the device is open, the sockets are bound
    and the loop runs (else :class:`HapticProcessError`); ``stop`` zeroes the force and
    closes the device (SIGTERM)."""

    error = HapticProcessError
    what = "haptic process"

    def __init__(self, config: HapticProcessConfig) -> None:
        super().__init__(_child_main, config, "hapteleop-haptic")


@dataclass
class HapticUpdate:
    """Everything received by one :meth:`HapticClient.poll`, oldest first."""

    states: list[HapticState] = field(default_factory=list)
    raw_states: list[dict[str, Any]] = field(default_factory=list)
    """Instead of ``states`` for a client with ``typed_states=False``: the states as the IPC
    carries them (:meth:`HapticState.to_dict` layout, not checked)."""
    commands: list[Command] = field(default_factory=list)
    modes: list[ModeRequest] = field(default_factory=list)
    """The operator's mode requests handed to the link since the previous poll (each once),
    stamped when the loop took them."""
    cues: list[dict[str, Any]] = field(default_factory=list)
    """The cue terms (:func:`cue_to_dict`) of the last cycle of each batch, with ``t``."""
    status: LoopStatus | None = None
    errors: list[str] = field(default_factory=list)


class HapticClient:
    """GUI / recorder side of the IPC; never blocks. ``send_control=False``: listen only;
    ``typed_states=False``: the 1 kHz states as dictionaries (:attr:`HapticUpdate.raw_states`,
    for the recorder, which writes them as they are). Use it from one thread (ZeroMQ sockets
    are not thread-safe)."""

    def __init__(
        self,
        control_url: str,
        state_url: str,
        *,
        send_control: bool = True,
        typed_states: bool = True,
    ) -> None:
        self._typed_states = typed_states
        self._context = zmq.Context()
        self._sub = self._context.socket(zmq.SUB)
        self._sub.linger = 0
        self._sub.rcvhwm = 100_000
        self._sub.setsockopt(zmq.SUBSCRIBE, b"")
        self._sub.connect(state_url)
        self._newest_mode_seq = 0
        self._push = None
        if send_control:
            self._push = self._context.socket(zmq.PUSH)
            self._push.linger = 500
            self._push.sndhwm = 1000
            self._push.connect(control_url)

    def close(self) -> None:
        """Close the sockets."""
        self._context.destroy(linger=0)

    def __enter__(self) -> HapticClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _control(self, kind: ControlKind, **body: Any) -> None:
        if self._push is None:
            raise HapticProcessError("this haptic client listens only")
        try:
            self._push.send_multipart(
                pack(TOPIC_CONTROL, {"kind": kind.value, **body}), zmq.NOBLOCK
            )
        except zmq.Again as exc:
            raise HapticProcessError("the haptic process is not answering") from exc

    def set_hand_target(self, p_D: tuple[float, float, float] | None) -> None:
        """Mock: where the trainee's hand pulls the handle [m, D]; None lets go."""
        self._control(ControlKind.HAND, p_D=None if p_D is None else [float(c) for c in p_D])

    def set_deadman(self, pressed: bool | None) -> None:
        """Mock: hold (True) or release (False) the dead-man; None: held while the hand is."""
        self._control(ControlKind.DEADMAN, pressed=pressed)

    def enable_forces(self, on: bool) -> None:
        """Enable (ramped in) or disable the force cue on the device."""
        self._control(ControlKind.FORCES, on=bool(on))

    def set_loop_config(self, config: HapticLoopConfig) -> None:
        """New gains / α / rates (validated in the loop; errors come back in :meth:`poll`)."""
        self._control(ControlKind.CONFIG, config=dataclasses.asdict(config))

    def request_mode(self, request: ModeRequestKind) -> None:
        """Arm / take off / land / emergency stop, through the loop's link session."""
        self._control(ControlKind.MODE, request=ModeRequestKind(request).value)

    def start_script(self) -> None:
        """Start the configured scripted hand now."""
        self._control(ControlKind.SCRIPT_START)

    def request_stop(self) -> None:
        """Ask the loop to stop (the process exits; prefer :meth:`HapticProcess.stop`)."""
        self._control(ControlKind.STOP)

    def poll(self, max_messages: int = 10_000) -> HapticUpdate:
        """Everything received since the previous call (undecodable messages are skipped)."""
        update = HapticUpdate()
        for _ in range(max_messages):
            try:
                frames = self._sub.recv_multipart(zmq.NOBLOCK)
            except zmq.Again:
                break
            try:
                topic, body = unpack(frames)
                if topic == TOPIC_BATCH:
                    if self._typed_states:
                        update.states.extend(HapticState.from_dict(s) for s in body["states"])
                    else:
                        update.raw_states.extend(body["states"])
                    update.commands.extend(Command.from_dict(c) for c in body["commands"])
                    if body["cue"] is not None:
                        update.cues.append(body["cue"])
                elif topic == TOPIC_STATUS:
                    fields = {f.name for f in dataclasses.fields(LoopStatus)}
                    update.status = LoopStatus(**{k: body[k] for k in fields})
                    for entry in body["modes"]:
                        if entry["seq"] > self._newest_mode_seq:
                            self._newest_mode_seq = entry["seq"]
                            update.modes.append(ModeRequest.from_dict(entry))
                elif topic == TOPIC_ERROR:
                    update.errors.append(str(body["text"]))
            except (HapticProcessError, MessageError, KeyError, TypeError) as exc:
                update.errors.append(f"bad message from the haptic process: {exc}")
        return update
