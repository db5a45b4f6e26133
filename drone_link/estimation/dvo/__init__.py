"""Dense RGB-D visual odometry after Kerl, Sturm, Cremers (ICRA 2013), numpy + OpenCV."""

from drone_link.estimation.dvo.odometry import (
    DenseRgbdOdometry,
    DvoInputError,
    DvoParams,
    OdometryResult,
    TrackingFailure,
)

__all__ = ["DenseRgbdOdometry", "DvoInputError", "DvoParams", "OdometryResult", "TrackingFailure"]
