"""The Qt-free half of the station window: the telemetry model its views observe, the one
hand-off into it, the pixel helpers of the camera view, and the operator actions (window,
gamepad buttons) with their implementation over a session."""
