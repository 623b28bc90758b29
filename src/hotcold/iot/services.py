"""The Biospace's service registry: register, unregister, update, and change listeners.

A service is a Biobot's description (a plain dict with at least ``"id"``). The registry refuses
a second service with an id it already holds, and tells each listener about every change as
``listener(change, service)`` with ``change`` one of ``"added"``, ``"updated"``, ``"removed"``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from hotcold.errors import HotColdError

__all__ = ["DuplicateService", "ServiceRegistry", "UnknownService"]

Listener = Callable[[str, dict], None]


class DuplicateService(HotColdError):
    """A service with this id is registered already."""


class UnknownService(HotColdError, KeyError):
    """No service with this id is registered."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else "unknown service"


class ServiceRegistry:
    """Services by id; thread-safe; listeners are called outside the lock, in order."""

    def __init__(self) -> None:
        self._services: dict[str, dict] = {}
        self._listeners: list[Listener] = []
        self._lock = threading.Lock()

    def register(self, service: dict) -> None:
        sid = service["id"]
        with self._lock:
            if sid in self._services:
                raise DuplicateService(f"service {sid!r} is registered already")
            self._services[sid] = dict(service)
        self._notify("added", service)

    def update(self, service: dict) -> None:
        sid = service["id"]
        with self._lock:
            if sid not in self._services:
                raise UnknownService(f"service {sid!r} is not registered")
            if self._services[sid] == service:
                return
            self._services[sid] = dict(service)
        self._notify("updated", service)

    def unregister(self, sid: str) -> dict:
        with self._lock:
            try:
                service = self._services.pop(sid)
            except KeyError:
                raise UnknownService(f"service {sid!r} is not registered") from None
        self._notify("removed", service)
        return service

    def get(self, sid: str) -> dict:
        with self._lock:
            try:
                return dict(self._services[sid])
            except KeyError:
                raise UnknownService(f"service {sid!r} is not registered") from None

    def __contains__(self, sid: object) -> bool:
        with self._lock:
            return sid in self._services

    def services(self) -> list[dict]:
        with self._lock:
            return [dict(s) for s in self._services.values()]

    def add_listener(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def remove_listener(self, listener: Listener) -> None:
        self._listeners.remove(listener)

    def _notify(self, change: str, service: dict) -> None:
        for listener in list(self._listeners):
            listener(change, dict(service))
