"""Training scenarios, their scores and the trainees' history (Qt-free; docs/training.md)."""
