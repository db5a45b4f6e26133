"""Settings: validation, the per-user file location and the safety of the user's file."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

import station.settings as settings_module
from haptics.device import DeviceKind
from station.settings import (
    SETTINGS_VERSION,
    Settings,
    SettingsError,
    load_settings,
    loop_config_from_settings,
    save_settings,
    settings_path,
)
from station.teleop.haptic_loop import HapticLoopConfig
from station.teleop.mapping import MappingParams


def test_path_honours_xdg_config_home(tmp_path: Path) -> None:
    env = {"XDG_CONFIG_HOME": str(tmp_path / "cfg")}
    assert settings_path(env) == tmp_path / "cfg" / "hapteleop" / "settings.json"


@pytest.mark.parametrize("value", ["", "relative/dir"])
def test_path_ignores_empty_or_relative_xdg(value: str) -> None:
    # XDG Base Directory spec: a relative path is invalid and must be ignored.
    expected = Path.home() / ".config" / "hapteleop" / "settings.json"
    assert settings_path({"XDG_CONFIG_HOME": value}) == expected
    assert settings_path({}) == expected


def test_missing_file_gives_defaults(tmp_path: Path) -> None:
    assert load_settings(tmp_path / "none.json") == Settings()


def test_round_trip_keeps_every_field(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "settings.json"
    s = Settings(k_v=7.5, k_psi=3.0, device=DeviceKind.OMEGA, arena="other", deadman_button=2)
    assert save_settings(s, path) is None
    assert load_settings(path) == s
    data = json.loads(path.read_text())
    assert data["version"] == SETTINGS_VERSION
    assert data["device"] == "omega"


def test_default_gains_are_the_labs_force_cue() -> None:
    # docs/references.md [R-HAPTIC-CUE-LAB]: K_p = −20 N/m, K_d = −5 N·s/m, K_e = 100 N/m
    # (λ is M⁺'s job, no setting).
    s = Settings()
    assert (s.force_k_p_N_per_m, s.force_k_d_Ns_per_m) == (-20.0, -5.0)
    assert s.force_k_e_N_per_m == 100.0
    assert "force_lambda" not in s.to_dict()


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("k_v", 0.0),
        ("k_psi", -1.0),
        ("force_k_p_N_per_m", 5.0),
        ("force_k_e_N_per_m", -1.0),
        ("deadman_button", 16),
        ("plot_window_s", 0.5),
        ("k_v", float("nan")),
        ("arena", " "),
    ],
)
def test_out_of_range_values_are_rejected(field: str, value: object) -> None:
    with pytest.raises(SettingsError, match=field):
        dataclasses.replace(Settings(), **{field: value})


def test_corrupt_json_raises_and_leaves_the_file(tmp_path: Path) -> None:
    path = tmp_path / "settings.json"
    path.write_text('{"k_v": 5.0,\n "k_psi": }\n')
    before = path.read_bytes()
    with pytest.raises(SettingsError, match=r"not valid JSON \(line 2") as info:
        load_settings(path)
    assert str(path) in str(info.value)
    assert path.read_bytes() == before


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"k_v": "fast"}, "k_v must be a number"),
        ({"deadman_button": 1.5}, "deadman_button must be an integer"),
        ({"device": "joystick"}, "device must be one of omega, mock"),
        ({"k_v": -3.0}, "k_v must be > 0"),
        ({"version": 99}, "version 99 is not supported"),
        ([1, 2], "expected a JSON object"),
    ],
)
def test_invalid_contents_name_the_key(tmp_path: Path, data: object, match: str) -> None:
    path = tmp_path / "settings.json"
    path.write_text(json.dumps(data))
    before = path.read_bytes()
    with pytest.raises(SettingsError, match=match):
        load_settings(path)
    assert path.read_bytes() == before


def test_missing_keys_take_defaults_and_unknown_keys_survive_a_save(tmp_path: Path) -> None:
    path = tmp_path / "settings.json"
    path.write_text(json.dumps({"k_v": 4.0, "from_a_newer_version": {"x": 1}}))
    s = load_settings(path)
    assert s == dataclasses.replace(Settings(), k_v=4.0)
    save_settings(dataclasses.replace(s, k_psi=2.0), path)
    data = json.loads(path.read_text())
    assert data["from_a_newer_version"] == {"x": 1}
    assert (data["k_v"], data["k_psi"]) == (4.0, 2.0)


def test_saving_over_a_corrupt_file_moves_it_aside(tmp_path: Path) -> None:
    path = tmp_path / "settings.json"
    path.write_text("{not json")
    moved = save_settings(Settings(k_v=3.0), path)
    assert moved is not None and moved.name.startswith("settings.json.corrupt-")
    assert moved.read_text() == "{not json"
    assert load_settings(path).k_v == 3.0


def test_a_failed_write_keeps_the_old_file_and_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "settings.json"
    save_settings(Settings(k_v=2.0), path)
    before = path.read_bytes()

    def broken_dump(*args: object, **kwargs: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(settings_module.json, "dump", broken_dump)
    with pytest.raises(OSError, match="disk full"):
        save_settings(Settings(k_v=9.0), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["settings.json"]


def test_an_old_file_with_the_depth_range_loads_with_a_note_and_saves_without_it(
    tmp_path: Path, capsys
) -> None:
    # Earlier versions held the camera's depth range; it comes from the drone's camera_info now.
    path = tmp_path / "settings.json"
    path.write_text(json.dumps({"version": 1, "k_v": 6.0, "depth_min_m": 0.5, "depth_max_m": 4.0}))
    notes: list[str] = []
    assert load_settings(path, notes.append) == Settings(k_v=6.0)
    assert len(notes) == 2 and all(str(path) in n and "ignored" in n for n in notes)
    assert {n.split(": ")[1].split()[0] for n in notes} == {"depth_min_m", "depth_max_m"}
    load_settings(path)  # the default note goes to stderr, one line per key
    assert capsys.readouterr().err.count("is ignored") == 2
    save_settings(Settings(k_v=6.0), path)
    assert not {"depth_min_m", "depth_max_m"} & json.loads(path.read_text()).keys()


def test_default_settings_leave_the_default_loop_as_it_is() -> None:
    """k_v, k_ψ, K_p, K_d and K_e have one default each: the settings' are the loop's."""
    base = HapticLoopConfig()
    assert loop_config_from_settings(Settings(), base) == base


def test_settings_dialog_gains_reach_the_loop_config() -> None:
    settings = Settings(
        k_v=7.5, k_psi=3.0, force_k_p_N_per_m=-30.0, force_k_e_N_per_m=50.0, deadman_button=2
    )
    cfg = loop_config_from_settings(settings, HapticLoopConfig(alpha_rad=0.3))
    assert (cfg.mapping.k_v, cfg.mapping.k_psi, cfg.deadman_button) == (7.5, 3.0, 2)
    assert (cfg.cue.k_p_N_per_m, cfg.cue.k_d_Ns_per_m, cfg.cue.k_e_N_per_m) == (-30.0, -5.0, 50.0)
    assert cfg.alpha_rad == 0.3 and cfg.mapping.deadband_m == MappingParams().deadband_m
