"""The paper's §4 experiment through the real processes: ``hapteleop experiment``.

:func:`run_experiment` starts a :class:`~station.processes.session.StationSession` (the simulated
drone ``hapteleop drone --sim`` with the given seed or, ``via`` MAVLink, the simulated flight
controller ``hapteleop fc-sim`` with that seed and the MAVLink bridge ``hapteleop drone --fc`` to
it; the recorder writing ``DIR/flight.mcap``; the haptic process with the mock device) and
plays the operator of the paper's timeline
(:func:`~station.training_sim.get_scenario` ``"paper"``): mode requests (arm 12 s, take-off
15 s, land 51 s) and a hand on the mock handle (:func:`paper_hand`: turn toward the box
17–20 s, 0.12 m/s forward 20–28 s, 0.35 m/s pushes 28–32, 41–42.5 and 46–47.5 s), all keyed
to the **drone's telemetry time**, not to the wall clock, so a run does not depend on how fast
the processes start. The flight log is then analysed (:mod:`station.experiment_analysis`):
``summary.json`` and the figures 6–8.

The hand drives the handle through
:meth:`~station.processes.haptic_client.HapticClient.set_hand_target`
at ``hand_rate_hz``; the handle settles where the hand's grip spring balances the centring
spring of the cue, so the hand aims past the handle position whose command is wanted
(:func:`hand_reach`).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from drone_link.estimation.estimator_config import EstimatorKind
from drone_link.link.impairment import RelayConfig
from drone_link.messages import DroneStatus, ModeRequestKind
from drone_link.vehicle.description import DEFAULT_VEHICLE, load_vehicle
from haptics.mock import MockParams
from haptics.scripted_hand import HandWaypoint, ScriptedHand
from station.errors import StationError
from station.processes.drone_via import DroneVia
from station.teleop.force_cue import ForceCueParams
from station.teleop.haptic_loop import HapticLoopConfig
from station.teleop.mapping import device_from_command
from station.teleop.passivity import PassivityParams
from station.teleop.passivity_mode import PassivityMode
from station.training_sim import (
    LatencyPreset,
    OdometryTiming,
    Scenario,
    get_scenario,
    start_option,
)

if TYPE_CHECKING:
    from station.link_client import LinkClient
    from station.processes.haptic_client import HapticClient
    from station.processes.session import StationSession

Progress = Callable[[str], None]
"""Receives one line of progress text."""


class ExperimentError(StationError):
    """The experiment could not run (output exists, the drone stopped answering, ...)."""


@dataclass(frozen=True)
class ExperimentConfig:
    """One run of the experiment.

    out_dir          : folder of ``flight.mcap``, ``summary.json`` and the figures.
    seed             : simulator seed (``hapteleop drone --sim --seed``).
    via              : the simulator behind the link, or fc-sim behind MAVLink and the bridge
                       (the real-vehicle path; the truth is fc-sim's ``LOCAL_POSITION_NED``).
    fc_speed         : ``via`` MAVLink: fc-sim's board seconds per wall second (``fc-sim
                       --speed``; below 1 on a loaded host).
    velocity_source  : what the simulated drone flies on: ``estimate`` (the paper) or ``oracle``
                       (``via`` sim only).
    estimator        : the drone's velocity pipeline, ``paper`` or ``fused``.
    latency          : the simulator's delays, ``default`` or ``none``.
    odometry_time    : the odometry's compute time in the latency, ``budget`` or ``measured``.
    arena            : arena name or file (the paper's 4 m × 6 m room with the box).
    vehicle          : vehicle name or description file (``hapteleop drone --vehicle``).
    overwrite        : replace the outputs of an earlier run in ``out_dir``.
    link_delay       : delay, jitter and loss put on the link (``--link-delay``; None: none).
    passivity        : the force cue's passivity layer (``--passivity``).
    cue              : the force cue's gains (``--k-e``: its mismatch gain; the lab's by
                       default).
    hand_rate_hz     : rate of the hand targets sent to the haptic process [Hz].
    telemetry_timeout_s : abort when the drone's time stops advancing for this long [s].
    """

    out_dir: Path
    seed: int = 0
    via: DroneVia = DroneVia.SIM
    fc_speed: float = 1.0
    velocity_source: str = "estimate"
    estimator: str = "fused"
    latency: str = "default"
    odometry_time: str = "budget"
    arena: str = "paper"
    vehicle: str = DEFAULT_VEHICLE
    overwrite: bool = False
    link_delay: RelayConfig | None = None
    passivity: PassivityMode = PassivityMode.AUTO
    cue: ForceCueParams = field(default_factory=ForceCueParams)
    hand_rate_hz: float = 50.0
    telemetry_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        if self.velocity_source not in ("estimate", "oracle"):
            raise ExperimentError(f"velocity_source must be estimate or oracle, got {self}")
        if self.via is DroneVia.MAVLINK and self.velocity_source != "estimate":
            raise ExperimentError("--velocity-source oracle needs --via sim (a board has no truth)")
        if not 0.0 < self.fc_speed <= 1.0 or (self.fc_speed != 1.0 and self.via is DroneVia.SIM):
            raise ExperimentError(f"fc_speed must be in (0, 1] and needs --via mavlink: {self}")
        choices = (
            ("estimator", self.estimator, EstimatorKind),
            ("latency", self.latency, LatencyPreset),
            ("odometry_time", self.odometry_time, OdometryTiming),
        )
        for name, value, kind in choices:
            if value not in tuple(kind):
                allowed = ", ".join(tuple(kind))
                raise ExperimentError(f"{name} must be one of {allowed}, got {value!r}")
        if not (self.hand_rate_hz > 0.0 and self.telemetry_timeout_s > 0.0):
            raise ExperimentError(f"hand_rate_hz and telemetry_timeout_s must be > 0: {self}")


OUTPUT_NAMES: tuple[str, ...] = (
    "flight.mcap",
    "summary.json",
    "fig6_velocity.png",
    "fig7_obstacle.png",
)
OUTPUT_NAMES += ("fig8_yaw_rate.png",)


def hand_reach(loop: HapticLoopConfig, mock: MockParams) -> float:
    """Ratio hand target / handle position at rest: grip spring k_h against the cue's centring
    spring K_p (≤ 0) gives p = k_h / (k_h − K_p) · target."""
    k_h = mock.hand_stiffness_N_per_m
    return (k_h - loop.cue.k_p_N_per_m) / k_h


def _hand_target(v_H, yaw_rate: float, loop: HapticLoopConfig, alpha_rad: float, reach: float):
    p = reach * device_from_command(np.asarray(v_H, dtype=float), yaw_rate, alpha_rad, loop.mapping)
    return (float(p[0]), float(p[1]), float(p[2]))


def paper_hand(
    loop: HapticLoopConfig,
    mock: MockParams,
    scenario: Scenario,
    alpha_rad: float,
    ramp_s: float = 0.3,
) -> ScriptedHand:
    """A hand that flies ``scenario``'s command segments (times in drone time [s]) holding the
    dead-man, for a camera looking ``alpha_rad`` right of the nose (the operator knows where
    the camera looks): for each segment, a minimum-jerk move over ``ramp_s`` to the handle
    position whose command (eq. 6–10, :func:`~station.teleop.mapping.device_from_command`) is the
    segment's, held to the segment's end, then back to the centre unless the next segment
    follows."""
    held = 1 << loop.deadman_button
    reach = hand_reach(loop, mock)
    centre = (0.0, 0.0, 0.0)
    points = [HandWaypoint(0.0, centre, held)]
    for seg in scenario.segments:
        target = _hand_target(seg.v_des_H, seg.yaw_rate, loop, alpha_rad, reach)
        if seg.t_start > points[-1].t:
            points.append(HandWaypoint(seg.t_start, points[-1].p_D, held))
        points.append(HandWaypoint(seg.t_start + ramp_s, target, held))
        points.append(HandWaypoint(seg.t_end, target, held))
        points.append(HandWaypoint(seg.t_end + ramp_s, centre, held))
    merged: list[HandWaypoint] = []
    for w in points:  # a segment that starts where the previous ends skips the centre
        if merged and w.t <= merged[-1].t:
            merged[-1] = HandWaypoint(merged[-1].t, w.p_D, held)
        else:
            merged.append(w)
    return ScriptedHand(merged)


def demo_hand(loop: HapticLoopConfig, alpha_rad: float) -> ScriptedHand:
    """The paper's hand pattern from script time 0 (``hapteleop train --demo``) for a camera
    looking ``alpha_rad`` right of the nose: the paper scenario's segments shifted so that the
    turn toward the box starts at 0.5 s."""
    scenario = get_scenario("paper", alpha_rad)
    first = scenario.segments[0].t_start - 0.5
    shifted = Scenario(
        name="demo",
        duration_s=scenario.duration_s - first,
        segments=tuple(
            type(s)(s.t_start - first, s.t_end - first, s.v_des_H, s.yaw_rate)
            for s in scenario.segments
        ),
    )
    return paper_hand(loop, MockParams(), shifted, alpha_rad)


def _mode_schedule(scenario: Scenario) -> list[tuple[float, ModeRequestKind]]:
    """The scenario's flight events as the operator's mode requests, in time order."""
    return sorted((t, ModeRequestKind(event.value)) for t, event in scenario.events)


@dataclass(frozen=True)
class FlightTiming:
    """Drone time and wall time at the first and last telemetry the operator saw [s]."""

    t_drone_start: float
    t_drone_end: float
    wall_s: float

    @property
    def realtime_factor(self) -> float:
        """Simulated time / wall time of the flight."""
        return (self.t_drone_end - self.t_drone_start) / self.wall_s


def _haptics(config: ExperimentConfig) -> tuple[HapticLoopConfig, MockParams]:
    """The haptic loop (α comes from the drone's camera_info) and the mock handle."""
    loop = HapticLoopConfig(cue=config.cue, passivity=PassivityParams(mode=config.passivity))
    return loop, MockParams()


def _prepare_out_dir(config: ExperimentConfig) -> Path:
    out = config.out_dir
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"--out {out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    existing = [out / n for n in OUTPUT_NAMES if (out / n).exists()]
    if existing and not config.overwrite:
        raise ExperimentError(f"{existing[0]} exists: choose another --out or pass --force")
    for path in existing:
        path.unlink()
    return out / "flight.mcap"


def fly(config: ExperimentConfig, log: Path, progress: Progress) -> FlightTiming:
    """Run the session and play the paper's operator on the drone's clock; returns the timing
    once the scenario's duration has passed in drone time (the processes are stopped then)."""
    from haptics.device import DeviceKind
    from station.link_client import ClientConfig, LinkClient
    from station.processes.haptic_server import HapticOptions
    from station.processes.session import SessionConfig, StationSession

    vehicle = load_vehicle(config.vehicle)
    scenario = get_scenario("paper", vehicle.mount.heading_rad)
    loop, mock = _haptics(config)
    hand = paper_hand(loop, mock, scenario, vehicle.mount.heading_rad)
    drone_args: tuple[str, ...] = (
        "--arena",
        config.arena,
        "--velocity-source",
        config.velocity_source,
    )
    drone_args += ("--vehicle", vehicle.source)
    drone_args += (
        "--estimator",
        config.estimator,
        "--latency",
        config.latency,
        "--odometry-time",
        config.odometry_time,
    )
    drone_args += (
        "--seed",
        str(config.seed),
        start_option(scenario),
    )
    session_config = SessionConfig(
        training=True,
        via=config.via,
        fc_speed=config.fc_speed,
        drone_args=drone_args,
        drone_timeout_s=60.0 if config.via is DroneVia.MAVLINK else 30.0,
        haptic=HapticOptions(device=DeviceKind.MOCK, loop=loop, mock=mock),
        record=log,
        link_delay=config.link_delay,
        metadata={
            "mode": "experiment",
            "scenario": scenario.name,
            "seed": str(config.seed),
            "via": config.via.value,
            "arena": config.arena,
            "vehicle": vehicle.name,
            "vehicle_sha256": vehicle.sha256,
            "velocity_source": config.velocity_source,
            "estimator": config.estimator,
            "latency": config.latency,
            "odometry_time": config.odometry_time,
        },
    )
    drone = (
        "fc-sim and the MAVLink bridge" if config.via is DroneVia.MAVLINK else "the simulated drone"
    )
    progress(f"experiment: starting {drone}, the recorder and the haptic loop ...")
    with StationSession(session_config) as session:
        assert session.drone is not None  # set by start() outside training
        monitor = LinkClient(session.drone, config=ClientConfig(send_commands=False)).start()
        client = session.haptic_client()
        try:
            return _play(config, scenario, hand, (session, monitor, client), progress)
        finally:
            client.close()
            monitor.stop()


def _play(
    config: ExperimentConfig,
    scenario: Scenario,
    hand: ScriptedHand,
    running: tuple[StationSession, LinkClient, HapticClient],
    progress: Progress,
) -> FlightTiming:
    """The operator's loop: mode requests and hand targets at the drone's telemetry time."""
    session, monitor, client = running
    schedule = _mode_schedule(scenario)
    period = 1.0 / config.hand_rate_hz
    first: tuple[float, float] | None = None
    last_t, last_change = -math.inf, time.monotonic()
    next_report = 0.0
    while True:
        got = monitor.latest(DroneStatus.TOPIC)
        now = time.monotonic()
        if got is not None and got.message.t > last_t:
            last_t, last_change = got.message.t, now
            if first is None:
                first = (last_t, now)
        if session.drone_returncode is not None:
            raise ExperimentError(
                f"the simulated drone exited with code {session.drone_returncode}"
            )
        if now - last_change > config.telemetry_timeout_s:
            raise ExperimentError(f"the drone's time stopped at {last_t:.2f} s")
        if first is not None:
            while schedule and schedule[0][0] <= last_t:
                t_req, request = schedule.pop(0)
                progress(f"experiment: t = {last_t:5.2f} s: {request.value} (due {t_req:g} s)")
                client.request_mode(request)
            client.set_hand_target(hand.target(last_t))
            if last_t >= next_report:
                status = got.message if got is not None else None
                mode = status.mode.value if isinstance(status, DroneStatus) else "?"
                progress(f"experiment: t = {last_t:5.1f} / {scenario.duration_s:g} s ({mode})")
                next_report += 5.0
            if last_t >= scenario.duration_s:
                return FlightTiming(first[0], last_t, now - first[1])
        time.sleep(period)


def teleop_summary(config: ExperimentConfig) -> dict[str, object]:
    """The teleoperation figures (:mod:`station.teleop_metrics`) of the flight log in
    ``config.out_dir``, with the scripted hand's releases and the run's cue gains."""
    from station.teleop_metrics import releases_of, teleop_figures

    vehicle = load_vehicle(config.vehicle)
    scenario = get_scenario("paper", vehicle.mount.heading_rad)
    hand = paper_hand(*_haptics(config), scenario, vehicle.mount.heading_rad)
    lands = [t for t, kind in _mode_schedule(scenario) if kind is ModeRequestKind.LAND]
    t_stop = min(lands, default=scenario.duration_s)
    log = config.out_dir / "flight.mcap"
    return teleop_figures(log, releases_of(hand, t_stop), config.cue, scenario.duration_s)


def run_experiment(config: ExperimentConfig, progress: Progress = print) -> dict[str, object]:
    """Fly the experiment, analyse its log, write ``summary.json`` and the figures; returns
    the summary."""
    from station.experiment_analysis import analyse_log, write_figures

    log = _prepare_out_dir(config)
    timing = fly(config, log, progress)
    progress(f"experiment: analysing {log} ...")
    t_end = get_scenario("paper", load_vehicle(config.vehicle).mount.heading_rad).duration_s
    summary, series = analyse_log(log, t_end)
    summary.update(
        {
            "seed": config.seed,
            "via": config.via.value,
            "fc_speed": config.fc_speed,
            "velocity_source": config.velocity_source,
            "estimator": config.estimator,
            "latency": config.latency,
            "odometry_time": config.odometry_time,
            "realtime_factor": timing.realtime_factor,
            "wall_time_s": timing.wall_s,
            "drone_time_first_seen_s": timing.t_drone_start,
            "link_delay": str(config.link_delay.uplink) if config.link_delay else None,
            "passivity": config.passivity.value,
            "k_e_N_per_m": config.cue.k_e_N_per_m,
            **teleop_summary(config),
        }
    )
    write_figures(series, config.out_dir)
    (config.out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
