"""Errors of the IoT layer (part of the package's one exception tree)."""

from __future__ import annotations

from hotcold.errors import ConfigError, ReadingError

__all__ = ["KeyFileError", "PacketError"]

#: the reasons a sensor node rejects a datagram, the keys of ``/health``'s ``rejected``
REJECT_REASONS = (
    "malformed",
    "oversized",
    "unauthenticated",
    "replayed",
    "out_of_order",
    "seq_ahead",
)


class PacketError(ReadingError):
    """A datagram is not an acceptable sensor packet; ``reason`` is one of ``REJECT_REASONS``."""

    def __init__(self, reason: str, message: str) -> None:
        if reason not in REJECT_REASONS:
            raise ValueError(f"unknown reject reason {reason!r}")
        super().__init__(message)
        self.reason = reason


class KeyFileError(ConfigError):
    """A key file is missing, unreadable, readable by others, or malformed."""
