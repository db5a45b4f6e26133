"""A non-editable install works from any directory: ``pip install .`` into a fresh environment,
then ``hapteleop simulate`` and ``hapteleop train`` find the arenas and the vehicles there
(``<prefix>/share/hapteleop/assets``), not in the checkout."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.integration


def _clean_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "HAPTELEOP_ASSETS")}


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv with hapteleop installed from a wheel built from the checkout; its
    dependencies are borrowed from the test environment (a path entry, not a copy)."""
    root = tmp_path_factory.mktemp("install")
    wheels = root / "wheels"
    build = [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels), "."]
    subprocess.run(build, cwd=REPO_ROOT, check=True, timeout=600)
    env_dir = root / "venv"
    venv.create(env_dir, with_pip=False)
    bin_dir = env_dir / "bin"
    (wheel,) = wheels.glob("hapteleop-*.whl")
    install = [sys.executable, "-m", "pip", "--python", str(bin_dir / "python"), "install"]
    # From another directory and without PYTHONPATH: the checkout's egg-info must not make
    # pip believe hapteleop is installed already.
    subprocess.run(
        [*install, "-q", "--no-deps", str(wheel)],
        cwd=root,
        env=_clean_env(),
        check=True,
        timeout=600,
    )
    site = subprocess.run(
        [str(bin_dir / "python"), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    (Path(site) / "borrowed_deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    return bin_dir


def _run(bin_dir: Path, cwd: Path, *args: str, env: dict | None = None) -> str:
    proc = subprocess.run(
        [str(bin_dir / "hapteleop"), *args],
        cwd=cwd,
        env={**_clean_env(), **(env or {})},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_the_installed_copy_is_not_the_checkout(installed: Path, tmp_path: Path) -> None:
    where = subprocess.run(
        [str(installed / "python"), "-c", "import drone_link.assets as a; print(a.assets_dir())"],
        cwd=tmp_path,
        env=_clean_env(),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert not Path(where).is_relative_to(REPO_ROOT), where
    assert (Path(where) / "vehicles" / "quad250_d435.json").is_file()
    assert (Path(where) / "scenarios" / "approach.json").is_file()


def test_simulate_and_train_run_from_another_directory(installed: Path, tmp_path: Path) -> None:
    out = _run(
        installed, tmp_path, "simulate", "--scenario", "hover", "--duration", "3",
        "--vehicle", "quad250_d435", "--camera", "320x240", "--out", "run", "--quiet",
    )  # fmt: skip
    summary = json.loads(out)
    assert summary["collisions"] == 0
    assert (tmp_path / "run" / "flight.mcap").stat().st_size > 0
    _run(
        installed, tmp_path, "train", "--no-record", "--quit-after", "6", "--gamepad", "none",
        env={"QT_QPA_PLATFORM": "offscreen", "XDG_CONFIG_HOME": str(tmp_path / "cfg")},
    )  # fmt: skip
