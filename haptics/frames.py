"""The device frame D and its relation to the Force Dimension SDK frame.

Frames
------
SDK  the frame of ``dhdGetPosition`` / ``dhdSetForce``: +x toward the operator, +y to the
     operator's right, +z up, origin at the centre of the workspace (as used by CHAI3D; to be
     confirmed on hardware, see docs/haptics.md and docs/references.md [R-FD-FRAME]).
D    the paper's device frame: x away from the operator, y to the operator's left, z up,
     origin at the handle's rest position ``p_rest_SDK`` (by default the SDK origin).

Hence ``R_SDK_D = Rz(π)`` (``x_D = R_SDK_D @ x_SDK``, house naming of :mod:`drone_link.frames`),
and

    p_D = R_SDK_D (p_SDK − p_rest_SDK),   v_D = R_SDK_D v_SDK,   f_SDK = R_D_SDK f_D.

``R_SDK_D`` is its own inverse (a half-turn), so ``R_D_SDK = R_SDK_D.T = R_SDK_D``. Scalar
versions keep the 1 kHz loop free of array allocations.
"""

from __future__ import annotations

import numpy as np

R_SDK_D = np.diag([-1.0, -1.0, 1.0])
"""Rz(π) = diag(−1, −1, 1): SDK coordinates to D coordinates."""

R_D_SDK = R_SDK_D.T.copy()
"""D coordinates to SDK coordinates (equal to ``R_SDK_D``)."""

Vec3 = tuple[float, float, float]


def position_sdk_to_D(x: float, y: float, z: float, p_rest_SDK: Vec3 = (0.0, 0.0, 0.0)) -> Vec3:
    """Handle position [m] from SDK coordinates to D: ``R_SDK_D (p_SDK − p_rest_SDK)``."""
    return (p_rest_SDK[0] - x, p_rest_SDK[1] - y, z - p_rest_SDK[2])


def vector_sdk_to_D(x: float, y: float, z: float) -> Vec3:
    """A free vector (velocity [m/s], force [N]) from SDK coordinates to D: ``R_SDK_D v``."""
    return (-x, -y, z)


vector_D_to_sdk = vector_sdk_to_D
"""A free vector (force [N]) from D to the SDK frame: ``R_D_SDK f_D`` (Rz(π) is an involution)."""
