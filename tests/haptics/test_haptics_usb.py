"""Detecting a Force Dimension device on USB from sysfs (the permission diagnostic)."""

from __future__ import annotations

from pathlib import Path

from haptics.usb import force_dimension_usb_devices


def test_finds_vendor_1451_only(tmp_path: Path) -> None:
    for name, vendor in (("1-1", "1d6b\n"), ("1-4", "1451\n"), ("2-1", "046d\n")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "idVendor").write_text(vendor)
    (tmp_path / "usb1").mkdir()  # an entry without idVendor is skipped
    assert force_dimension_usb_devices(tmp_path) == [tmp_path / "1-4"]


def test_no_sysfs_means_no_device(tmp_path: Path) -> None:
    assert force_dimension_usb_devices(tmp_path / "absent") == []
