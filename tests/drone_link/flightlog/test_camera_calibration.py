"""Each recorded ``/drone/camera_info`` is also written as Foxglove's ``CameraCalibration`` on
``/camera/calibration``, in the optical frame of the images, and readers that do not know that
schema still read the log."""

from __future__ import annotations

import json

import numpy as np
from mcap.reader import make_reader

from drone_link.flightlog import FlightLogReader, FlightLogWriter
from drone_link.messages import CameraInfo, DepthImage, Estimate
from drone_link.vehicle.description import load_vehicle
from drone_link.vehicle.info import camera_info

# The required fields of foxglove.CameraCalibration and their JSON types (Foxglove's schema,
# schemas/jsonschema/CameraCalibration.json of foxglove/foxglove-sdk; docs/references.md
# [R-FOXGLOVE]); list fields with their lengths (None: any).
FOXGLOVE_FIELDS = {
    "timestamp": dict,
    "frame_id": str,
    "width": int,
    "height": int,
    "distortion_model": str,
    "D": list,
    "K": list,
    "R": list,
    "P": list,
}
FOXGLOVE_LENGTHS = {"K": 9, "R": 9, "P": 12}


def test_camera_info_is_also_a_foxglove_calibration_in_the_images_frame(tmp_path) -> None:
    vehicle = load_vehicle("quad250_d435")
    info = camera_info(2.25, vehicle.camera, vehicle.mount)
    depth = DepthImage(t=2.25, depth_mm=np.full((4, 6), 900, np.uint16))
    path = tmp_path / "f.mcap"
    with FlightLogWriter(path) as log:
        log.write(Estimate(t=2.0))
        log.write(info)
        log.write_depth(depth)
    with open(path, "rb") as f:
        records = {c.topic: (s, m) for s, c, m in make_reader(f).iter_messages()}
    schema, message = records["/camera/calibration"]
    assert (schema.name, schema.encoding) == ("foxglove.CameraCalibration", "jsonschema")
    assert json.loads(schema.data)["title"] == "foxglove.CameraCalibration"
    doc = json.loads(message.data)
    for key, kind in FOXGLOVE_FIELDS.items():
        assert isinstance(doc[key], kind), key
    for key, n in FOXGLOVE_LENGTHS.items():
        assert len(doc[key]) == n, key
    assert message.log_time == round(2.25e9)
    assert doc["timestamp"] == {"sec": 2, "nsec": 250_000_000}
    k = vehicle.camera
    assert doc["K"] == [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0]
    assert doc["P"][:3] == [k.fx, 0.0, k.cx] and doc["P"][3] == 0.0
    assert (doc["width"], doc["height"]) == (k.width, k.height)
    image_frame = json.loads(records["/camera/depth"][1].data)["frame_id"]
    assert doc["frame_id"] == image_frame == info.frame_id == "C"


def test_readers_skip_the_calibration_they_do_not_decode(tmp_path) -> None:
    vehicle = load_vehicle("mk_quadro")
    info = camera_info(1.0, vehicle.camera, vehicle.mount)
    path = tmp_path / "f.mcap"
    with FlightLogWriter(path) as log:
        log.write(info)
        log.write(Estimate(t=1.5))
    with FlightLogReader(path) as reader:
        entries = list(reader.iter_messages())
    by_topic = {e.topic: e for e in entries}
    assert set(by_topic) == {CameraInfo.TOPIC, "/camera/calibration", Estimate.TOPIC}
    assert by_topic[CameraInfo.TOPIC].message == info
    calibration = by_topic["/camera/calibration"]
    assert calibration.message is None and calibration.raw["t"] == 1.0
