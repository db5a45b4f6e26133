"""Deterministic synthetic flight logs, every topic at its rate, for replay tests and
benchmarks."""
