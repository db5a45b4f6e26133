"""``hapteleop camera-info``: the camera_info a source publishes, its measured rate, and one
line (no traceback) for every way a camera can be missing."""

from __future__ import annotations

import re
import sys

import numpy as np
import pytest

from drone_link.datasets.tum import TumSequenceWriter
from drone_link.vehicle.description import load_vehicle
from station.cli import main

FR1 = "tum_fr1_xyz_first10"


@pytest.mark.dataset
def test_a_sequence_prints_its_camera_info_and_its_rate(shared_data, capsys):
    argv = ["camera-info", "--camera", f"sequence:{shared_data / FR1}", "--intrinsics", "fr1"]
    assert main([*argv, "--duration", "30", "--vehicle", "quad250_d435"]) == 0
    out = capsys.readouterr().out
    assert "camera:     TUM RGB-D sequence tum_fr1_xyz_first10" in out
    assert "intrinsics: fx 517.300  fy 516.500  cx 318.600  cy 255.300 px" in out
    assert "depth:      1 mm per unit, range 0.2 to 6 m" in out  # the D435 vehicle's range
    mount = load_vehicle("quad250_d435").mount
    assert f"p_QC_Q ({', '.join(f'{v:+.3f}' for v in mount.p_QC_Q)}) m" in out
    # without --loop the 9 frames end the measurement early (a loaded machine decodes
    # slower than 30 Hz and skips some; the last is always read); the rate is on their stamps
    frames = re.search(r"frames: +(\d+) of 640 x 480 px over ([\d.]+) s of stamps", out)
    assert frames is not None and 2 <= int(frames[1]) <= 9
    assert float(frames[2]) == pytest.approx(0.30, abs=0.01)
    assert "ended after 9 frames" in out and "camera OK" in out


def test_a_rate_measured_on_the_stamps(tmp_path, capsys):
    """A 25 Hz sequence written here: nominal 25 Hz, and the rate measured on its stamps."""
    writer = TumSequenceWriter(tmp_path)
    for k in range(20):
        writer.add(10.0 + k / 25.0, np.zeros((6, 8, 3), np.uint8), np.full((6, 8), 1.25))
    writer.close()
    argv = ["camera-info", "--camera", f"sequence:{tmp_path}", "--intrinsics", "5,5,3.5,2.5"]
    assert main([*argv, "--duration", "30"]) == 0
    out = capsys.readouterr().out
    assert "image:      8 x 6 px at 25.00 Hz (nominal)" in out
    # frames a loaded machine was too slow for are skipped: the rate is on the stamps read
    frames = re.search(r"frames: +(\d+) of 8 x 6 px over ([\d.]+) s of stamps = ([\d.]+) Hz", out)
    assert frames is not None and 2 <= int(frames[1]) <= 20 and frames[2] == "0.76"
    assert float(frames[3]) == pytest.approx((int(frames[1]) - 1) / 0.76, abs=0.01)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("sequence:/nonexistent", "/nonexistent: not a directory"),
        ("realsense:/nonexistent.db3", "realsense: no such recording: /nonexistent.db3"),
    ],
)
def test_a_missing_source_is_one_line_and_exit_1(spec, message, capsys):
    assert main(["camera-info", "--camera", spec]) == 1
    err = capsys.readouterr().err
    assert err == f"hapteleop camera-info: error: {message}\n"


def test_a_missing_driver_is_one_line(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)
    assert main(["camera-info", "--camera", "realsense"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'hapteleop[realsense]'" in err


def test_a_bad_spec_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["camera-info", "--camera", "webcam:0"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown kind 'webcam'" in err


def test_sequence_options_on_another_camera_are_refused(capsys):
    assert main(["camera-info", "--camera", "openni2", "--loop"]) == 1
    assert "apply to sequence:DIR only" in capsys.readouterr().err
