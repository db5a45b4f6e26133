"""The drone ↔ station link over ZeroMQ (docs/protocol.md).

Pure parts (no pyzmq): :mod:`.protocol` (codec), :mod:`.control` (link-only messages),
:mod:`.guard` (command acceptance), :mod:`.watchdog` (hold/land timers), :mod:`.endpoints`.
Shells that open sockets: :mod:`.security` (CURVE keys), :mod:`.server` (drone side).
The station side is :mod:`station.link_client`.
"""
