"""Operator side of hapteleop: teleoperation mapping (eq. 6–10), force cue, session and CLI."""
