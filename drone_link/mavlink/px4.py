"""PX4's flight modes on MAVLink: ``HEARTBEAT.custom_mode`` and ``MAV_CMD_DO_SET_MODE``.

PX4 packs its mode into the 32-bit custom mode as ``main << 16 | sub << 24``, with main modes
MANUAL 1, ALTCTL 2, POSCTL 3, AUTO 4, ACRO 5, OFFBOARD 6, STABILIZED 7 and the AUTO sub-modes
READY 1, TAKEOFF 2, LOITER 3, MISSION 4, RTL 5, LAND 6 (PX4's ``px4_custom_mode.h``,
docs/references.md [R-PX4-CUSTOM-MODE]). ``MAV_CMD_DO_SET_MODE`` carries the main mode in
param2 and the sub-mode in param3.
"""

from __future__ import annotations

from drone_link.control.board_mode import BoardMode

MAIN_MANUAL, MAIN_AUTO, MAIN_OFFBOARD = 1, 4, 6
SUB_TAKEOFF, SUB_LOITER, SUB_LAND = 2, 3, 6

_MODES: dict[BoardMode, tuple[int, int]] = {
    BoardMode.MANUAL: (MAIN_MANUAL, 0),
    BoardMode.OFFBOARD: (MAIN_OFFBOARD, 0),
    BoardMode.TAKEOFF: (MAIN_AUTO, SUB_TAKEOFF),
    BoardMode.HOLD: (MAIN_AUTO, SUB_LOITER),
    BoardMode.LAND: (MAIN_AUTO, SUB_LAND),
}
_BY_CODE = {code: mode for mode, code in _MODES.items()}


def custom_mode(mode: BoardMode) -> int:
    """``HEARTBEAT.custom_mode`` of ``mode``."""
    main, sub = _MODES[mode]
    return main << 16 | sub << 24


def main_sub(mode: BoardMode) -> tuple[int, int]:
    """``(main, sub)`` of ``mode`` (param2 and param3 of ``MAV_CMD_DO_SET_MODE``)."""
    return _MODES[mode]


def mode_of(main: int, sub: int) -> BoardMode | None:
    """The mode of a main and sub-mode pair; None for a PX4 mode the board does not have."""
    return _BY_CODE.get((main, sub if main == MAIN_AUTO else 0))


def mode_of_custom(custom: int) -> BoardMode | None:
    """The mode of ``HEARTBEAT.custom_mode``; None for one the board does not have."""
    return mode_of((custom >> 16) & 0xFF, (custom >> 24) & 0xFF)
