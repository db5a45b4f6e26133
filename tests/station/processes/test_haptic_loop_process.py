"""The haptic loop in its own process, driven over its IPC like the GUI drives it."""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

import pytest
from haptic_test_helpers import collect, wait_status

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.messages import ModeRequestKind
from haptics.device import DeviceKind
from station.processes.haptic_client import HapticClient, HapticProcess
from station.processes.haptic_ipc import HapticProcessError
from station.processes.haptic_server import HapticOptions, HapticProcessConfig
from station.teleop.force_cue import ForceCueParams

pytestmark = pytest.mark.integration
FAKE_SDK = Path(__file__).resolve().parents[2] / "fixtures" / "build" / "libdhd.so.3"


def test_the_gui_moves_the_handle_and_sees_state_commands_and_status(haptic) -> None:
    proc, client = haptic
    time.sleep(0.3)  # the subscription reaches the process
    client.set_hand_target((0.03, 0.0, 0.0))  # holding the pad also holds the dead-man
    got = collect(client, 1.5)
    assert got.errors == []
    last = got.states[-1]
    assert last.buttons == 1
    p = 6.0 / 220.0  # hand spring 200 N/m against the 20 N/m centring spring
    assert last.position[0] == pytest.approx(p, rel=2e-3)
    assert last.force[0] == pytest.approx(-20.0 * p, rel=5e-3)
    assert got.commands[-1].v_des[0] == pytest.approx(10.0 * (p - 0.005) * 2**-0.5, rel=5e-3)
    # every cycle is published (increasing times); commands on a 100 Hz grid of loop time
    gaps = [b.t - a.t for a, b in zip(got.states, got.states[1:], strict=False)]
    assert min(gaps) > 0.0
    span = got.commands[-1].t - got.commands[0].t
    assert len(got.commands) - 1 == pytest.approx(100.0 * span, abs=3)
    assert got.status is not None and got.status.forces_on and got.status.deadman
    assert got.status.cycles > 500
    assert got.cues and all(c["weight"] == 0.0 for c in got.cues)  # no link: no mismatch

    client.set_deadman(False)
    got = collect(client, 0.5)
    assert got.states[-1].buttons == 0
    assert got.commands[-1].v_des == (0.0, 0.0, 0.0)

    stiffer = dataclasses.replace(proc.config.options.loop, cue=ForceCueParams(k_p_N_per_m=-40.0))
    client.set_loop_config(stiffer)
    got = collect(client, 1.5)
    assert got.states[-1].position[0] == pytest.approx(6.0 / 240.0, rel=2e-3)

    client.request_mode(ModeRequestKind.ARM)  # no link configured
    got = collect(client, 0.3)
    assert any("no drone link" in e for e in got.errors)
    assert proc.is_alive()
    assert proc.stop() == 0


def test_forces_can_be_switched_off(haptic) -> None:
    _, client = haptic
    time.sleep(0.3)
    client.set_hand_target((0.03, 0.0, 0.0))
    client.enable_forces(False)
    got = collect(client, 1.0)
    assert got.states[-1].force == (0.0, 0.0, 0.0)
    assert got.states[-1].position[0] == pytest.approx(0.03, rel=1e-3)
    assert got.status is not None and not got.status.forces_on


def test_a_bad_endpoint_fails_start_with_a_clear_error(tmp_path: Path) -> None:
    config = HapticProcessConfig(control_url="nonsense://x", state_url=f"ipc://{tmp_path}/s")
    with pytest.raises(HapticProcessError, match="failed to start"):
        HapticProcess(config).start()


