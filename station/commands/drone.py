"""``hapteleop drone --sim``: run the drone side (simulator + estimator + controllers) as its
own process and serve the link (docs/protocol.md) until SIGINT or SIGTERM."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from drone_link.link.endpoints import DEFAULT_PORT
from station.commands._arguments import endpoint, finite_floats, input_dir, input_file
from station.commands._simulator_options import add_simulator_options

if TYPE_CHECKING:
    from drone_link.sim.arena import Arena

NAME = "drone"
HELP = "run the simulated drone as a backend process serving the link until stopped"
ORDER = 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hapteleop drone``."""
    parser.add_argument(
        "--sim", action="store_true", required=True, help="simulate the paper's platform"
    )
    parser.add_argument(
        "--bind",
        type=endpoint,
        default=f"tcp://127.0.0.1:{DEFAULT_PORT}",
        help=f"tcp://HOST:PORT: commands on PORT, telemetry on PORT+1 "
        f"(default loopback:{DEFAULT_PORT})",
    )
    add_simulator_options(parser)
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument("--realtime", action="store_true", help="pace to the wall clock (default)")
    pace.add_argument("--fast", action="store_true", help="run as fast as possible")
    add_start_option(parser)
    parser.add_argument("--secret-key", type=Path, help="drone CURVE secret key (hapteleop keys)")
    parser.add_argument(
        "--authorized-keys", type=Path, help="folder of station public keys (*.key) allowed in"
    )
    parser.add_argument(
        "--allow-insecure",
        action="store_true",
        help="bind a non-loopback address without CURVE (anyone on the network could fly)",
    )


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
    """StationError unless the drone can stand at ``(x_m, y_m)`` in W: inside the room, not in
    a box."""
    import numpy as np

    from station.errors import StationError

    if not arena.clearance(np.array([x_m, y_m, rest_height_m])) > 0.0:
        (x_lo, y_lo, _), (x_hi, y_hi, _) = arena.room.min_m, arena.room.max_m
        raise StationError(
            f"--start {x_m:g},{y_m:g} is not free floor in arena {arena.name!r} (outside its "
            f"room x {x_lo:g}..{x_hi:g} m, y {y_lo:g}..{y_hi:g} m, or inside a box)"
        )


def run(args: argparse.Namespace) -> int:
    """Build the simulator, serve it, shut down cleanly on a signal."""
    import math

    import numpy as np

    from drone_link.link.security import check_bind_policy, load_server_security
    from drone_link.link.server import serve
    from drone_link.sim.arena import load_arena
    from drone_link.sim.sim_backend import SimBackend
    from drone_link.sim.simulated_drone import SimulatedDrone
    from station.commands._simulator_options import sim_config_from_args
    from station.errors import StationError

    endpoints = args.bind
    security = None
    if args.secret_key or args.authorized_keys:
        if not (args.secret_key and args.authorized_keys):
            raise StationError("CURVE needs both --secret-key and --authorized-keys")
        security = load_server_security(
            input_file(args.secret_key), input_dir(args.authorized_keys)
        )
    check_bind_policy(endpoints, security, allow_insecure=args.allow_insecure)
    x, y, yaw_deg = args.start
    arena = load_arena(args.arena)
    config = sim_config_from_args(args)
    check_start(arena, x, y, config.vehicle.airframe.rest_height_m)
    rng = np.random.default_rng(args.seed)
    drone = SimulatedDrone(config, rng, (x, y), math.radians(yaw_deg), arena=arena)
    backend = SimBackend(drone, realtime=not args.fast)
    backend.start()
    print(
        f"drone: simulated, commands on {endpoints.command_url}, telemetry on "
        f"{endpoints.telemetry_url} ({'CURVE' if security else 'no encryption'})",
        file=sys.stderr,
        flush=True,
    )
    stop = threading.Event()
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, lambda *_: stop.set())

    def stop_when_backend_ends() -> None:
        backend.join()
        stop.set()

    threading.Thread(target=stop_when_backend_ends, daemon=True).start()
    try:
        counters = serve(
            backend, endpoints, stop, security=security, allow_insecure=args.allow_insecure
        )
    finally:
        backend.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if backend.error is not None:
        raise StationError(f"simulator stopped: {backend.error!r}")
    print(f"drone: stopped ({counters})", file=sys.stderr)
    return 0
