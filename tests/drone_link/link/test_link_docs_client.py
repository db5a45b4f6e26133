"""The minimal third-party client printed in docs/protocol.md flies the stub vehicle."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from drone_link.link.endpoints import free_port_pair

pytestmark = pytest.mark.integration

HERE = Path(__file__).resolve().parent
DOC = HERE.parents[2] / "docs" / "protocol.md"


def test_documented_client_takes_off_and_flies() -> None:
    text = DOC.read_text()
    code = re.search(r"### Minimal third-party client.*?```python\n(.*?)```", text, re.S).group(1)
    port = free_port_pair()
    code = code.replace("5555", str(port)).replace("5556", str(port + 1))
    backend = subprocess.Popen(
        [sys.executable, str(HERE / "link_vehicle_stub.py"), "--port", str(port)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert backend.stdout.readline().strip() == "serving"
        result = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, timeout=30
        )
    finally:
        backend.terminate()
        try:
            backend.wait(5.0)
        except subprocess.TimeoutExpired:
            backend.kill()
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert any("'mode': 'flying'" in line for line in lines if line.startswith("/drone/status"))
    last_truth = [line for line in lines if line.startswith("/drone/ground_truth")][-1]
    vx = float(re.search(r"'v': \[([^,]+),", last_truth).group(1))
    assert vx == pytest.approx(0.3, abs=0.02)
