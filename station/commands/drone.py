"""``hapteleop drone --sim``: run the drone side (simulator + estimator + controllers) as its
own process and serve the link (docs/protocol.md) until SIGINT or SIGTERM."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

from station.commands._simulator_options import add_simulator_options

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
        default="tcp://127.0.0.1:5555",
        help="tcp://HOST:PORT: commands on PORT, telemetry on PORT+1 (default loopback:5555)",
    )
    add_simulator_options(parser)
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument("--realtime", action="store_true", help="pace to the wall clock (default)")
    pace.add_argument("--fast", action="store_true", help="run as fast as possible")
    parser.add_argument("--start", default="-1.5,1.0,0", help="X,Y,YAW start in W [m, m, deg]")
    parser.add_argument("--secret-key", type=Path, help="drone CURVE secret key (hapteleop keys)")
    parser.add_argument(
        "--authorized-keys", type=Path, help="folder of station public keys (*.key) allowed in"
    )
    parser.add_argument(
        "--allow-insecure",
        action="store_true",
        help="bind a non-loopback address without CURVE (anyone on the network could fly)",
    )


def endpoints_from_url(url: str):
    """``tcp://HOST:PORT`` (or ``HOST:PORT``) as :class:`drone_link.link.endpoints.Endpoints`."""
    from drone_link.link.endpoints import Endpoints
    from station.errors import StationError

    text = url.removeprefix("tcp://")
    if "://" in text:
        raise StationError(f"only tcp:// endpoints are supported, got {url!r}")
    try:
        return Endpoints.parse(text)
    except ValueError as exc:
        raise StationError(f"bad endpoint {url!r}: {exc}") from exc


def _start_pose(text: str) -> tuple[float, float, float]:
    import math

    from station.commands._numbers import comma_floats
    from station.errors import StationError

    values = comma_floats(text, 3)
    if values is None:
        raise StationError(f"--start wants X,Y,YAW_DEG, got {text!r}")
    x, y, yaw_deg = values
    return x, y, math.radians(yaw_deg)


def run(args: argparse.Namespace) -> int:
    """Build the simulator, serve it, shut down cleanly on a signal."""
    import numpy as np

    from drone_link.link.security import check_bind_policy, load_server_security
    from drone_link.link.server import serve
    from drone_link.sim.arena import load_arena
    from drone_link.sim.sim_backend import SimBackend
    from drone_link.sim.simulated_drone import SimulatedDrone
    from station.commands._simulator_options import sim_config_from_args
    from station.errors import StationError

    endpoints = endpoints_from_url(args.bind)
    security = None
    if args.secret_key or args.authorized_keys:
        if not (args.secret_key and args.authorized_keys):
            raise StationError("CURVE needs both --secret-key and --authorized-keys")
        security = load_server_security(args.secret_key, args.authorized_keys)
    check_bind_policy(endpoints, security, allow_insecure=args.allow_insecure)
    x, y, yaw = _start_pose(args.start)
    arena = load_arena(args.arena)
    config = sim_config_from_args(args)
    drone = SimulatedDrone(config, np.random.default_rng(args.seed), (x, y), yaw, arena=arena)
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
    threading.Thread(target=lambda: (backend.join(), stop.set()), daemon=True).start()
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
