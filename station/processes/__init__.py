"""The station's processes and their plumbing: the haptic process (IPC codec, real-time
scheduling, server, client), the recorder process and its supervisor, the session that starts
them, and the spawn/stop handshake they share."""
