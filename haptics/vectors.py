"""The plain 3-vector of the haptics side, kept free of numpy and numba so that modules read
while the command line is parsed (``haptics.gamepad``) import nothing heavy."""

from __future__ import annotations

Vec3 = tuple[float, float, float]
"""A vector in the device frame D (position [m] or force [N], named at each use)."""
