"""Onboard control of the drone side: the MK-like attitude controller, the velocity tracker of
paper §3.1, the flight-mode machine and obstacle avoidance."""
