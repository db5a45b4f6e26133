"""``hapteleop drone [--sim | --fc mavlink:URL]``: run the drone side as its own process and
serve the link (docs/protocol.md) until SIGINT or SIGTERM: the simulator (estimator and
controllers included, the default) or the bridge to a flight controller over MAVLink, which
runs the estimator and controllers on the companion computer (docs/real_vehicle.md)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from drone_link.camera.source import CameraSourceError
from drone_link.camera.spec import SPEC_FORMS, CameraKind, CameraSpec
from drone_link.cli.arguments import (
    LINK_DELAY_HELP,
    CommandError,
    endpoint,
    finite_floats,
    input_dir,
    input_file,
    link_delay,
)
from drone_link.cli.camera_options import add_sequence_options, open_camera_from_args
from drone_link.cli.simulator_options import CAMERA_SIZES, add_simulator_options
from drone_link.link.endpoints import DEFAULT_PORT

if TYPE_CHECKING:
    from drone_link.link.server import LinkServer
    from drone_link.mavlink.bridge import MavlinkBackend
    from drone_link.sim.arena import Arena
    from drone_link.sim.sim_backend import SimBackend

NAME = "drone"
HELP = "run the drone side (simulator, or a MAVLink flight controller) serving the link"
ORDER = 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hapteleop drone``."""
    backend = parser.add_mutually_exclusive_group()
    backend.add_argument(
        "--sim", action="store_true", help="simulate the vehicle (the default without --fc)"
    )
    backend.add_argument(
        "--fc",
        type=fc_url,
        metavar="mavlink:URL",
        help="fly a PX4 flight controller over MAVLink 2; URL as pymavlink takes it: "
        "udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT, /dev/ttyACM0,921600",
    )
    parser.add_argument(
        "--fc-mode",
        choices=("attitude", "velocity"),
        default="attitude",
        help="with --fc: send the tracker's attitude and thrust (default, the paper's split) or "
        "the velocity command to the board's own velocity controller",
    )
    parser.add_argument(
        "--fc-ground-truth",
        action="store_true",
        help="with --fc: republish the board's LOCAL_POSITION_NED as /drone/ground_truth for "
        "evaluation (fc-sim's is the simulator's truth; never flown on)",
    )
    parser.add_argument(
        "--camera",
        type=camera_choice,
        default=None,
        metavar="SPEC",
        help=f"with --sim: the camera resolution ({', '.join(CAMERA_SIZES)}; default the "
        f"vehicle's); with --fc: the RGB-D source, {SPEC_FORMS} (sim: is fc-sim's camera "
        "socket; the others' stamps are mapped to the board's clock by TIMESYNC)",
    )
    add_sequence_options(parser)
    parser.add_argument(
        "--bind",
        type=endpoint,
        default=f"tcp://127.0.0.1:{DEFAULT_PORT}",
        help=f"tcp://HOST:PORT: commands on PORT, telemetry on PORT+1 "
        f"(default loopback:{DEFAULT_PORT})",
    )
    add_simulator_options(parser, camera=False)
    parser.add_argument(
        "--wait-for-station",
        action="store_true",
        help="with --sim: hold the simulator (landed, its clock at 0) until the first message "
        "of a station (heartbeat, command) arrives, so the flight's time starts when the "
        "station is there, however long it takes to start (train and experiment do this); "
        "without it the simulator starts at once",
    )
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument("--realtime", action="store_true", help="pace to the wall clock (default)")
    pace.add_argument("--fast", action="store_true", help="run as fast as possible")
    add_start_option(parser)
    parser.add_argument("--secret-key", type=Path, help="drone CURVE secret key (hapteleop keys)")
    parser.add_argument(
        "--authorized-keys", type=Path, help="folder of station public keys (*.key) allowed in"
    )
    parser.add_argument(
        "--link-delay", type=link_delay, metavar="MS[,JITTER_MS[,LOSS_PCT]]", help=LINK_DELAY_HELP
    )
    parser.add_argument(
        "--allow-insecure",
        action="store_true",
        help="bind a non-loopback address without CURVE (anyone on the network could fly)",
    )


