"""The delays of the real loop in the simulator: each result is applied at the physics step its
delay puts it, in simulated time, and with no latency everything is used in the step that made
it (the loop as it was before the delays existed)."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.control.flight_modes import FlightEvent
from drone_link.estimation.estimator_config import EstimatorConfig, EstimatorKind
from drone_link.estimation.onboard import I_GYRO
from drone_link.messages import Command
from drone_link.sim.latency import (
    MK_FRAME_BYTES,
    DelayLine,
    LatencyParams,
    LatencyPreset,
    OdometryTiming,
    serial_frame_s,
    steps_of,
)
from drone_link.sim.simulated_drone import SimConfig, SimulatedDrone, VelocitySource

START = (-1.5, 1.0)


def _drone(latency: LatencyParams, estimator: EstimatorConfig | None = None) -> SimulatedDrone:
    config = SimConfig(
        latency=latency,
        estimator=estimator or EstimatorConfig.paper(),
        velocity_source=VelocitySource.ORACLE,
    )
    return SimulatedDrone(config, np.random.default_rng(0), START)


def _spy_applications(drone: SimulatedDrone) -> list[tuple[float, float]]:
    """(time applied, frame time) of every visual velocity the estimator takes."""
    calls: list[tuple[float, float]] = []
    original = drone.estimator.apply_visual

    def spy(update, t):
        calls.append((t, update.t_frame))
        original(update, t)

    drone.estimator.apply_visual = spy  # type: ignore[method-assign]
    return calls


def _fly_up(drone: SimulatedDrone, t_end: float, step_s: float = 0.01) -> None:
    drone.request(FlightEvent.ARM)
    drone.request(FlightEvent.TAKE_OFF)
    t = drone.t
    while t < t_end - 1e-9:
        t += step_s
        drone.advance_to(t, lambda _: None)


def test_delay_line_releases_in_due_order_and_steps_round_up() -> None:
    line: DelayLine[str] = DelayLine()
    line.push(7, "b")
    line.push(3, "a")
    line.push(7, "c")
    assert line.next_due() == 3 and len(line) == 3
    assert line.pop_due(2) == []
    assert line.pop_due(7) == ["a", "b", "c"]
    assert line.next_due() is None
    assert steps_of(0.050, 0.001) == 50  # not 51 by rounding error
    assert steps_of(0.0301, 0.001) == 31  # never early
    assert steps_of(0.0, 0.001) == 0


def test_presets_and_validation() -> None:
    assert LatencyParams.of_preset(LatencyPreset.NONE, OdometryTiming.MEASURED).preset == "none"
    measured = LatencyParams.of_preset(LatencyPreset.DEFAULT, OdometryTiming.MEASURED)
    assert measured.preset == "default" and measured.odometry_timing is OdometryTiming.MEASURED
    assert LatencyParams(camera_s=0.02).preset == "custom"
    with pytest.raises(ValueError, match="latencies"):
        LatencyParams(camera_s=-0.01)
    with pytest.raises(ValueError, match="perf_clock"):
        _drone(measured)


@pytest.mark.integration
def test_an_estimate_is_applied_exactly_at_capture_plus_latency() -> None:
    """Camera 50 ms + odometry budget 30 ms: every visual velocity reaches the estimate 80 ms
    after its frame's exposure, and the estimate the tracker reads changes at that physics step
    and no other."""
    latency = LatencyParams(camera_s=0.050, odometry_budget_s=0.030)
    drone = _drone(latency)
    calls = _spy_applications(drone)
    _fly_up(drone, 2.0)  # on the oracle, so the flight does not depend on the estimate
    start = len(calls)
    changes: list[float] = []
    last = drone.estimator.velocity_for_control(drone.t)
    while drone.t < 3.0 - 1e-9:
        drone.advance_to(drone.t + drone.dt, lambda _: None)
        v = drone.estimator.velocity_for_control(drone.t)
        if v != last:
            changes.append(drone.t)
        last = v
    applied = calls[start:]
    assert len(applied) >= 25  # ≈ 30 frames a second
    for t_applied, t_frame in applied:
        assert t_applied - t_frame == pytest.approx(0.080, abs=1e-9)
    assert changes == pytest.approx([t for t, _ in applied], abs=1e-9)
    assert drone.frames_dropped == 0


@pytest.mark.integration
def test_without_latency_everything_is_used_in_the_step_that_made_it() -> None:
    """``LatencyParams.none()``: visual velocities at their frame's time, set-points in their
    control step, commands at once: the loop as it was before the delays."""
    drone = _drone(LatencyParams.none())
    calls = _spy_applications(drone)
    _fly_up(drone, 2.0)
    assert len(calls) > 20
    assert all(t_applied == t_frame for t_applied, t_frame in calls)
    drone.set_command(Command(t=drone.t, v_des=(0.1, 0.0, 0.0)))
    assert drone.command.v_des == (0.1, 0.0, 0.0)
    drone.advance_to(drone.t + 0.01, lambda _: None)
    sp = drone.setpoint
    assert sp is not None and np.allclose(drone._setpoint, (sp.thrust_N, sp.roll, sp.pitch, 0.0))


@pytest.mark.integration
def test_set_points_and_commands_arrive_after_their_links() -> None:
    latency = LatencyParams(setpoint_s=0.006, station_s=0.005)
    drone = _drone(latency)
    _fly_up(drone, 2.0)
    before = drone.setpoint
    drone.advance_to(drone.t + 0.005, lambda _: None)  # the control step at 2.00 s ran
    assert drone.setpoint is before  # its set-point is still on the serial line
    drone.advance_to(drone.t + 0.001, lambda _: None)
    assert drone.setpoint is not before
    drone.advance_to(round(drone.t, 2) + 0.01, lambda _: None)
    t = drone.t
    drone.set_command(Command(t=t, v_des=(0.2, 0.0, 0.0)))
    drone.advance_to(t + 0.004, lambda _: None)
    assert drone.command.v_des == (0.0, 0.0, 0.0)
    drone.advance_to(t + 0.005, lambda _: None)
    assert drone.command.v_des == (0.2, 0.0, 0.0)


def test_the_imu_link_rate_comes_from_the_frame_size_at_115200_bd() -> None:
    """22 bytes at 8N1 are 1.91 ms on the line: the board sends every second 1 ms sample."""
    assert serial_frame_s(MK_FRAME_BYTES) == pytest.approx(22 * 10 / 115_200)
    default = LatencyParams.default()
    assert default.imu_period_s == pytest.approx(0.002) and default.imu_s == 0.006


@pytest.mark.integration
@pytest.mark.parametrize("preset", [LatencyPreset.DEFAULT, LatencyPreset.NONE])
def test_imu_samples_reach_the_estimator_after_the_serial_link(preset: LatencyPreset) -> None:
    """In flight, at every physics step, the estimator's newest IMU sample was taken 6 or 7 ms
    before (the 6 ms link, a sample every 2 ms) while the attitude controller's gyro is the
    step's own sample; with no latency the estimator has the step's sample too."""
    latency = LatencyParams.of_preset(preset)
    drone = _drone(latency)
    _fly_up(drone, 1.5)
    lags = set()
    while drone.t < 1.7 - 1e-9:
        drone.advance_to(drone.t + drone.dt, lambda _: None)
        est = drone.estimator
        raw_gyro = drone._imu[0:3] - np.asarray(est.gyro_offset)
        np.testing.assert_allclose(est.imu_state[I_GYRO : I_GYRO + 3], raw_gyro, atol=1e-12)
        assert est.imu_time_s is not None
        lags.add(round((drone.t - est.imu_time_s) * 1000.0))
    assert lags == ({6, 7} if preset is LatencyPreset.DEFAULT else {0})


@pytest.mark.integration
@pytest.mark.parametrize("preset", [LatencyPreset.DEFAULT, LatencyPreset.NONE])
def test_a_frame_is_paired_with_the_attitude_the_estimator_has_at_its_exposure(preset) -> None:
    """The pairing model (docs/simulator.md, Latency: an assumption, not a source): eq. 3–5 of
    a frame take the roll, pitch and ω̂ the estimator has at the frame's exposure, i.e. from its
    newest IMU sample then, 6 or 7 ms older than the frame over the serial link (the frame's
    own sample with no latency), not those it has when the odometry's result arrives."""
    drone = _drone(LatencyParams.of_preset(preset))
    est = drone.estimator
    seen: list[tuple[float, float, float | None, tuple[float, ...], tuple[float, ...]]] = []
    update = est.vo.update

    def spy(t_frame, p_C0Ck_C0, R_CkC0, omega_Q, roll, pitch):
        paired = (float(roll), float(pitch), *np.asarray(omega_Q).tolist())
        now = (est.roll, est.pitch, *est.omega_Q)
        seen.append((t_frame, drone.t, est.imu_time_s, paired, now))
        return update(t_frame, p_C0Ck_C0, R_CkC0, omega_Q, roll, pitch)

    est.vo.update = spy  # type: ignore[method-assign]
    _fly_up(drone, 2.0)
    assert len(seen) > 20
    lags = set()
    for t_frame, t_call, t_imu, paired, now in seen:
        assert t_call == t_frame and paired == now
        assert t_imu is not None
        lags.add(round((t_frame - t_imu) * 1000.0))
    assert lags == ({6, 7} if preset is LatencyPreset.DEFAULT else {0})


