"""Soak of ``hapteleop train --demo``: a long unattended flight under Xvfb, with
the GUI, the haptic loop, the recorder and the simulated drone on this machine's cores.

Opt-in (``-m slow``); ``HAPTELEOP_SOAK_S`` sets the length (default 1800 s = 30 min). Asserts:

* memory flat: the resident set of every station process at the end is < 1.10 × its value
  two minutes in (or at a fifth of the run, if shorter);
* the log continuous: no hole in the recorded 100 Hz estimates longer than 0.5 s of drone time;
* no autonomous landing: once flying, the drone stays ``flying`` until the window closes;
* the drone's clock kept up: drone time over wall time (from the log and the wall clock of the
  run) is printed, with each process's CPU share (``pytest -s`` shows them).

The figures of a run go to docs/robustness.md with this command:
``HAPTELEOP_SOAK_S=1800 .venv/bin/python -m pytest -m slow -s tests/ui/test_soak.py``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog.reader import FlightLogReader
from drone_link.messages import DroneStatus, Estimate, FlightMode

REPO_ROOT = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.gui, pytest.mark.integration, pytest.mark.slow]
_TICK = os.sysconf("SC_CLK_TCK")


def _marked(marker: str) -> list[int]:
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            if marker.encode() in Path(f"/proc/{pid}/environ").read_bytes():
                found.append(int(pid))
        except OSError:
            continue
    return found


def _sample(pid: int) -> tuple[str, int, float] | None:
    """``(command line, RSS [kB], CPU time [s])`` of ``pid``, None once it has gone."""
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        status = Path(f"/proc/{pid}/status").read_text()
        stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    rss = next(int(line.split()[1]) for line in status.splitlines() if line.startswith("VmRSS"))
    return cmd, rss, (int(stat[11]) + int(stat[12])) / _TICK


def _role(pid: int, cmd: str) -> str:
    """The station process ``pid`` is: the drone and the window by their command lines; the
    haptic loop and the recorder are both multiprocessing children, told apart by the
    recorder's compression library in their memory maps; multiprocessing's resource tracker
    is a process of its own."""
    if "resource_tracker" in cmd:
        return "tracker"
    for role in ("drone", "train"):
        if role in cmd:
            return "GUI (train)" if role == "train" else role
    try:
        maps = Path(f"/proc/{pid}/maps").read_bytes()
    except OSError:
        return f"pid {pid}"
    return "recorder" if b"zstandard" in maps else "haptic"


@pytest.fixture
def display() -> str:
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb not installed (setup.sh installs it)")
    number = 90 + os.getpid() % 9
    proc = subprocess.Popen(
        ["Xvfb", f":{number}", "-screen", "0", "1600x1000x24", "-nolisten", "tcp"]
    )
    deadline = time.monotonic() + 20.0
    while not Path(f"/tmp/.X11-unix/X{number}").exists():
        assert proc.poll() is None and time.monotonic() < deadline, "Xvfb did not start"
        time.sleep(0.1)
    yield f":{number}"
    proc.terminate()
    proc.wait(10)


def test_train_demo_soak(tmp_path: Path, display: str) -> None:
    soak_s = float(os.environ.get("HAPTELEOP_SOAK_S", "1800"))
    warm_s = min(120.0, soak_s / 5.0)
    marker = f"HAPTELEOP_SOAK={uuid.uuid4().hex}"
    env = {**os.environ, "DISPLAY": display, "XDG_CONFIG_HOME": str(tmp_path / "cfg")}
    env.pop("QT_QPA_PLATFORM", None)
    env[marker.split("=")[0]] = marker.split("=")[1]
    cmd = [sys.executable, "-m", "station.cli", "train", "--demo", "--gamepad", "none"]
    cmd += ["--log-dir", str(tmp_path / "logs"), "--quit-after", f"{soak_s:g}"]
    wall0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=REPO_ROOT, env=env, stderr=subprocess.PIPE, text=True)
    warm: dict[str, tuple[int, float]] = {}
    last: dict[str, tuple[int, float]] = {}
    try:
        while proc.poll() is None:
            elapsed = time.monotonic() - wall0
            samples = [(pid, _sample(pid)) for pid in _marked(marker)]
            now = {_role(pid, s[0]): (s[1], s[2]) for pid, s in samples if s is not None}
            if not warm and elapsed >= warm_s:
                warm = dict(now)
            if elapsed > warm_s:
                last = {**last, **now}
            time.sleep(5.0)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    wall_s = time.monotonic() - wall0
    assert proc.returncode == 0, err[-2000:]
    (log,) = (tmp_path / "logs").glob("*.mcap")
    with FlightLogReader(log) as reader:
        t_est = np.array([e.message.t for e in reader.iter_messages(Estimate.TOPIC)])
        recorder = reader.metadata().get("recorder", {})
        modes = [(e.message.t, e.message.mode) for e in reader.iter_messages(DroneStatus.TOPIC)]
    flying = [t for t, mode in modes if mode is FlightMode.FLYING]
    assert flying, "the demo never flew"
    t_close = modes[-1][0] - 5.0  # closing the window may land it: not the drone's own doing
    after = [mode for t, mode in modes if flying[0] <= t < t_close]
    landed_by_itself = [m for m in after if m is not FlightMode.FLYING]
    drone_s = float(t_est[-1] - t_est[0])
    print(f"\nsoak {soak_s:g} s: drone time {drone_s:.1f} s over wall {wall_s:.1f} s")
    for role, (rss, cpu) in sorted(last.items()):
        rss0, cpu0 = warm.get(role, (rss, cpu))
        share = (cpu - cpu0) / max(soak_s - warm_s, 1.0)
        print(
            f"  {role:9} RSS {rss0 / 1024:7.1f} -> {rss / 1024:7.1f} MiB, CPU {100 * share:5.1f} %"
        )
    gaps = np.diff(t_est)
    holes = [(float(t_est[i]), float(gaps[i])) for i in np.flatnonzero(gaps >= 0.5)]
    print(f"  recorder: {recorder}")
    assert not holes, f"holes in the recorded estimates (drone time, length [s]): {holes}"
    assert not landed_by_itself, f"left flying by itself: {sorted({m.value for m in after})}"
    for role, (rss, _) in last.items():
        rss0 = warm.get(role, (rss, 0.0))[0]
        assert rss < 1.10 * rss0, f"{role}: RSS {rss0} kB -> {rss} kB"
