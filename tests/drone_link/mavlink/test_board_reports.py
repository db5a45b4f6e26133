"""The board's reports as the bridge's status reasons (``BoardReports``), on pymavlink's own
message classes and a clock the test sets."""

from __future__ import annotations

from drone_link.mavlink.board_reports import BoardReports
from drone_link.mavlink.connection import COMPONENT_ONBOARD_COMPUTER, mavlink
from drone_link.messages import DroneStatus

OFFBOARD = mavlink.MAV_CMD_DO_SET_MODE


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _reports(clock: Clock) -> BoardReports:
    return BoardReports(clock, 1, COMPONENT_ONBOARD_COMPUTER)


def _denied(command: int = OFFBOARD) -> object:
    return mavlink.MAVLink_command_ack_message(command, mavlink.MAV_RESULT_DENIED, 0, 0, 1, 191)


def _text(text: bytes, severity: int = mavlink.MAV_SEVERITY_INFO) -> object:
    return mavlink.MAVLink_statustext_message(severity, text)


def _reason(reports: BoardReports) -> str:
    return reports.status(DroneStatus(t=0.0), 0).reason


def test_a_refusal_takes_the_status_text_sent_within_a_second_before_or_after_it() -> None:
    clock = Clock()
    before = _reports(clock)
    before.on_statustext(_text(b"Offboard denied"))
    clock.t += 0.9
    before.on_ack(_denied())
    assert _reason(before) == "board refused offboard: denied (Offboard denied)"
    after = _reports(clock)
    after.on_ack(_denied())
    assert _reason(after) == "board refused offboard: denied"
    clock.t += 0.9
    after.on_statustext(_text(b"no set-points"))
    assert _reason(after) == "board refused offboard: denied (no set-points)"
    late = _reports(clock)
    late.on_ack(_denied(mavlink.MAV_CMD_COMPONENT_ARM_DISARM))
    clock.t += 1.1
    late.on_statustext(_text(b"unrelated"))
    assert _reason(late) == "board refused arm/disarm: denied"


def test_only_refusals_addressed_to_the_bridge_or_everyone_are_its_own() -> None:
    reports = _reports(Clock())
    ack = mavlink.MAVLink_command_ack_message
    assert reports.addressed_to_us(ack(OFFBOARD, mavlink.MAV_RESULT_DENIED, 0, 0, 1, 191))
    assert reports.addressed_to_us(ack(OFFBOARD, mavlink.MAV_RESULT_DENIED, 0, 0, 0, 0))
    assert not reports.addressed_to_us(ack(OFFBOARD, mavlink.MAV_RESULT_DENIED, 0, 0, 255, 190))
    reports.on_ack(ack(OFFBOARD, mavlink.MAV_RESULT_ACCEPTED, 0, 0, 1, 191))
    reports.on_ack(ack(410, mavlink.MAV_RESULT_UNSUPPORTED, 0, 0, 1, 191))
    status = reports.status(DroneStatus(t=0.0), 0)
    assert (status.reason, status.autonomous_changes) == (
        "board refused command 410: unsupported",
        1,
    )


def test_critical_texts_and_a_low_battery_are_reasons_counted_once_each() -> None:
    reports = _reports(Clock())
    assert reports.on_statustext(_text(b" Collision 1 ", mavlink.MAV_SEVERITY_CRITICAL)) == (
        "Collision 1",
        True,
    )
    assert reports.on_statustext(_text(b"Mode offboard")) == ("Mode offboard", False)
    battery = [25, 19, 15, 30, 10]
    for left in battery:
        reports.on_sys_status(
            mavlink.MAVLink_sys_status_message(0, 0, 0, 0, 0, 0, left, 0, 0, 0, 0, 0, 0)
        )
    status = reports.status(DroneStatus(t=0.0), 0)
    assert status.reason == "board battery low: 10 % left"
    assert status.autonomous_changes == 3  # the critical text, 19 %, 10 % (not 15 %)


def test_the_newest_reason_of_the_mode_machine_or_the_bridge_is_the_statuss() -> None:
    reports = _reports(Clock())
    reports.autonomous("board link lost")
    machine = DroneStatus(t=1.0, reason="link lost: hold", autonomous_changes=1, collisions=1)
    status = reports.status(machine, 2)
    assert (status.reason, status.autonomous_changes, status.collisions) == (
        "link lost: hold", 2, 3,
    )  # fmt: skip
    reports.autonomous("board link back")
    assert reports.status(machine, 2).reason == "board link back"  # the machine's is older
