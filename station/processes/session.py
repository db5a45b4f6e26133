"""Qt-free orchestration of the station's processes for ``train`` / ``fly``.

:class:`StationSession` starts, in this order,

1. for training, the simulated drone ``hapteleop drone --sim`` as a child process on a free
   loopback port pair (its own session, so a Ctrl-C in the terminal reaches this process
   only and the children are stopped in order) or, with :attr:`DroneVia.MAVLINK`, the
   simulated flight controller ``hapteleop fc-sim`` and the MAVLink bridge ``hapteleop drone
   --fc`` to it (two children: the real-vehicle path, docs/real_vehicle.md);
2. the recorder process (:class:`~station.processes.recorder_process.RecorderProcess`) when a log
   path
   is given, so it hears the first commands, under a
   :class:`~station.processes.recorder_supervisor.RecorderSupervisor` that notices its death at once
   and restarts it on a new segment file (:meth:`recording_status`);
3. the haptic process (:class:`~station.processes.haptic_client.HapticProcess`), the one station
   session that commands the drone;
4. with ``foxglove``, the live view for Foxglove
   (:class:`~station.processes.foxglove_server.FoxgloveProcess`), listen-only like the recorder;

and stops them in reverse order (live view; haptic: forces to zero, commands stop and the
drone holds hover; recorder: last data and index; drone). No orphans: :meth:`stop` is
registered with ``atexit``, SIGTERM/SIGHUP to this process stop the children before exiting
(when started on the main thread), and on Linux every child also gets SIGTERM if this process dies
(``PR_SET_PDEATHSIG``). That signal fires when the *thread* that forked the child ends, so
every child is forked on the one launcher thread of :func:`station.processes.child_process.launch`,
which lives as long as the process: :meth:`start` and :meth:`restart_training` may be called
from any thread (a training reset runs on a short-lived one). The GUI connects to
:attr:`haptic_control_url` / :attr:`haptic_state_url` (:meth:`haptic_client`) and,
listen-only, to :attr:`drone`.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import dataclasses
import json
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from drone_link.flightlog import WriterOptions
from drone_link.link.endpoints import Endpoints, free_port_pair, free_udp_port
from drone_link.link.impairment import RelayConfig
from station.errors import StationError
from station.processes.child_process import launch
from station.processes.drone_via import DroneVia
from station.processes.foxglove_server import FoxgloveConfig, FoxgloveProcess
from station.processes.haptic_client import HapticClient, HapticProcess
from station.processes.haptic_server import HapticOptions, HapticProcessConfig
from station.processes.recorder_process import RecorderConfig
from station.processes.recorder_supervisor import RecorderSupervisor, RecordingStatus

if TYPE_CHECKING:
    from drone_link.link.relay import RelayProcess
    from drone_link.link.security import ClientSecurity


class SessionError(StationError):
    """A station process could not be started."""


_SignalHandler = Callable[[int, FrameType | None], Any] | int | None  # signal.getsignal's


@dataclass(frozen=True)
class SessionConfig:
    """What to run.

    training     : start the simulated drone (``hapteleop drone --sim --wait-for-station``: its
                   clock starts at the haptic process's first heartbeat) as a child.
    drone        : the drone to fly when not training (ignored when training).
    security     : CURVE keys of the link to the drone (None: plain), for the haptic process
                   and the recorder.
    via          : training: the simulator, or fc-sim and the MAVLink bridge.
    fc_speed     : ``via`` MAVLink: fc-sim's board seconds per wall second (``fc-sim --speed``).
    drone_args   : extra arguments of ``hapteleop drone --sim`` (e.g. ``("--velocity-source",
                   "oracle", "--arena", "paper")``); with ``via`` MAVLINK, of ``hapteleop
                   fc-sim`` (the simulated world and vehicle), of which the bridge takes
                   ``--vehicle`` and ``--estimator``.
    haptic       : what the user chose for the haptic process; its IPC endpoints and link are
                   allocated here.
    record       : flight-log path (None: no recorder).
    metadata     : extra ``session`` metadata of the log (strings).
    log_options  : chunking / compression / images of the log.
    drone_timeout_s : how long to wait for the simulated drone's first telemetry.
    link_delay   : delay, jitter and loss to put on the link (None: as it is). Training: the
                   simulated drone serves through its relay (``drone --link-delay``); flying:
                   a relay in this process between the station's processes and the drone.
    foxglove     : serve the live topics to Foxglove on this port and host (None: not);
                   the link, the haptic stream and the image policy are filled in here.
    """

    training: bool = True
    via: DroneVia = DroneVia.SIM
    fc_speed: float = 1.0
    drone: Endpoints | None = None
    security: ClientSecurity | None = None
    drone_args: tuple[str, ...] = ()
    haptic: HapticOptions = field(default_factory=HapticOptions)
    record: Path | None = None
    metadata: dict[str, str] = field(default_factory=dict)
    log_options: WriterOptions = field(default_factory=WriterOptions)
    drone_timeout_s: float = 30.0
    link_delay: RelayConfig | None = None
    foxglove: FoxgloveConfig | None = None


def _linux_parent_death_signal() -> None:
    import ctypes

    ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG


class StationSession:
    """Start with :meth:`start` (or ``with``), stop with :meth:`stop` (idempotent)."""

    def __init__(self, config: SessionConfig) -> None:
        self.config = config
        self.drone: Endpoints | None = None if config.training else config.drone
        self.haptic_control_url = ""
        self.haptic_state_url = ""
        self._run_dir: Path | None = None
        self._drone_proc: subprocess.Popen[str] | None = None
        self._drone_log: Path | None = None
        self._fc_sim_proc: subprocess.Popen[str] | None = None
        self._fc_sim_log: Path | None = None
        self._relay: RelayProcess | None = None
        self.recorder: RecorderSupervisor | None = None
        self._recordings: list[RecordingStatus] = []
        self.haptic: HapticProcess | None = None
        self.foxglove: FoxgloveProcess | None = None
        self._previous_handlers: dict[int, _SignalHandler] = {}
        self._stopped = False

    # --- lifecycle -------------------------------------------------------------------------
    def start(self) -> StationSession:
        """Start every process; on any failure stop what was started and raise."""
        atexit.register(self.stop)
        self._install_signal_handlers()
        try:
            self._run_dir = Path(tempfile.mkdtemp(prefix="hapteleop-"))
            self._choose_ipc_urls(self._run_dir)
            if self.config.training:
                self._start_drone(self._run_dir)
            elif self.drone is None:
                raise SessionError("flying needs the drone's endpoints (SessionConfig.drone)")
            else:
                self._start_relay(self.drone)
            self._start_recorder()
            haptic = HapticProcessConfig(
                self.haptic_control_url,
                self.haptic_state_url,
                self.config.haptic,
                link=self.drone,
                security=self._station_security,
            )
            self.haptic = HapticProcess(haptic).start()
            self._start_foxglove()
        except BaseException:
            self.stop()
            raise
        return self

    def stop(self) -> None:
        """Stop haptic, recorder, drone, in that order; remove the run directory."""
        if self._stopped:
            return
        self._stopped = True
        if self.foxglove is not None:
            self.foxglove.stop()
        if self.haptic is not None:
            self.haptic.stop()
        self._stop_recorder()
        self._stop_drone()
        if self._relay is not None:
            self._relay.stop()
        if self._run_dir is not None:
            shutil.rmtree(self._run_dir, ignore_errors=True)
        self._restore_signal_handlers()
        atexit.unregister(self.stop)

    def restart_training(self, drone_args: tuple[str, ...], record: Path | None) -> None:
        """Training reset: a new simulated flight (the drone child restarted with
        ``drone_args`` on the same endpoints) and, when ``record`` is given, a new flight log.
        The haptic process and the GUI's link client stay; ZeroMQ reconnects them. Blocks for
        the drone's start-up (seconds): call it off the GUI thread."""
        if not self.config.training or self.drone is None or self._run_dir is None:
            raise SessionError("only a running training session can be reset")
        self._stop_recorder()
        self._stop_drone()
        self.config = dataclasses.replace(self.config, drone_args=drone_args, record=record)
        self._start_drone(self._run_dir, port=self.drone.port)
        self._start_recorder()

    def __enter__(self) -> StationSession:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # --- for the GUI -----------------------------------------------------------------------
    def haptic_client(self) -> HapticClient:
        """A new client of the haptic process (hand target, gains, mode requests, state)."""
        return HapticClient(self.haptic_control_url, self.haptic_state_url)

    @property
    def log_path(self) -> Path | None:
        """The flight log being written (None without a recorder)."""
        return self.config.record

    def recording_status(self) -> RecordingStatus | None:
        """The current flight log's recording status (None without a recorder)."""
        return None if self.recorder is None else self.recorder.status()

    def recording_loss(self) -> str | None:
        """One line naming the segments of every flight log of this session whose recorder
        died at some time (None when recording was never lost)."""
        current = self.recording_status()
        ended = [*self._recordings, *([current] if current is not None else [])]
        lost = [status.summary() for status in ended if status.lost]
        return "; ".join(lost) if lost else None

    @property
    def pids(self) -> dict[str, int]:
        """Process ids of the children still running: ``haptic``, ``recorder``, ``drone``,
        ``foxglove`` and, via MAVLink, ``fc-sim``."""
        out: dict[str, int] = {}
        if self.haptic is not None and self.haptic.is_alive() and self.haptic.pid is not None:
            out["haptic"] = self.haptic.pid
        if self.recorder is not None and self.recorder.pid is not None:
            out["recorder"] = self.recorder.pid
        if self._drone_proc is not None and self._drone_proc.poll() is None:
            out["drone"] = self._drone_proc.pid
        if self.foxglove is not None and self.foxglove.is_alive() and self.foxglove.pid:
            out["foxglove"] = self.foxglove.pid
        if self._fc_sim_proc is not None and self._fc_sim_proc.poll() is None:
            out["fc-sim"] = self._fc_sim_proc.pid
        return out

    @property
    def drone_returncode(self) -> int | None:
        """Exit code of the simulated drone or, via MAVLink, of whichever of fc-sim and the
        bridge exited (None while they run or when not training)."""
        for proc in (self._drone_proc, self._fc_sim_proc):
            code = None if proc is None else proc.poll()
            if code is not None:
                return code
        return None

    # --- internals -------------------------------------------------------------------------
    def _choose_ipc_urls(self, run_dir: Path) -> None:
        if sys.platform == "win32":
            port = free_port_pair()
            self.haptic_control_url = f"tcp://127.0.0.1:{port}"
            self.haptic_state_url = f"tcp://127.0.0.1:{port + 1}"
        else:
            self.haptic_control_url = f"ipc://{run_dir / 'haptic-control'}"
            self.haptic_state_url = f"ipc://{run_dir / 'haptic-state'}"

    def _stop_drone(self) -> None:
        """The drone (or the bridge), then fc-sim: the board outlives its companion."""
        for proc in (self._drone_proc, self._fc_sim_proc):
            if proc is not None and proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(10.0)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(5.0)

    @property
    def _station_security(self) -> ClientSecurity | None:
        """What the station's processes connect with: none to a local relay (it holds the
        keys for the drone), else the configured keys."""
        return None if self._relay is not None else self.config.security

    def _start_relay(self, drone: Endpoints) -> None:
        """Flying with ``link_delay``: the station's processes connect to a relay."""
        delay = self.config.link_delay
        if delay is None or (delay.uplink.is_none and delay.downlink.is_none):
            return
        from drone_link.link.relay import RelayProcess

        front = Endpoints("127.0.0.1", free_port_pair())
        relay = RelayProcess(front, drone, delay, back_security=self.config.security)
        try:
            self._relay = launch(relay.start)
        except OSError as exc:
            raise SessionError(str(exc)) from None
        self.drone = front

    def _start_drone(self, run_dir: Path, port: int | None = None) -> None:
        port = free_port_pair() if port is None else port
        self.drone = Endpoints("127.0.0.1", port)
        cli = [sys.executable, "-m", "station.cli"]
        bind = ["--bind", f"tcp://127.0.0.1:{port}"]
        if self.config.via is DroneVia.MAVLINK:
            udp_port, camera = free_udp_port(), f"tcp://127.0.0.1:{free_port_pair()}"
            fc_sim = [*cli, "fc-sim", "--mavlink", f"udpin:127.0.0.1:{udp_port}"]
            fc_sim += ["--camera-socket", camera, "--speed", repr(self.config.fc_speed)]
            fc_sim += self.config.drone_args
            self._fc_sim_log = run_dir / "fc-sim.log"
            self._fc_sim_proc = self._launch(fc_sim, self._fc_sim_log)
            args = [*cli, "drone", "--fc", f"mavlink:udpout:127.0.0.1:{udp_port}"]
            args += ["--camera", f"sim:{camera}", "--fc-ground-truth", *bind]
            args += _bridge_args(self.config.drone_args)
        else:
            args = [*cli, "drone", "--sim", "--wait-for-station", *bind, *self.config.drone_args]
        delay = self.config.link_delay
        if delay is not None:
            if delay.uplink != delay.downlink:
                raise SessionError("the simulated drone impairs both directions alike")
            args += ["--link-delay", delay.uplink.to_arg()]
        self._drone_log = run_dir / "drone.log"
        self._drone_proc = self._launch(args, self._drone_log)
        self._wait_for_drone()

    @staticmethod
    def _launch(args: list[str], log_path: Path) -> subprocess.Popen[str]:
        """A child in its own session, stderr to ``log_path``, ended with this process."""
        with open(log_path, "w") as log:
            return launch(
                lambda: subprocess.Popen(
                    args,
                    stdout=subprocess.DEVNULL,
                    stderr=log,
                    text=True,
                    start_new_session=True,
                    preexec_fn=_linux_parent_death_signal if sys.platform == "linux" else None,
                )
            )

    def _check_children(self) -> None:
        """SessionError with the tail of its log when the drone (or fc-sim) exited."""
        children = [(self._drone_proc, self._drone_log, "the simulated drone")]
        children.append((self._fc_sim_proc, self._fc_sim_log, "fc-sim"))
        for proc, log_path, what in children:
            if proc is not None and proc.poll() is not None:
                tail = log_path.read_text()[-400:] if log_path else ""
                raise SessionError(f"{what} exited: {tail.strip()}")

    def _wait_for_drone(self) -> None:
        """Until the drone's telemetry arrives and, via MAVLink, its clock runs (the bridge
        heard the board's IMU: its status time leaves 0)."""
        from drone_link.messages import DroneStatus
        from station.link_client import ClientConfig, LinkClient

        assert self.drone is not None and self._drone_proc is not None
        deadline = time.monotonic() + self.config.drone_timeout_s
        via_mavlink = self.config.via is DroneVia.MAVLINK
        with LinkClient(self.drone, config=ClientConfig(send_commands=False)) as probe:
            while probe.link_lost or (
                via_mavlink
                and ((got := probe.latest(DroneStatus.TOPIC)) is None or got.message.t <= 0.0)
            ):
                self._check_children()
                if time.monotonic() > deadline:
                    raise SessionError(
                        f"no telemetry from the simulated drone within "
                        f"{self.config.drone_timeout_s} s"
                    )
                time.sleep(0.05)

    def _start_foxglove(self) -> None:
        """The live view, listen-only on the link and the haptic stream (docs/gui.md)."""
        if self.config.foxglove is not None:
            config = dataclasses.replace(
                self.config.foxglove,
                link=self.drone,
                security=self._station_security,
                haptic_state_url=self.haptic_state_url,
                images=self.config.log_options.images,
            )
            self.foxglove = FoxgloveProcess(config).start()

    def _start_recorder(self) -> None:
        if self.config.record is not None:
            self.recorder = RecorderSupervisor(self._recorder_config(self.config.record)).start()

    def _stop_recorder(self) -> None:
        if self.recorder is not None:
            self.recorder.stop(timeout_s=15.0)
            self._recordings.append(self.recorder.status())
            self.recorder = None

    def _recorder_config(self, path: Path) -> RecorderConfig:
        loop = self.config.haptic.loop
        metadata = {
            "training": json.dumps(self.config.training),
            "device": self.config.haptic.device.value,
            "drone": json.dumps(dataclasses.asdict(self.drone) if self.drone else None),
            "haptic_loop": json.dumps(dataclasses.asdict(loop)),
            "link_delay": json.dumps(
                dataclasses.asdict(self.config.link_delay) if self.config.link_delay else None
            ),
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            **self.config.metadata,
        }
        return RecorderConfig(
            path=path,
            link=self.drone,
            security=self._station_security,
            haptic_state_url=self.haptic_state_url,
            metadata=metadata,
            options=self.config.log_options,
            close_budget_s=10.0,  # _stop_recorder waits 15 s
        )

    def _install_signal_handlers(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
            if sig is not None and signal.getsignal(sig) in (signal.SIG_DFL, None):
                self._previous_handlers[sig] = signal.getsignal(sig)
                signal.signal(sig, self._on_signal)

    def _restore_signal_handlers(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig, handler in self._previous_handlers.items():
            with contextlib.suppress(ValueError, TypeError):
                signal.signal(sig, handler)
        self._previous_handlers.clear()

    def _on_signal(self, signum: int, frame: object) -> None:
        self.stop()
        raise SystemExit(128 + signum)


def _bridge_args(sim_args: tuple[str, ...]) -> list[str]:
    """The MAVLink bridge's share of the simulated drone's arguments: ``--vehicle`` (the
    companion knows its vehicle) and ``--estimator`` (it runs the estimator); the rest (arena,
    start, seed, latency) describe the simulated world, fc-sim's alone."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--vehicle")
    parser.add_argument("--estimator")
    known, _ = parser.parse_known_args(list(sim_args))
    out: list[str] = []
    for option, value in (("--vehicle", known.vehicle), ("--estimator", known.estimator)):
        if value is not None:
            out += [option, value]
    return out
