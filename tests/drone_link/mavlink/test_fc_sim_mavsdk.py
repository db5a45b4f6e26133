"""``hapteleop fc-sim`` checked by MAVSDK-Python (the Dronecode SDK's C++ core, bundled as a C
library: an independent implementation of the PX4 conventions), over real UDP: connect as a
ground station, read attitude and IMU, arm, start offboard with attitude set-points (MAVSDK
streams them itself), stop offboard (MAVSDK asks for HOLD), kill (a forced disarm).
Skipped when the optional ``mavsdk`` package (extra ``test``) is not installed."""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Awaitable, Callable

import pytest
from fc_sim_helpers import running_fc_sim

from drone_link.vehicle.description import load_vehicle

mavsdk = pytest.importorskip("mavsdk.asyncio", reason="optional: pip install mavsdk")
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync  # noqa: E402

pytestmark = pytest.mark.integration


async def _until(
    read: Callable[[], Awaitable[object]], ok: Callable[[object], bool], timeout_s: float = 30.0
) -> object:
    """Poll ``read`` until ``ok`` of its value (telemetry follows the 1 Hz heartbeat)."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = await read()
        if ok(value):
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"still {value} after {timeout_s} s")
        await asyncio.sleep(0.1)


async def _session(port: int) -> None:
    config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    async with mavsdk.Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = None
        deadline = time.monotonic() + 120.0
        while system is None and time.monotonic() < deadline:
            system = await sdk.first_autopilot(timeout_s=3.0)
        assert system is not None, "MAVSDK found no autopilot"
        assert await system.autopilot_type() == mavsdk.Autopilot.PX4
        telemetry, action, offboard = (
            TelemetryAsync(system),
            ActionAsync(system),
            OffboardAsync(system),
        )
        await telemetry.set_rate_imu(200.0)
        attitude = await _until(telemetry.attitude_euler, lambda a: math.isfinite(a.roll_deg))
        assert abs(attitude.roll_deg) < 5.0 and abs(attitude.pitch_deg) < 5.0
        imu = await _until(telemetry.imu, lambda i: i.timestamp_us > 0)
        assert math.isclose(imu.acceleration_frd.down_m_s2, -9.81, abs_tol=0.5)
        assert await telemetry.flight_mode() == FlightMode.MANUAL

        await action.arm()
        await _until(telemetry.armed, bool)
        airframe = load_vehicle("mk_quadro").airframe
        hover = airframe.weight_N / airframe.thrust_max_N
        await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 1.1 * hover))
        await offboard.start()
        await _until(telemetry.flight_mode, lambda m: m == FlightMode.OFFBOARD)
        assert await offboard.is_active()
        await _until(telemetry.imu, lambda i: i.acceleration_frd.down_m_s2 < -9.9)  # climbing
        await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, hover))
        await offboard.stop()
        await _until(telemetry.flight_mode, lambda m: m == FlightMode.HOLD)
        await action.kill()
        await _until(telemetry.armed, lambda armed: not armed)


def test_mavsdk_connects_reads_arms_flies_offboard_on_attitude_and_kills():
    with running_fc_sim() as sim:
        asyncio.run(_session(sim.port))
