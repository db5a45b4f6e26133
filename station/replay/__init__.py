"""Replay of a flight log into the station's telemetry model: chunks, playback clock, CSV
export (``hapteleop replay``)."""
