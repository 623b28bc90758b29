"""Adapters behind the runtime's protocols: simulated (``sim``), replayed (``replay``), and
hardware (``xbee``: IEEE 802.15.4 through digi-xbee, ``ble``: Bluetooth LE advertisements
through bleak, ``ev3``: a LEGO EV3 drive and ultrasonic sensors through python-ev3dev2).

The hardware libraries are optional extras (``hotcold[xbee]``, ``hotcold[ble]``,
``hotcold[ev3]``), imported only when their adapter is made; a missing library or device is
a ``HotColdError`` that says what to install or check.
"""

from __future__ import annotations

import importlib

from hotcold.errors import HotColdError

__all__ = ["require"]


def require(module: str, extra: str, what: str):
    """Import ``module`` of an optional extra, or raise a ``HotColdError`` saying how to
    install it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise HotColdError(
            f"{what} needs the optional extra '{extra}' ({exc.name or module} is not "
            f"installed): pip install 'hotcold[{extra}]'"
        ) from None
