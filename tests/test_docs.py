"""Provenance stays in the repository: docstrings and comments cite docs/references.md by
anchor, never a document outside the repository (an issue text, a notes file, an absolute
path), and every anchor they cite is defined there."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REFERENCES = ROOT / "docs" / "references.md"
SOURCE_DIRS = ("station", "haptics", "drone_link", "ui", "scripts")

OUTSIDE_CITATIONS = {
    "facts.md": re.compile(r"facts\.md"),
    "/work/": re.compile(r"/work/"),
    "issue N §": re.compile(r"\bissues?\s*\d*\s*§", re.IGNORECASE),
}
ANCHOR = re.compile(r"\[(R-[A-Z0-9]+(?:-[A-Z0-9]+)*)\]")
DEFINITION = re.compile(r"^#{2,4} \[(R-[A-Z0-9]+(?:-[A-Z0-9]+)*)\]", re.MULTILINE)


def _python_files(dirs: tuple[str, ...]) -> list[Path]:
    return sorted(p for d in dirs for p in (ROOT / d).rglob("*.py"))


def _defined_anchors() -> list[str]:
    return DEFINITION.findall(REFERENCES.read_text(encoding="utf-8"))


def test_sources_cite_nothing_outside_the_repository() -> None:
    files = _python_files(SOURCE_DIRS)
    assert len(files) > 100
    found = [
        f"{path.relative_to(ROOT)}:{n}: {what}"
        for path in files
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        for what, pattern in OUTSIDE_CITATIONS.items()
        if pattern.search(line)
    ]
    assert not found, "cite docs/references.md [R-…] instead:\n" + "\n".join(found)


def test_each_anchor_is_defined_once() -> None:
    defined = _defined_anchors()
    assert len(defined) > 30
    assert len(defined) == len(set(defined)), sorted(a for a in defined if defined.count(a) > 1)


def test_every_anchor_cited_is_defined() -> None:
    defined = set(_defined_anchors())
    cited: dict[str, list[str]] = {}
    for path in _python_files((*SOURCE_DIRS, "tests")):
        for anchor in ANCHOR.findall(path.read_text(encoding="utf-8")):
            cited.setdefault(anchor, []).append(str(path.relative_to(ROOT)))
    for anchor in ANCHOR.findall(REFERENCES.read_text(encoding="utf-8")):
        cited.setdefault(anchor, []).append("docs/references.md")
    assert {"R-ONE-EURO-LAB", "R-TRACKER-LAB", "R-HAPTIC-CUE-LAB"} <= cited.keys()
    missing = {a: sorted(set(where)) for a, where in cited.items() if a not in defined}
    assert not missing, f"anchors cited but not defined in docs/references.md: {missing}"


def test_the_protocol_page_states_the_numbers_the_code_uses() -> None:
    """docs/protocol.md is what a third party writes a client from: each number it states that
    the code defines is checked against the code."""
    from drone_link.link.endpoints import DEFAULT_PORT
    from drone_link.link.protocol import STATION_TO_DRONE
    from drone_link.link.server import ServerConfig
    from drone_link.link.watchdog import WatchdogConfig
    from station.link_client import ClientConfig

    text = (ROOT / "docs" / "protocol.md").read_text()
    server, watchdog, client = ServerConfig(), WatchdogConfig(), ClientConfig()
    stated = [
        f"`PORT` (default {DEFAULT_PORT})",
        f"payload ≤ {STATION_TO_DRONE.max_payload_bytes} bytes",
        f"no valid command for **{watchdog.command_timeout_s * 1e3:g} ms**",
        f"no valid message at all for **{watchdog.link_timeout_s:g} s**",
        f"`ServerConfig.command_validity_s` ({server.command_validity_s:g} s)",
        f"| `/drone/heartbeat` | → station | {server.heartbeat_hz:g} Hz |",
        f"| `/station/heartbeat` | → drone | {client.heartbeat_hz:g} Hz |",
        f"| `/station/command` | → drone | {client.command_rate_hz:g} Hz |",
    ]
    missing = [phrase for phrase in stated if phrase not in text]
    assert not missing, f"docs/protocol.md does not state what the code does: {missing}"
