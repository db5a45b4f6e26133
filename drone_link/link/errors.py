"""Errors of the drone ↔ station link."""

from __future__ import annotations

from enum import StrEnum

from drone_link.errors import DroneLinkError


class LinkError(DroneLinkError):
    """Root of the link's errors (bad endpoints, keys, security policy)."""


class EndpointError(LinkError, ValueError):
    """An endpoint (host or port) cannot be used."""


class LinkSecurityError(LinkError):
    """Keys are missing or unreadable, or the security policy forbids the requested binding."""


class DropReason(StrEnum):
    """Why a received multipart message was dropped (each reason has its own counter)."""

    MALFORMED = "malformed"
    """Wrong number of frames, undecodable payload, missing or ill-typed header or fields."""
    OVERSIZED = "oversized"
    """A frame or the whole message exceeds its size limit."""
    UNKNOWN_TOPIC = "unknown_topic"
    """The topic is not one this receiver accepts."""
    VERSION = "version"
    """The payload's ``proto`` is not :data:`drone_link.link.protocol.PROTOCOL_VERSION`."""


class ProtocolError(LinkError):
    """A received message cannot be decoded; ``reason`` says which counter it goes to."""

    def __init__(self, reason: DropReason, detail: str) -> None:
        super().__init__(f"{reason.value}: {detail}")
        self.reason = reason
        self.detail = detail
