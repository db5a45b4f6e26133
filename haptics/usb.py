"""Is a Force Dimension device on the USB bus? Tells "no device" from "no permission" (Linux)."""

from __future__ import annotations

from pathlib import Path

FORCE_DIMENSION_VENDOR_ID = "1451"
"""USB vendor id of Force Dimension, as sysfs and udev spell it (hexadecimal, no prefix)."""

SYSFS_USB_DEVICES = Path("/sys/bus/usb/devices")


def force_dimension_usb_devices(sysfs_root: Path = SYSFS_USB_DEVICES) -> list[Path]:
    """The sysfs directories of USB devices with the Force Dimension vendor id (empty if none,
    or when sysfs is absent: not Linux)."""
    if not sysfs_root.is_dir():
        return []
    found = []
    for entry in sorted(sysfs_root.iterdir()):
        vendor = entry / "idVendor"
        try:
            if vendor.read_text().strip().lower() == FORCE_DIMENSION_VENDOR_ID:
                found.append(entry)
        except OSError:
            continue
    return found