@pytest.mark.integration
def test_a_slow_odometry_delays_and_drops_estimates_but_not_the_clock() -> None:
    """A 50 ms budget at 30 Hz: the odometry is busy all the time and gets through 20 frames a
    second (a third are dropped), each result 50 ms after the frame arrived or the previous one
    finished; simulated time runs on."""
    drone = _drone(LatencyParams(odometry_budget_s=0.050))
    calls = _spy_applications(drone)
    _fly_up(drone, 3.0)
    assert drone.t == pytest.approx(3.0)
    processed = drone.frames - drone.frames_dropped
    assert drone.frames_dropped > 0.3 * drone.frames
    assert processed <= 3.0 / 0.050 + 1
    delays = [t_applied - t_frame for t_applied, t_frame in calls]
    assert min(delays) >= 0.050 - 1e-9 and len(calls) > 0.5 * processed
    assert max(delays) <= 0.050 + 1.0 / 30.0 + 1e-9


def test_estimator_kinds() -> None:
    assert EstimatorConfig.of_kind(EstimatorKind.PAPER) == EstimatorConfig.paper()
    assert EstimatorConfig.of_kind(EstimatorKind.FUSED) == EstimatorConfig()
    assert EstimatorConfig.paper().kind is EstimatorKind.PAPER
    assert EstimatorConfig().kind is EstimatorKind.FUSED


@pytest.mark.integration
def test_measured_timing_delays_each_estimate_by_the_time_its_frame_took() -> None:
    """``OdometryTiming.MEASURED``: the compute time is what the clock saw around the frame's
    odometry (here a clock that advances 12 ms per reading: 12 ms a frame), not the budget."""
    readings = iter(range(10**6))

    def clock() -> float:
        return 0.012 * next(readings)

    latency = LatencyParams(
        camera_s=0.020, odometry_budget_s=0.5, odometry_timing=OdometryTiming.MEASURED
    )
    config = SimConfig(
        latency=latency,
        estimator=EstimatorConfig.paper(),
        velocity_source=VelocitySource.ORACLE,
    )
    drone = SimulatedDrone(config, np.random.default_rng(0), START, perf_clock=clock)
    calls = _spy_applications(drone)
    _fly_up(drone, 2.0)
    assert len(calls) > 20
    for t_applied, t_frame in calls:
        assert t_applied - t_frame == pytest.approx(0.032, abs=1e-9)
    assert drone.estimator_time_s == pytest.approx(0.012 * drone.frames)
