"""Deterministic synthetic data for tests, screenshots and benchmarks: a drone stream and
flight logs with every topic at its rate."""
