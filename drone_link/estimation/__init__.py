"""Onboard estimation (paper §3.2): complementary roll/pitch filter, gyro low-pass, 1€ filters
and the velocity from visual odometry (eq. 1–5); the dense RGB-D odometry lives in ``dvo``."""
