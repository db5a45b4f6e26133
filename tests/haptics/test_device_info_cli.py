"""``hapteleop device-info`` end to end: fake SDK via HAPTELEOP_DHD_LIBRARY, no SDK, mock."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from haptics.dhd import ENV_LIBRARY, ENV_SDK_ROOT, find_library
from haptics.errors import SdkNotFoundError
from station.cli import main

REPO_ROOT = Path(__file__).resolve().parents[2]


def _cli(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "station.cli", "device-info", *args],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )


def _env_without_sdk() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in (ENV_LIBRARY, ENV_SDK_ROOT)}


@pytest.mark.integration
def test_omega_through_the_fake_sdk_works_end_to_end(fake_lib_paths: tuple[Path, Path]) -> None:
    env = _env_without_sdk() | {ENV_LIBRARY: str(fake_lib_paths[0])}
    result = _cli("--device", "omega", "--duration", "0.6", env=env)
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "Force Dimension SDK 3.17.0.9999" in out
    assert "omega.6 (SDK type 34)" in out
    assert "max 12 N (device and software)" in out
    assert "com rate: 4.00 kHz" in out
    assert "p_D=(" in out and "kHz, worst period" in out
    assert out.rstrip().endswith("device OK: omega.6")


@pytest.mark.integration
def test_without_any_sdk_it_says_what_to_do_and_fails(tmp_path: Path) -> None:
    env = _env_without_sdk()
    try:
        find_library(env)
    except SdkNotFoundError:
        pass
    else:
        pytest.skip("a Force Dimension SDK is installed on this machine")
    result = _cli("--duration", "0.1", env=env)
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert ENV_LIBRARY in lines[0] and ENV_SDK_ROOT in lines[0] and "--device mock" in lines[0]


@pytest.mark.integration
def test_mock_device_needs_no_sdk() -> None:
    result = _cli("--device", "mock", "--duration", "0.3", env=_env_without_sdk())
    assert result.returncode == 0, result.stderr
    assert "device OK: mock omega.6 (virtual handle)" in result.stdout


def test_wrong_device_is_a_one_line_error(fake_env: Path, hooks: Any, capsys) -> None:
    hooks.setSystemType(63)
    assert main(["device-info", "--duration", "0.05"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("hapteleop device-info: error: the device found is a delta.3")


def test_unplugged_device_is_a_one_line_error(fake_env: Path, hooks: Any, capsys) -> None:
    hooks.disconnect()
    assert main(["device-info", "--duration", "0.05"]) == 1
    assert "check cable and power" in capsys.readouterr().err


def test_too_slow_a_loop_exits_2_and_leaves_the_device_closed(fake_env: Path, hooks: Any, capsys):
    assert main(["device-info", "--duration", "0.05", "--min-rate", "1e12"]) == 2
    assert "below --min-rate" in capsys.readouterr().err
    assert not hooks.flags()["open"]


@pytest.mark.parametrize("bad", ["0", "-1", "nan", "abc"])
def test_bad_duration_is_rejected_by_the_parser(bad: str, capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["device-info", "--duration", bad])
    assert info.value.code == 2
    assert "--duration" in capsys.readouterr().err


@pytest.mark.parametrize("bad", ["200", "-2", "x"])
def test_bad_index_is_rejected_by_the_parser(bad: str, capsys) -> None:
    with pytest.raises(SystemExit):
        main(["device-info", "--index", bad])
    assert "--index" in capsys.readouterr().err
