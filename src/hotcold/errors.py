"""The package's exception tree.

HotColdError
├── ConfigError      a parameter or configuration value is out of its valid range
├── ReadingError     an input reading (RSSI, sensor packet) is malformed
└── Interrupted      the user stopped a job (Ctrl-C); the message says what was kept
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["ConfigError", "HotColdError", "Interrupted", "ReadingError", "with_given"]


class HotColdError(Exception):
    """Base class of every error raised by hotcold."""


class ConfigError(HotColdError, ValueError):
    """A configuration value is invalid; the message names the parameter and its valid range."""


class ReadingError(HotColdError, ValueError):
    """A reading handed to a controller or estimator is malformed."""


class Interrupted(HotColdError):
    """A job was stopped by the user; the message says what was kept and how to go on."""


def with_given(
    msg: str, err: Mapping[str, Any], *, containers: tuple[type, ...] = (dict, list)
) -> str:
    """``msg``, a validation error's message (a pydantic ``ValidationError.errors()`` entry
    ``err``), followed by the value given, ``(got VALUE)``: unless the error carries none,
    the value is one of ``containers`` (a whole section, too long to repeat), or ``msg``
    quotes it already (a message that quotes the value says it once)."""
    if "input" not in err:
        return msg
    given = err["input"]
    if isinstance(given, containers) or repr(given) in msg:
        return msg
    return f"{msg} (got {given!r})"
