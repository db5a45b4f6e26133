"""Simulator of the paper's platform: vehicle dynamics, IMU and barometer (engineer C), arena and
RGB-D camera (engineer D). Every model is a pure step function of explicit state and inputs."""
