"""The package's exception tree.

HotColdError
├── ConfigError      a parameter or configuration value is out of its valid range
└── ReadingError     an input reading (RSSI, sensor packet) is malformed
"""

from __future__ import annotations

__all__ = ["ConfigError", "HotColdError", "ReadingError"]


class HotColdError(Exception):
    """Base class of every error raised by hotcold."""


class ConfigError(HotColdError, ValueError):
    """A configuration value is invalid; the message names the parameter and its valid range."""


class ReadingError(HotColdError, ValueError):
    """A reading handed to a controller or estimator is malformed."""
