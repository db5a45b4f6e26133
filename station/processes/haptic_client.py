"""The parent's side of the haptic process: its handle and the client of its IPC.

:class:`HapticProcess` starts the server (:func:`station.processes.haptic_server.serve`) in a
process of its own and stops it; :class:`HapticClient` speaks the IPC
(:mod:`station.processes.haptic_ipc`) from the GUI or the recorder, never blocking.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import zmq

from drone_link.messages import Command, HapticState, MessageError, ModeRequest, ModeRequestKind
from station.processes.child_process import ChildProcess
from station.processes.haptic_ipc import (
    TOPIC_BATCH,
    TOPIC_CONTROL,
    TOPIC_ERROR,
    TOPIC_STATUS,
    HapticProcessError,
    LoopStatus,
    pack,
    unpack,
)
from station.processes.haptic_server import HapticProcessConfig, serve
from station.teleop.haptic_control import ControlKind
from station.teleop.haptic_loop import HapticLoopConfig


class HapticProcess(ChildProcess):
    """The haptic process: ``start`` returns once the device is open, the sockets are bound
    and the loop runs (else :class:`HapticProcessError`); ``stop`` zeroes the force and
    closes the device (SIGTERM)."""

    error = HapticProcessError
    what = "haptic process"

    def __init__(self, config: HapticProcessConfig) -> None:
        super().__init__(serve, config, "hapteleop-haptic")


@dataclass
class HapticUpdate:
    """Everything received by one :meth:`HapticClient.poll`, oldest first."""

    states: list[HapticState] = field(default_factory=list)
    raw_states: list[dict[str, Any]] = field(default_factory=list)
    """Instead of ``states`` for a client with ``typed_states=False``: the states as the IPC
    carries them (:meth:`HapticState.to_dict` layout, not checked)."""
    lost_states: int = 0
    """1 kHz states the haptic process published that this client never received (gaps in
    the batches' ``seq``; ZeroMQ drops at a high-water mark), since the previous poll."""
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
        self._next_state_seq: int | None = None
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

    def poll(self, max_messages: int = 10_000, *, newest_state_only: bool = False) -> HapticUpdate:
        """Everything received since the previous call (undecodable messages are skipped);
        ``newest_state_only``: of the 1 kHz states only the newest (a display needs no more,
        and decoding the others is most of a poll's cost)."""
        update = HapticUpdate()
        newest: dict[str, Any] | None = None
        for _ in range(max_messages):
            try:
                frames = self._sub.recv_multipart(zmq.NOBLOCK)
            except zmq.Again:
                break
            try:
                topic, body = unpack(frames)
                if topic == TOPIC_BATCH:
                    update.lost_states += self._count_lost(body)
                    if newest_state_only:
                        newest = body["states"][-1] if body["states"] else newest
                    elif self._typed_states:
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
        if newest is not None:
            try:
                update.states.append(HapticState.from_dict(newest))
            except (MessageError, KeyError, TypeError) as exc:
                update.errors.append(f"bad message from the haptic process: {exc}")
        return update

    def _count_lost(self, batch: dict[str, Any]) -> int:
        """States missing before this batch (0 for a batch without ``seq``, and after a
        restart of the haptic process, whose cycles count from 0 again)."""
        seq = batch.get("seq")
        if not isinstance(seq, int) or isinstance(seq, bool):
            return 0
        expected, self._next_state_seq = self._next_state_seq, seq + len(batch["states"])
        return seq - expected if expected is not None and seq > expected else 0
