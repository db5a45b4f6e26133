"""Readers for recorded RGB-D datasets (TUM RGB-D layout) and re-rendering of real frames."""