def fc_url(text: str) -> str:
    """``type=`` of ``--fc mavlink:URL``: the pymavlink URL."""
    if not text.startswith("mavlink:") or not text.removeprefix("mavlink:"):
        raise argparse.ArgumentTypeError(f"wants mavlink:URL, got {text!r}")
    return text.removeprefix("mavlink:")


def camera_choice(text: str) -> str | CameraSpec:
    """``type=`` of ``--camera``: a simulator resolution (str) or a source spec."""
    if text in CAMERA_SIZES:
        return text
    try:
        return CameraSpec.parse(text)
    except CameraSourceError as exc:
        raise argparse.ArgumentTypeError(
            f"wants {' or '.join(CAMERA_SIZES)} (--sim) or a source (--fc): {exc}"
        ) from None


def add_start_option(parser: argparse.ArgumentParser) -> None:
    """``--start X,Y,YAW_DEG``: where the simulated vehicle stands at start."""
    parser.add_argument(
        "--start",
        type=finite_floats(3, "X,Y,YAW_DEG"),
        default="-1.5,1.0,0",
        metavar="X,Y,YAW_DEG",
        help="start on the floor of the arena, in W [m, m, deg] (default -1.5,1.0,0; pass "
        "negative values as --start=-1.5,1.0,0)",
    )


def check_start(arena: Arena, x_m: float, y_m: float, rest_height_m: float) -> None:
    """CommandError unless the drone can stand at ``(x_m, y_m)`` in W: inside the room, not in
    a box."""
    import numpy as np

    if not arena.clearance(np.array([x_m, y_m, rest_height_m])) > 0.0:
        (x_lo, y_lo, _), (x_hi, y_hi, _) = arena.room.min_m, arena.room.max_m
        raise CommandError(
            f"--start {x_m:g},{y_m:g} is not free floor in arena {arena.name!r} (outside its "
            f"room x {x_lo:g}..{x_hi:g} m, y {y_lo:g}..{y_hi:g} m, or inside a box)"
        )


def run(args: argparse.Namespace) -> int:
    """Build the backend (simulator or MAVLink bridge), serve it, shut down cleanly on a
    signal."""
    from drone_link.link.relay import impaired_front
    from drone_link.link.security import check_bind_policy, load_server_security
    from drone_link.link.server import LinkServer

    endpoints = args.bind
    security = None
    if args.secret_key or args.authorized_keys:
        if not (args.secret_key and args.authorized_keys):
            raise CommandError("CURVE needs both --secret-key and --authorized-keys")
        security = load_server_security(
            input_file(args.secret_key), input_dir(args.authorized_keys)
        )
    check_bind_policy(endpoints, security, allow_insecure=args.allow_insecure)
    if args.wait_for_station and args.fc:
        raise CommandError("--wait-for-station holds the simulator's clock: it needs --sim")
    backend, what = _fc_backend(args) if args.fc else _sim_backend(args)
    print(
        f"drone: {what}, commands on {endpoints.command_url}, telemetry on "
        f"{endpoints.telemetry_url} ({'CURVE' if security else 'no encryption'})"
        + (
            f", link impaired {args.link_delay.uplink} each way"
            if args.link_delay and not args.link_delay.uplink.is_none
            else ""
        )
        + (", held until a station speaks" if args.wait_for_station else ""),
        file=sys.stderr,
        flush=True,
    )
    stop = threading.Event()
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, lambda *_: stop.set())
    try:
        with impaired_front(endpoints, args.link_delay, security) as (served, served_security):
            server = LinkServer(
                backend, served, security=served_security, allow_insecure=args.allow_insecure
            )
            try:
                held = server if args.wait_for_station else None
                threading.Thread(
                    target=_run_backend, args=(backend, held, stop), daemon=True
                ).start()
                counters = server.run(stop)
            finally:
                server.close()
    finally:
        backend.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if backend.error is not None:
        raise CommandError(f"{what} stopped: {backend.error!r}")
    print(f"drone: stopped ({counters})", file=sys.stderr)
    return 0


