"""Training scenario files: the shipped ones load, bad ones fail with one line naming the key."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from station.training.scenario import (
    ApproachTask,
    CorridorTask,
    LandingTask,
    ScenarioFileError,
    SlalomTask,
    load_training_scenario,
    training_scenario_names,
)
from station.training_sim import lateral_clearance, load_arena

REPO_ROOT = Path(__file__).resolve().parents[3]
APPROACH = json.loads((REPO_ROOT / "assets" / "scenarios" / "approach.json").read_text())


def test_the_shipped_scenarios_load_with_their_tasks_and_start_in_free_space() -> None:
    names = training_scenario_names()
    assert {"approach", "slalom", "landing", "corridor"} <= set(names)
    kinds = {
        "approach": ApproachTask,
        "slalom": SlalomTask,
        "landing": LandingTask,
        "corridor": CorridorTask,
    }
    for name in names:
        scenario = load_training_scenario(name)
        assert scenario.name == name
        assert isinstance(scenario.task, kinds[name])
        arena = load_arena(scenario.arena)
        x, y = scenario.start_xy_m
        assert lateral_clearance(arena)((x, y, 1.0)) > 0.377  # the MK-Quadro's body fits
    assert load_training_scenario("approach").arena == "paper"  # the paper's task
    assert {load_training_scenario(n).arena for n in names} >= {"corridor", "cluttered"}


def test_a_scenario_loads_from_a_file_named_after_it(tmp_path: Path) -> None:
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(APPROACH))
    assert load_training_scenario(path).name == "mine"
    assert load_training_scenario(path).start_option() == "--start=-2.3,0.0,0.0"


def _edited(**changes: object) -> dict:
    data = copy.deepcopy(APPROACH)
    for dotted, value in changes.items():
        keys = dotted.split("__")
        node = data
        for key in keys[:-1]:
            node = node[key]
        if value is None:
            del node[keys[-1]]
        else:
            node[keys[-1]] = value
    return data


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"arena": None}, "approach.json.arena: missing"),
        ({"time_limit_s": -5}, "time_limit_s: must be > 0"),
        ({"time_limit_s": "long"}, "time_limit_s: expected a finite number"),
        ({"start__xy_m": [0.0, 0.0]}, "start.xy_m: (0.0, 0.0, 0.5) is not in free space"),
        ({"start__xy_m": [9.0, 0.0]}, "start.xy_m: (9.0, 0.0, 0.5) is not in free space"),
        ({"start__xy_m": [1.0]}, "start.xy_m: expected 2 numbers"),
        ({"task__kind": "juggling"}, "task.kind: 'juggling' is not a valid TaskKind"),
        ({"task__zone__min_m": [0, 0, 2]}, "task.zone: max_m must exceed min_m"),
        ({"task__max_heading_error_deg": 270}, "must be at most 180"),
        ({"task__speed": 1}, "task: unknown keys ['speed']"),
        ({"demo__waypoints_m": []}, "demo.waypoints_m: expected a non-empty list"),
        ({"demo__land": "yes"}, "demo.land: expected true or false"),
        ({"arena": "nowhere"}, "approach.json.arena:"),
        ({"version": 2}, "version: 2 is not supported"),
    ],
)
def test_a_bad_scenario_file_fails_with_one_line_naming_the_key(
    tmp_path: Path, changes: dict, message: str
) -> None:
    path = tmp_path / "approach.json"
    path.write_text(json.dumps(_edited(**changes)))
    with pytest.raises(ScenarioFileError) as caught:
        load_training_scenario(path)
    text = str(caught.value)
    assert message in text
    assert "\n" not in text
    assert str(path) in text


def test_unknown_names_and_unreadable_files_fail_with_one_line(tmp_path: Path) -> None:
    with pytest.raises(ScenarioFileError, match=r"unknown scenario 'nope' \(known: approach, "):
        load_training_scenario("nope")
    broken = tmp_path / "broken.json"
    broken.write_text("{ not json")
    with pytest.raises(ScenarioFileError, match="not valid JSON"):
        load_training_scenario(broken)
    with pytest.raises(ScenarioFileError, match="No such file"):
        load_training_scenario(tmp_path / "missing.json")
    slalom = json.loads((REPO_ROOT / "assets" / "scenarios" / "slalom.json").read_text())
    slalom["task"]["gates"][1] = [[0.0, 1.0], [0.0, 1.05]]
    broken.write_text(json.dumps(slalom))
    with pytest.raises(ScenarioFileError, match=r"task.gates: gate 1: its posts are less"):
        load_training_scenario(broken)
