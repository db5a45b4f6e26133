"""``hapteleop fc-sim --mavlink URL``: the simulated vehicle behind a MAVLink flight-controller
face with PX4's conventions, and its camera on a local socket, until SIGINT or SIGTERM
(docs/real_vehicle.md)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from drone_link.cli.arguments import float_in
from drone_link.cli.simulator_options import add_simulator_options
from drone_link.commands.drone import add_start_option

NAME = "fc-sim"
HELP = "run a simulated PX4-like flight controller on MAVLink (a peer for drone --fc)"
ORDER = 21

DEFAULT_CAMERA_SOCKET = "tcp://127.0.0.1:5600"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hapteleop fc-sim``."""
    parser.add_argument(
        "--mavlink",
        required=True,
        metavar="URL",
        help="pymavlink URL to serve on, e.g. udpin:127.0.0.1:14540 (answers the last peer "
        "heard), udpout:HOST:PORT, tcpin:HOST:PORT",
    )
    parser.add_argument(
        "--camera-socket",
        default=DEFAULT_CAMERA_SOCKET,
        metavar="ENDPOINT",
        help="ZeroMQ endpoint the rendered RGB-D frames are published on, read by "
        f"drone --fc ... --camera sim:ENDPOINT (default {DEFAULT_CAMERA_SOCKET})",
    )
    parser.add_argument(
        "--speed",
        type=float_in(0.0, 1.0, low_open=True),
        default=1.0,
        metavar="FACTOR",
        help="board seconds per wall-clock second, at most 1 (default 1: real time); below 1 "
        "on a loaded host, so that the companion (drone --fc) gets the CPU time per board "
        "second a real one would, as PX4 SITL's PX4_SIM_SPEED_FACTOR",
    )
    add_simulator_options(parser, camera=False)
    add_start_option(parser)


def run(args: argparse.Namespace) -> int:
    """Build the board, serve it on MAVLink, shut down cleanly on a signal."""
    import math

    import numpy as np

    from drone_link.camera.sim_socket import SimCameraPublisher
    from drone_link.cli.simulator_options import sim_config_from_args
    from drone_link.commands.drone import check_start
    from drone_link.mavlink.connection import COMPONENT_AUTOPILOT, open_connection
    from drone_link.mavlink.fc_sim import FcSim, FcSimConfig
    from drone_link.sim.arena import load_arena
    from drone_link.sim.board import SimulatedBoard

    x, y, yaw_deg = args.start
    arena = load_arena(args.arena)
    config = sim_config_from_args(args, telemetry_rate_hz=250.0)
    check_start(arena, x, y, config.vehicle.airframe.rest_height_m)
    fc = FcSimConfig(speed=args.speed)
    connection = open_connection(args.mavlink, system=fc.system, component=COMPONENT_AUTOPILOT)
    try:
        camera = SimCameraPublisher(args.camera_socket, config.camera_model)
    except BaseException:
        connection.close()
        raise
    board = SimulatedBoard(
        config,
        np.random.default_rng(args.seed),
        start_xy_W=(x, y),
        start_yaw=math.radians(yaw_deg),
        arena=arena,
    )
    print(
        f"fc-sim: PX4-like board on MAVLink {args.mavlink}, camera on {args.camera_socket}",
        file=sys.stderr,
        flush=True,
    )
    stop = threading.Event()
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, lambda *_: stop.set())
    sim = FcSim(board, connection, camera, fc)
    try:
        sim.run(stop)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        camera.close()
        connection.close()
    print(
        f"fc-sim: stopped at t={board.t:.1f} s, {board.modes.collisions} collisions, "
        f"received {dict(sorted(sim.received.items()))}; set-point delay (board time from "
        f"the IMU sample it was computed on) p50 {sim.setpoint_delay_ms(0.5):.1f} ms, p99 "
        f"{sim.setpoint_delay_ms(0.99):.1f} ms over {len(sim.setpoint_delays_s)}",
        file=sys.stderr,
    )
    return 0
