"""The paper's pipeline with the modelled delays (docs/estimation.md, "The paper's pipeline in the
closed loop"): ``paper-lead`` flies the §4 scenario; its two changes are each needed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drone_link.estimation.estimator_config import EstimatorConfig
from drone_link.evaluation.flight_score import run_scenario
from drone_link.messages import Command, GroundTruth
from drone_link.sim.scenarios import get_scenario
from drone_link.sim.simulated_drone import SimConfig

pytestmark = pytest.mark.integration


def _fly(estimator: EstimatorConfig, duration_s: float | None = None):
    truth: list[GroundTruth] = []
    commands: list[Command] = []

    def sink(message) -> None:
        if isinstance(message, GroundTruth):
            truth.append(message)
        elif isinstance(message, Command):
            commands.append(message)

    scenario = get_scenario("paper")
    if duration_s is not None:
        scenario = dataclasses.replace(scenario, duration_s=duration_s)
    summary = run_scenario(scenario, SimConfig(estimator=estimator), 0, sink)
    return summary, truth, commands


def _worst_drive_second(truth: list[GroundTruth], commands: list[Command]) -> float:
    """Worst per-second RMSE [m/s] of the true velocity against the command over 21–28 s (the
    second after the command's step at 20 s left out)."""
    t_cmd = np.array([c.t for c in commands])
    v_cmd = np.array([c.v_des for c in commands])
    worst = 0.0
    for start in range(21, 28):
        rows = [m for m in truth if start <= m.t < start + 1]
        v = np.array([m.v for m in rows])
        idx = np.searchsorted(t_cmd, [m.t for m in rows], side="right") - 1
        worst = max(worst, float(np.sqrt(np.mean((v - v_cmd[idx]) ** 2, axis=0)).max()))
    return worst


def test_paper_lead_flies_the_paper_scenario_with_the_delays() -> None:
    summary, truth, commands = _fly(EstimatorConfig.paper_lead())
    assert summary["estimator"] == "paper-lead" and summary["latency"] == "default"
    assert summary["collisions"] == 0, summary
    for axis, rmse in summary["velocity_rmse_mps"].items():
        assert rmse <= 0.05, (axis, summary)
    assert _worst_drive_second(truth, commands) <= 0.03


def test_without_the_lead_the_lighter_one_euro_alone_does_not_hold_the_drive() -> None:
    """The margin analysis: f_min 2 Hz without the lead leaves the lab's K_v at −12°."""
    no_lead = dataclasses.replace(EstimatorConfig.paper_lead(), tracker_lead=False)
    summary, truth, commands = _fly(no_lead, duration_s=28.0)
    assert summary["collisions"] > 0 or _worst_drive_second(truth, commands) > 0.03