def _run_backend(
    backend: SimBackend | MavlinkBackend, held: LinkServer | None, stop: threading.Event
) -> None:
    """Start ``backend`` (once ``held`` has accepted a station's first message, when given:
    until then the simulator does not step, so its clock stays at 0); set ``stop`` when it
    ends."""
    if held is not None:
        while held.counters.accepted == 0:
            if stop.wait(0.01):
                return
    backend.start()
    backend.join()
    stop.set()


def _sim_backend(args: argparse.Namespace) -> tuple[SimBackend, str]:
    """The simulator behind the link."""
    import math
    import time

    import numpy as np

    from drone_link.cli.simulator_options import sim_config_from_args
    from drone_link.sim.arena import load_arena
    from drone_link.sim.sim_backend import SimBackend
    from drone_link.sim.simulated_drone import SimulatedDrone

    if isinstance(args.camera, CameraSpec):
        raise CommandError(f"--camera {args.camera} is a camera source: it needs --fc")
    x, y, yaw_deg = args.start
    arena = load_arena(args.arena)
    config = sim_config_from_args(args)
    check_start(arena, x, y, config.vehicle.airframe.rest_height_m)
    rng = np.random.default_rng(args.seed)
    drone = SimulatedDrone(
        config, rng, (x, y), math.radians(yaw_deg), arena=arena, perf_clock=time.perf_counter
    )
    return SimBackend(drone, realtime=not args.fast), "simulated"


def _fc_backend(args: argparse.Namespace) -> tuple[MavlinkBackend, str]:
    """The MAVLink bridge to the flight controller at ``--fc``."""
    from drone_link.estimation.estimator_config import EstimatorConfig, EstimatorKind
    from drone_link.mavlink.bridge import MavlinkBackend
    from drone_link.mavlink.bridge_config import BridgeConfig, FcMode
    from drone_link.mavlink.connection import COMPONENT_ONBOARD_COMPUTER, open_connection
    from drone_link.vehicle.description import load_vehicle

    if args.velocity_source != "estimate":
        raise CommandError("--velocity-source oracle needs --sim: a real vehicle has no truth")
    if EstimatorKind(args.estimator) is EstimatorKind.PAPER_LEAD:
        raise CommandError(
            "--estimator paper-lead needs --sim: its tracker lead needs the response lag of the "
            "attitude loop, which a flight controller's does not give; use paper or fused"
        )
    if isinstance(args.camera, str):
        raise CommandError(
            f"--camera {args.camera} is a simulator resolution: with --fc give "
            f"a source ({SPEC_FORMS})"
        )
    vehicle = load_vehicle(args.vehicle)
    spec = args.camera
    camera = open_camera_from_args(args, vehicle.camera, spec) if spec is not None else None
    config = BridgeConfig(
        fc_mode=FcMode(args.fc_mode),
        ground_truth_from_board=args.fc_ground_truth,
        estimator=EstimatorConfig.of_kind(EstimatorKind(args.estimator)),
    )
    try:
        connection = open_connection(
            args.fc, system=config.system, component=COMPONENT_ONBOARD_COMPUTER
        )
    except BaseException:
        if camera is not None:
            camera.close()
        raise
    backend = MavlinkBackend(
        connection,
        vehicle,
        camera,
        config,
        camera_name=str(spec) if spec is not None else "no camera",
        camera_on_board_clock=spec is None or spec.kind is CameraKind.SIM,
    )
    return backend, f"flight controller at mavlink:{args.fc} ({args.fc_mode} set-points)"
