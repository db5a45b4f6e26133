"""``--camera SPEC``: parsing, and one line for every way opening can fail."""

from __future__ import annotations

import sys
from types import ModuleType

import pytest

from drone_link.camera import spec as spec_module
from drone_link.camera.sequence import SequenceSource
from drone_link.camera.source import CameraSourceError
from drone_link.camera.spec import CameraKind, CameraSpec, SequenceOptions, open_camera_source
from drone_link.vehicle.description import load_vehicle


@pytest.mark.parametrize(
    ("text", "kind", "argument"),
    [
        ("sim:tcp://127.0.0.1:5600", CameraKind.SIM, "tcp://127.0.0.1:5600"),
        ("sequence:/data/fr1 xyz", CameraKind.SEQUENCE, "/data/fr1 xyz"),
        ("realsense", CameraKind.REALSENSE, None),
        ("RealSense:031422250497", CameraKind.REALSENSE, "031422250497"),
        ("realsense:flight.db3", CameraKind.REALSENSE, "flight.db3"),
        ("openni2", CameraKind.OPENNI2, None),
        ("openni2:take1.oni", CameraKind.OPENNI2, "take1.oni"),
    ],
)
def test_the_spec_forms(text, kind, argument):
    parsed = CameraSpec.parse(text)
    assert (parsed.kind, parsed.argument) == (kind, argument)
    assert CameraSpec.parse(str(parsed)) == parsed


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("kinect", "unknown kind 'kinect' (use sim:ENDPOINT, sequence:DIR"),
        ("", "unknown kind ''"),
        ("sequence", "wants sequence:DIR"),
        ("sim", "wants sim:ENDPOINT"),
        ("realsense:", "nothing after 'realsense:'"),
    ],
)
def test_bad_specs_are_one_line(text, message):
    with pytest.raises(CameraSourceError) as info:
        CameraSpec.parse(text)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_sim_without_its_socket_module_says_so(monkeypatch):
    monkeypatch.setattr(spec_module, "SIM_SOCKET_MODULE", "drone_link.camera.no_such_socket")
    with pytest.raises(CameraSourceError) as info:
        open_camera_source("sim:tcp://127.0.0.1:5600", nominal=load_vehicle().camera)
    assert str(info.value) == (
        "camera sim:tcp://127.0.0.1:5600: this build has no simulator camera socket "
        "(drone_link.camera.no_such_socket)"
    )


def test_sim_hands_the_endpoint_and_the_vehicle_camera_to_the_socket_module(monkeypatch):
    """The call fc-sim's module (not on this branch) is written against."""
    opened = []
    stub = ModuleType("sim_socket_stub")
    stub.SimCameraSource = lambda endpoint, camera: opened.append((endpoint, camera)) or "src"
    monkeypatch.setitem(sys.modules, "sim_socket_stub", stub)
    monkeypatch.setattr(spec_module, "SIM_SOCKET_MODULE", "sim_socket_stub")
    camera = load_vehicle("quad250_d435").camera
    assert open_camera_source("sim:ipc:///tmp/cam", nominal=camera) == "src"
    assert opened == [("ipc:///tmp/cam", camera)]
    with pytest.raises(CameraSourceError, match="needs the vehicle's"):
        open_camera_source("sim:ipc:///tmp/cam")


def test_a_missing_driver_is_one_line_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)
    with pytest.raises(CameraSourceError) as info:
        open_camera_source("realsense")
    assert "pip install 'hapteleop[realsense]'" in str(info.value)


def test_sequence_options_belong_to_sequences():
    with pytest.raises(CameraSourceError, match="apply to sequence:DIR only"):
        open_camera_source("realsense", sequence=SequenceOptions(intrinsics="fr1"))


@pytest.mark.dataset
def test_a_sequence_opens_with_a_tum_preset(shared_data):
    source = open_camera_source(
        f"sequence:{shared_data / 'tum_fr1_xyz_first10'}",
        sequence=SequenceOptions(intrinsics="fr1", loop=True),
    )
    assert isinstance(source, SequenceSource)
    assert (source.camera.fx, source.camera.fy) == (517.3, 516.5)


@pytest.mark.dataset
def test_bad_intrinsics_are_one_line(shared_data):
    with pytest.raises(CameraSourceError, match="expected fr1, fr2, fr3 or four numbers"):
        open_camera_source(
            f"sequence:{shared_data / 'tum_fr1_xyz_first10'}",
            sequence=SequenceOptions(intrinsics="517,516"),
        )
