"""``hapteleop train``: the whole training station on this machine — the simulated drone as a
child process (or, ``--via mavlink``, fc-sim and the MAVLink bridge to it), the haptic loop with
the mock device, the recorder, and the station window."""

from __future__ import annotations

import argparse
from pathlib import Path

from drone_link.cli.arguments import LINK_DELAY_HELP, float_in, link_delay, output_dir
from drone_link.cli.simulator_options import add_simulator_options
from station.commands._options import add_passivity_option, add_via_option

NAME = "train"
HELP = "training station: simulated drone, mock haptic device, recording, the station window"
ORDER = 10

MAX_QUIT_AFTER_S = 86400.0
"""Longest ``--quit-after`` [s], a day."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hapteleop train``."""
    from haptics.gamepad import GAMEPAD_LAYOUTS

    add_simulator_options(parser, arena_default=None, camera=False)
    add_via_option(parser)
    parser.add_argument(
        "--log-dir", type=Path, default=None, help="flight-log folder (default: per-user data)"
    )
    parser.add_argument("--no-record", action="store_true", help="do not write a flight log")
    parser.add_argument(
        "--link-delay", type=link_delay, metavar="MS[,JITTER_MS[,LOSS_PCT]]", help=LINK_DELAY_HELP
    )
    add_passivity_option(parser)
    parser.add_argument(
        "--demo",
        action="store_true",
        help="fly unattended: arm, take off, and let a scripted hand fly the paper's pattern",
    )
    parser.add_argument(
        "--quit-after",
        type=float_in(0.0, MAX_QUIT_AFTER_S, low_open=True, unit="s"),
        default=None,
        metavar="S",
        help=f"close after S seconds (at most {MAX_QUIT_AFTER_S:g})",
    )
    parser.add_argument(
        "--gamepad",
        default="auto",
        metavar="auto|none|PATH",
        help="gamepad moving the training pad: auto (first /dev/input/js* found, re-scanned "
        "every 2 s), none, or a joystick device such as /dev/input/js0 (default: auto)",
    )
    parser.add_argument(
        "--gamepad-layout",
        choices=tuple(GAMEPAD_LAYOUTS),
        default="xpad",
        help="axis layout of the gamepad: xpad (Xbox-style: right stick y is axis 4) or generic "
        "(many hid-generic pads: right stick y is axis 3) (default: xpad)",
    )
    parser.add_argument(
        "--gamepad-buttons",
        default=None,
        metavar="ARM,TAKE_OFF,LAND,STOP",
        help="gamepad button numbers for arm, take off, land and emergency stop "
        "(default 7,0,2,1: Start, A, X, B on an Xbox-style pad; jstest shows the numbers)",
    )


def run(args: argparse.Namespace) -> int:
    """Start everything and show the window until it is closed."""
    from drone_link.cli.arguments import CommandError
    from drone_link.vehicle.description import load_vehicle
    from haptics.device import DeviceKind
    from station.processes.drone_via import DroneVia
    from station.processes.haptic_server import HapticOptions
    from station.processes.session import SessionConfig
    from station.settings import load_settings, loop_config_from_settings
    from station.teleop.haptic_loop import HapticLoopConfig
    from station.teleop.passivity import PassivityParams
    from station.training_sim import check_arena, get_scenario, start_option
    from station.window.gamepad_buttons import gamepad_choice
    from ui.station_runner import RunOptions, default_log_dir, demo_hand, new_log_path, run_station

    if args.via is DroneVia.MAVLINK and args.velocity_source != "estimate":
        raise CommandError("--velocity-source oracle needs --via sim (a board has no truth)")
    if args.via is DroneVia.SIM and args.fc_speed != 1.0:
        raise CommandError("--fc-speed needs --via mavlink")
    gamepad = gamepad_choice(args.gamepad, args.gamepad_layout, args.gamepad_buttons)
    log_dir = output_dir(args.log_dir or default_log_dir())
    settings = load_settings()
    arena = args.arena or settings.arena
    check_arena(arena)
    vehicle = load_vehicle(args.vehicle)
    alpha = vehicle.mount.heading_rad
    passivity = PassivityParams(mode=args.passivity)
    # α: the drone's camera_info
    loop = loop_config_from_settings(settings, HapticLoopConfig(passivity=passivity))
    hand = demo_hand(loop, alpha)
    record = None if args.no_record else new_log_path(log_dir)

    def drone_args(arena_name: str, scenario: str) -> tuple[str, ...]:
        start = start_option(get_scenario(scenario, alpha)) if scenario else "--start=-2.3,0,0"
        return (
            "--vehicle", vehicle.source,
            "--arena", arena_name,
            "--velocity-source", args.velocity_source,
            "--seed", str(args.seed),
            start,
            "--estimator", args.estimator,
            "--latency", args.latency,
            "--odometry-time", args.odometry_time,
        )  # fmt: skip

    def reset_plan(arena_name: str, scenario: str) -> tuple[tuple[str, ...], Path | None]:
        check_arena(arena_name)
        log = None if args.no_record else new_log_path(log_dir)
        return drone_args(arena_name, scenario), log

    config = SessionConfig(
        training=True,
        via=args.via,
        fc_speed=args.fc_speed,
        drone_args=drone_args(arena, ""),
        link_delay=args.link_delay,
        haptic=HapticOptions(
            device=DeviceKind.MOCK, loop=loop, scripted_hand=hand if args.demo else None
        ),
        record=record,
        metadata={
            "mode": "train",
            "via": args.via.value,
            "arena": arena,
            "vehicle": vehicle.name,
            "vehicle_sha256": vehicle.sha256,
            "velocity_source": args.velocity_source,
            "estimator": args.estimator,
            "latency": args.latency,
            "odometry_time": args.odometry_time,
        },
    )
    options = RunOptions(
        training=True,
        demo=args.demo,
        quit_after_s=args.quit_after,
        reset_plan=reset_plan,
        gamepad=gamepad,
    )
    return run_station(config, settings, loop, options)
