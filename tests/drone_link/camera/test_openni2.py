"""``openni2``: what can run without an Xtion: the missing package, the missing runtime, no
camera, the intrinsics OpenNI2's fields of view give, and streaming from the runtime's own
virtual device (``Dummy``: 320 × 240 depth and colour at 30 Hz, no registration, no fields of
view)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drone_link.camera import openni2 as openni2_source
from drone_link.camera.source import CameraSourceError
from drone_link.vehicle.description import load_vehicle

REPO = Path(__file__).resolve().parents[3]


def _runtime_dir() -> str | None:
    return next(
        (d for d in openni2_source.RUNTIME_DIRS if (Path(d) / "libOpenNI2.so").is_file()), None
    )


@pytest.fixture
def runtime() -> str:
    """The OpenNI2 runtime's directory (skips without the package or the runtime)."""
    pytest.importorskip("openni", reason="the openni package (extra 'openni') is not installed")
    found = _runtime_dir()
    if found is None:
        pytest.skip("no OpenNI2 runtime here (apt install libopenni2-dev)")
    return found


def test_without_the_openni_package_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "openni", None)  # import openni now fails
    with pytest.raises(CameraSourceError, match=r"pip install 'hapteleop\[openni\]'") as info:
        openni2_source.open_openni2(None)
    assert "\n" not in str(info.value)


def test_without_the_runtime_the_error_is_one_line_with_the_fix(tmp_path):
    pytest.importorskip("openni", reason="the openni package (extra 'openni') is not installed")
    # its own process: the openni package keeps the first runtime it loaded for good
    code = (
        "from drone_link.camera.openni2 import open_openni2\n"
        "from drone_link.camera.source import CameraSourceError\n"
        "try:\n"
        f"    open_openni2(None, runtime_dirs=({str(tmp_path)!r},))\n"
        "except CameraSourceError as exc:\n"
        "    print(exc)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == 1
    assert "the OpenNI2 runtime (libOpenNI2.so) is not installed" in lines[0]
    assert "apt install libopenni2-dev" in lines[0] and str(tmp_path) in lines[0]


def test_with_the_runtime_and_no_camera_the_error_is_one_line(runtime):
    from openni import openni2

    openni2.initialize([runtime])
    if openni2.Device.enumerate_uris():
        pytest.skip("an OpenNI2 camera is plugged in")
    with pytest.raises(CameraSourceError, match="openni2: no OpenNI2 camera found") as info:
        openni2_source.open_openni2(None, runtime_dirs=(runtime,))
    assert "\n" not in str(info.value)
    with pytest.raises(CameraSourceError, match=r"openni2: cannot open /nonexistent\.oni"):
        openni2_source.open_openni2("/nonexistent.oni", runtime_dirs=(runtime,))


def test_a_camera_that_cannot_register_depth_to_colour_is_refused(runtime):
    with pytest.raises(CameraSourceError) as info:
        openni2_source.open_openni2("Dummy", runtime_dirs=(runtime,))
    assert str(info.value) == "openni2: Table Tennis cannot register depth to colour"


def test_the_virtual_device_streams_pairs_at_its_own_intervals(runtime):
    xtion = load_vehicle("mk_quadro").camera
    source = openni2_source.open_openni2(
        "Dummy", nominal=xtion, runtime_dirs=(runtime,), require_registration=False
    )
    try:
        frames = [source.read(2.0) for _ in range(6)]
    finally:
        source.close()
    assert all(f is not None for f in frames)
    for depth, color in frames:
        assert depth.t == color.t
        assert depth.depth_mm.shape == (240, 320) and depth.depth_mm.dtype == np.uint16
        assert color.rgb.shape == (240, 320, 3) and color.rgb.dtype == np.uint8
        assert 0 < np.count_nonzero(depth.depth_mm) < depth.depth_mm.size
    periods = np.diff([d.t for d, _ in frames]) / 0.033  # the device stamps 33 000 µs apart
    assert np.all(periods > 0.5)
    np.testing.assert_allclose(periods, np.rint(periods), atol=1e-6)
    # no fields of view from this driver: the vehicle camera's intrinsics, the device's name
    camera = source.camera
    assert camera.model == "Table Tennis"
    assert (camera.fx, camera.fy, camera.cx, camera.cy) == (xtion.fx, xtion.fy, xtion.cx, xtion.cy)


def test_without_fields_of_view_or_a_vehicle_camera_the_error_says_so(runtime):
    with pytest.raises(CameraSourceError, match="reports no fields of view"):
        openni2_source.open_openni2("Dummy", runtime_dirs=(runtime,), require_registration=False)


def test_the_xtion_fields_of_view_give_the_vehicle_files_intrinsics():
    """The paper's 58° × 45° at QVGA (the mk_quadro file derives its fx, fy the same way)."""
    camera = openni2_source._camera_model(
        "PrimeSense PS1080", math.radians(58.0), math.radians(45.0), (320, 240, 30)
    )
    xtion = load_vehicle("mk_quadro").camera
    assert camera.model == "PrimeSense PS1080"
    assert (camera.width, camera.height, camera.rate_hz) == (320, 240, 30.0)
    assert camera.fx == pytest.approx(xtion.fx, rel=1e-12)
    assert camera.fy == pytest.approx(xtion.fy, rel=1e-12)
    assert (camera.cx, camera.cy) == (xtion.cx, xtion.cy)
