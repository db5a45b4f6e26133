"""Evaluation of the drone side, never flown: trajectory errors, benchmark input, the OpenCV
baseline odometry, flight scores and checks of the simulator and controllers. It imports the
onboard packages and the simulator; none of them imports it (pyproject.toml contracts)."""