@pytest.mark.skipif(
    not FAKE_SDK.is_file(), reason="simulated SDK not built (tests/fixtures/build.sh)"
)
def test_the_omega_driver_runs_in_the_process_on_the_simulated_sdk(tmp_path: Path) -> None:
    os.environ["HAPTELEOP_DHD_LIBRARY"] = str(FAKE_SDK)
    try:
        config = HapticProcessConfig(
            control_url=f"ipc://{tmp_path}/c",
            state_url=f"ipc://{tmp_path}/s",
            options=HapticOptions(device=DeviceKind.OMEGA),
        )
        proc = HapticProcess(config).start()
    finally:
        del os.environ["HAPTELEOP_DHD_LIBRARY"]
    with HapticClient(config.control_url, config.state_url) as client:
        got = collect(client, 1.0)
        client.set_hand_target((0.01, 0.0, 0.0))
        # Until the rejection arrives (a fixed 0.3 s window missed it once at load 17).
        errors = wait_status(client, lambda u: any("mock only" in e for e in u.errors)).errors
    assert proc.stop() == 0
    assert len(got.states) > 300
    assert got.status is not None and got.status.forces_on
    assert any("mock only" in e for e in errors)


def test_mode_requests_reach_every_subscriber_once_even_one_that_joined_late(
    tmp_path: Path,
) -> None:
    # A drone endpoint nobody serves: the requests are queued on the link all the same.
    config = HapticProcessConfig(
        control_url=f"ipc://{tmp_path}/c",
        state_url=f"ipc://{tmp_path}/s",
        link=Endpoints("127.0.0.1", 47311),
    )
    proc = HapticProcess(config).start()
    early = HapticClient(config.control_url, config.state_url)
    try:
        time.sleep(0.3)
        early.request_mode(ModeRequestKind.ARM)  # back to back: likely the same loop cycle
        early.request_mode(ModeRequestKind.TAKE_OFF)
        time.sleep(0.5)
        late = HapticClient(config.control_url, config.state_url, send_control=False)
        got_early, got_late = [], []
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and len(got_late) < 2:  # several status messages
            time.sleep(0.1)
            got_early += early.poll().modes
            got_late += late.poll().modes
        time.sleep(0.3)
        got_early += early.poll().modes
        got_late += late.poll().modes
        late.close()
    finally:
        early.close()
        proc.stop()
    for got in (got_early, got_late):
        assert [m.request for m in got] == ["arm", "take_off"]
        assert got[0].t <= got[1].t


def test_a_display_client_decodes_only_the_newest_state(haptic) -> None:
    proc, client = haptic
    every = HapticClient(proc.config.control_url, proc.config.state_url, send_control=False)
    try:
        time.sleep(0.3)
        client.poll(), every.poll()
        all_states: list = []
        deadline = time.monotonic() + 10.0
        while len(all_states) < 300:  # 0.3 s of the loop: 30 commands, 3 statuses
            assert time.monotonic() < deadline
            time.sleep(0.05)
            all_states += every.poll().states
        newest = client.poll(newest_state_only=True)
    finally:
        every.close()
    assert len(newest.states) == 1 and len(newest.commands) >= 20
    assert newest.states[0].t >= all_states[-1].t  # the newest of all
    assert newest.status is not None and newest.errors == []


def _policies(pid: int) -> list[tuple[int, int]]:
    """(policy, priority) of every thread of ``pid``."""
    out = []
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            out.append(
                (os.sched_getscheduler(int(tid)), os.sched_getparam(int(tid)).sched_priority)
            )
        except OSError:  # the thread has gone
            continue
    return out


def test_the_link_thread_runs_real_time_just_below_the_loop(tmp_path: Path) -> None:
    # It holds the GIL while it decodes: preempted there, it would hold up the loop.
    config = HapticProcessConfig(
        control_url=f"ipc://{tmp_path}/c",
        state_url=f"ipc://{tmp_path}/s",
        link=Endpoints("127.0.0.1", free_port_pair()),  # nobody serves it; the thread runs
    )
    proc = HapticProcess(config).start()
    client = HapticClient(config.control_url, config.state_url, send_control=False)
    try:
        got = collect(client, 1.0)
        assert got.status is not None
        if not got.status.realtime:
            pytest.skip("SCHED_FIFO is not permitted here")
        deadline = time.monotonic() + 5.0
        while (fifo := _policies(proc.pid).count((os.SCHED_FIFO, 9))) == 0:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        policies = _policies(proc.pid)
    finally:
        client.close()
        proc.stop()
    assert policies.count((os.SCHED_FIFO, 10)) == 1  # the loop
    assert fifo == 1  # the link's I/O thread, one below
