"""The package's exception tree.

HotColdError
├── ConfigError      a parameter or configuration value is out of its valid range
├── ReadingError     an input reading (RSSI, sensor packet) is malformed
└── Interrupted      the user stopped a job (Ctrl-C); the message says what was kept
"""

from __future__ import annotations

__all__ = ["ConfigError", "HotColdError", "Interrupted", "ReadingError"]


class HotColdError(Exception):
    """Base class of every error raised by hotcold."""


class ConfigError(HotColdError, ValueError):
    """A configuration value is invalid; the message names the parameter and its valid range."""


class ReadingError(HotColdError, ValueError):
    """A reading handed to a controller or estimator is malformed."""


class Interrupted(HotColdError):
    """A job was stopped by the user; the message says what was kept and how to go on."""
