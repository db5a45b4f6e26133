"""``hapteleop fly``: the operator station against a running drone backend (local or remote)
with the omega.6 (or the mock device)."""

from __future__ import annotations

import argparse
from pathlib import Path

from drone_link.cli.arguments import LINK_DELAY_HELP, endpoint, input_file, link_delay, output_dir
from drone_link.link.endpoints import DEFAULT_PORT
from station.commands._options import add_foxglove_options, add_passivity_option, foxglove_config

NAME = "fly"
HELP = "operator station against a running drone (hapteleop drone) with the omega.6 or the mock"
ORDER = 15


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hapteleop fly``."""
    parser.add_argument(
        "--device",
        choices=("omega", "mock"),
        default=None,
        help="haptic device (default: settings)",
    )
    parser.add_argument(
        "--drone",
        type=endpoint,
        default=f"tcp://127.0.0.1:{DEFAULT_PORT}",
        help="tcp://HOST:PORT of the drone (commands PORT, telemetry PORT+1)",
    )
    parser.add_argument("--secret-key", type=Path, help="station CURVE secret key")
    parser.add_argument("--drone-key", type=Path, help="the drone's CURVE public key")
    parser.add_argument("--log-dir", type=Path, default=None, help="flight-log folder")
    parser.add_argument("--no-record", action="store_true", help="do not write a flight log")
    parser.add_argument(
        "--link-delay", type=link_delay, metavar="MS[,JITTER_MS[,LOSS_PCT]]", help=LINK_DELAY_HELP
    )
    add_passivity_option(parser)
    add_foxglove_options(parser)


def run(args: argparse.Namespace) -> int:
    """Connect, start the haptic loop and the recorder, show the window."""
    from drone_link.link.security import load_client_security
    from haptics.device import DeviceKind
    from haptics.dhd import find_library
    from station.errors import StationError
    from station.processes.haptic_server import HapticOptions
    from station.processes.session import SessionConfig
    from station.settings import load_settings, loop_config_from_settings
    from station.teleop.haptic_loop import HapticLoopConfig
    from station.teleop.passivity import PassivityParams
    from ui.station_runner import RunOptions, default_log_dir, new_log_path, run_station

    settings = load_settings()
    device = DeviceKind(args.device) if args.device else settings.device
    if device is DeviceKind.OMEGA:
        find_library()  # no SDK: one line now, not a failing haptic process later
    drone = args.drone
    security = None
    if args.secret_key or args.drone_key:
        if not (args.secret_key and args.drone_key):
            raise StationError("CURVE needs both --secret-key and --drone-key")
        security = load_client_security(input_file(args.secret_key), input_file(args.drone_key))
    log_dir = output_dir(args.log_dir or default_log_dir())
    passivity = PassivityParams(mode=args.passivity)
    loop = loop_config_from_settings(settings, HapticLoopConfig(passivity=passivity))
    record = None if args.no_record else new_log_path(log_dir)
    config = SessionConfig(
        training=False,
        drone=drone,
        security=security,
        link_delay=args.link_delay,
        haptic=HapticOptions(device=device, loop=loop),
        record=record,
        metadata={"mode": "fly", "device": device.value, "drone": drone.command_url},
        foxglove=foxglove_config(args),
    )
    return run_station(config, settings, loop, RunOptions(training=False))
