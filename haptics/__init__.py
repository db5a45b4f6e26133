"""Haptic devices: the omega.6 through the Force Dimension SDK, and a mock device."""
