"""``hapteleop train``: the whole training station on this machine — the simulated drone as a
child process (or, ``--via mavlink``, fc-sim and the MAVLink bridge to it), the haptic loop with
the mock device, the recorder, and the station window."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from drone_link.cli.arguments import LINK_DELAY_HELP, float_in, link_delay, output_dir
from drone_link.cli.simulator_options import add_simulator_options
from station.commands._options import (
    add_foxglove_options,
    add_passivity_option,
    add_via_option,
    foxglove_config,
)

if TYPE_CHECKING:
    from station.teleop.haptic_loop import HapticLoopConfig
    from station.training.scenario import TrainingScenario
    from ui.training_run import ScenarioOptions

NAME = "train"
HELP = "training station: simulated drone, mock haptic device, recording, the station window"
ORDER = 10

MAX_QUIT_AFTER_S = 86400.0
"""Longest ``--quit-after`` [s], a day."""
DEMO_CARD_S = 3.0
"""``--scenario --demo``: the window closes this long after the score card is shown [s]."""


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
    add_foxglove_options(parser)
    parser.add_argument(
        "--scenario",
        default=None,
        metavar="NAME|FILE",
        help="fly a training scenario: a name in assets/scenarios (approach, slalom, landing, "
        "corridor) or a .json file; it sets the arena and the start pose, shows the task and "
        "ends with a score card and a row in the training history (docs/training.md)",
    )
    parser.add_argument(
        "--trainee",
        default=None,
        metavar="NAME",
        help="the trainee's name in the training history (default: the settings' trainee, "
        "else the login name)",
    )
    parser.add_argument(
        "--demo",
        action="store_true",
        help="fly unattended: arm, take off, and let a scripted hand fly the paper's pattern "
        "(with --scenario: fly the scenario, show the score card, save it, and close 3 s "
        "later, or at --quit-after when given)",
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


def _scenario_options(
    scenario: TrainingScenario,
    trainee: str,
    log: Path | None,
    loop: HapticLoopConfig,
    demo: bool,
    quit_after_s: float | None,
) -> ScenarioOptions:
    """The run of ``scenario`` in the window; ``demo``: flown by the scripted trainee, and
    the window closes :data:`DEMO_CARD_S` after the score card unless ``quit_after_s``
    (``--quit-after``) says when."""
    from station.training.history import history_path
    from station.training.pilot import DemoPilot
    from station.training.score import tracker_for
    from ui.training_run import ScenarioOptions

    return ScenarioOptions(
        scenario=scenario,
        tracker=tracker_for(scenario),
        trainee=trainee,
        history_path=history_path(),
        log_path=log,
        pilot=DemoPilot(scenario.demo, loop) if demo else None,
        close_after_card_s=DEMO_CARD_S if demo and quit_after_s is None else None,
    )


def run(args: argparse.Namespace) -> int:
    """Start everything and show the window until it is closed."""
    from drone_link.cli.arguments import CommandError
    from drone_link.vehicle.description import load_vehicle
    from haptics.device import DeviceKind
    from station.errors import StationError
    from station.processes.drone_via import DroneVia
    from station.processes.haptic_server import HapticOptions
    from station.processes.session import SessionConfig
    from station.settings import load_settings, loop_config_from_settings
    from station.teleop.haptic_loop import HapticLoopConfig
    from station.teleop.passivity import PassivityParams
    from station.training.history import default_trainee
    from station.training.score import scenario_metadata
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
    scenario = None
    if args.scenario is not None:
        from station.training.scenario import load_training_scenario

        scenario = load_training_scenario(args.scenario)
        if args.arena is not None and args.arena != scenario.arena:
            raise StationError(
                f"--arena {args.arena} conflicts with scenario {scenario.name}, which is flown "
                f"in {scenario.arena}"
            )
    arena = scenario.arena if scenario is not None else args.arena or settings.arena
    check_arena(arena)
    vehicle = load_vehicle(args.vehicle)
    alpha = vehicle.mount.heading_rad
    passivity = PassivityParams(mode=args.passivity)
    # α: the drone's camera_info
    loop = loop_config_from_settings(settings, HapticLoopConfig(passivity=passivity))
    hand = demo_hand(loop, alpha)
    record = None if args.no_record else new_log_path(log_dir)
    trainee = default_trainee(args.trainee if args.trainee is not None else settings.trainee)

    def drone_args(arena_name: str, sim_scenario: str) -> tuple[str, ...]:
        if scenario is not None:
            start = scenario.start_option()
        elif sim_scenario:
            start = start_option(get_scenario(sim_scenario, alpha))
        else:
            start = "--start=-2.3,0,0"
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

    def reset_plan(arena_name: str, sim_scenario: str) -> tuple[tuple[str, ...], Path | None]:
        check_arena(arena_name)
        log = None if args.no_record else new_log_path(log_dir)
        return drone_args(arena_name, sim_scenario), log

    config = SessionConfig(
        training=True,
        via=args.via,
        fc_speed=args.fc_speed,
        drone_args=drone_args(arena, ""),
        link_delay=args.link_delay,
        haptic=HapticOptions(
            device=DeviceKind.MOCK,
            loop=loop,
            scripted_hand=hand if args.demo and scenario is None else None,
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
            **(scenario_metadata(scenario.name, trainee) if scenario is not None else {}),
        },
        foxglove=foxglove_config(args),
    )
    options = RunOptions(
        training=True,
        demo=args.demo,
        quit_after_s=args.quit_after,
        reset_plan=reset_plan if scenario is None else None,
        gamepad=gamepad,
        scenario=None
        if scenario is None
        else _scenario_options(scenario, trainee, record, loop, args.demo, args.quit_after),
    )
    return run_station(config, settings, loop, options)
