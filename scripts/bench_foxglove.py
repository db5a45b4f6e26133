"""CPU of the ``--foxglove`` live-view process (docs/gui.md, *Live view in Foxglove*): a training
session (simulated drone, haptic process with the mock device) with the live view, the
process's CPU over ``--seconds`` without a client, then, in the same run, with a client (the
``websockets`` package) subscribed to every topic; prints both in % of one core, and the
messages and bytes per second the client received.

    .venv/bin/python scripts/bench_foxglove.py [--seconds 20]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import threading
import time


def _cpu_s(pid: int) -> float:
    """User + system CPU time [s] of process ``pid`` so far."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _share(pid: int, seconds: float) -> float:
    c0, w0 = _cpu_s(pid), time.monotonic()
    time.sleep(seconds)
    return (_cpu_s(pid) - c0) / (time.monotonic() - w0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="each phase [s]")
    args = parser.parse_args()
    import websockets.sync.client as ws_client

    from station.processes.foxglove_server import FoxgloveConfig, log_channels
    from station.processes.session import SessionConfig, StationSession

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    config = SessionConfig(
        training=True,
        drone_args=("--velocity-source", "oracle"),
        foxglove=FoxgloveConfig(port=port),
    )
    n_topics = len(log_channels(config.log_options.images))
    with StationSession(config) as session:
        pid = session.pids["foxglove"]
        idle = _share(pid, args.seconds)
        url = f"ws://127.0.0.1:{port}"
        with ws_client.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
            channels: dict[str, int] = {}
            while len(channels) < n_topics:
                message = json.loads(ws.recv(timeout=10.0))
                if message["op"] == "advertise":
                    channels.update({c["topic"]: c["id"] for c in message["channels"]})
            subscriptions = [{"id": i, "channelId": c} for i, c in enumerate(channels.values())]
            ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
            received = [0, 0]
            stop = threading.Event()

            def read() -> None:
                while not stop.is_set():
                    try:
                        frame = ws.recv(timeout=0.5)
                    except TimeoutError:
                        continue
                    if isinstance(frame, bytes):
                        received[0] += 1
                        received[1] += len(frame)

            reader = threading.Thread(target=read)
            reader.start()
            time.sleep(2.0)
            before = list(received)
            busy = _share(pid, args.seconds)
            after = list(received)
            stop.set()
            reader.join()
    rate = (after[0] - before[0]) / args.seconds
    mb_s = (after[1] - before[1]) / args.seconds / 1e6
    print(
        f"live-view process CPU: {100 * idle:.1f} % of one core without a client, "
        f"{100 * busy:.1f} % with one subscribed to all {n_topics} topics ({rate:.0f} "
        f"messages/s, {mb_s:.2f} MB/s); load average {os.getloadavg()[0]:.1f}"
    )


if __name__ == "__main__":
    main()
