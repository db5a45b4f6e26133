"""The camera view loads the compiled depth look-up when it is made, not at the first frame
(loading it from numba's cache takes ≈ 0.4 s: the first frame would be that late)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.gui

PROBE = """
from ui.app import make_application
app = make_application()
from station.window.depth_colormap import _look_up
assert not _look_up.signatures, "loaded before the view was made"
from ui.camera_view import CameraView
view = CameraView()
print(len(_look_up.signatures))
"""


def test_making_the_camera_view_loads_the_depth_kernel() -> None:
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    done = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert int(done.stdout.split()[-1]) >= 1
