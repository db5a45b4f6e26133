"""Teleoperation logic of the operator side, pure and Qt-free: the command mapping M (eq. 6–10),
the force cue (§3.3), the haptic servo loop and the checked control messages of its process."""
