"""Service discovery for the global network: DNS-SD (mDNS) on loopback, or a static peer list.

Two service types are announced and browsed:

* ``_hotcold-node._tcp.local.``: a sensor node's REST API (the regional network's data sink);
* ``_biospace._tcp.local.``: a Biospace, the platform that hosts Biobots.

Every announcement carries TXT properties ``id`` (the node or Biospace name), ``path`` (the
API's root path) and ``realm``: browsers only report services of their own realm, so that two
deployments (or two test runs) on one machine never see each other's services.

DNS-SD is bound to the loopback interface by default (``interfaces=["127.0.0.1"]``): nothing
is sent to an address outside 127.0.0.0/8 unless the caller names other interfaces. Where
multicast is unavailable, :class:`StaticPeers` gives the same ``Peer`` records from URLs.
"""

from __future__ import annotations

import ipaddress
import re
import socket
import threading
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from urllib.parse import urlsplit

from hotcold.errors import ConfigError

__all__ = [
    "BIOSPACE_SERVICE",
    "LOOPBACK",
    "NODE_SERVICE",
    "Announcement",
    "Browser",
    "Peer",
    "StaticPeers",
    "check_name",
    "parse_peer_url",
]

NODE_SERVICE = "_hotcold-node._tcp.local."
BIOSPACE_SERVICE = "_biospace._tcp.local."
LOOPBACK = ("127.0.0.1",)
DEFAULT_REALM = "hotcold"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,62}$")


def check_name(what: str, name: str) -> str:
    """Validate a node, Biospace or realm name: 1-63 letters, digits, '_', '.', '-'."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise ConfigError(
            f"{what}: {name!r} is not a valid name (1-63 characters: letters, digits, "
            "'_', '.', '-', starting with a letter or digit)"
        )
    return name


@dataclass(frozen=True)
class Peer:
    """A discovered service: its kind (the DNS-SD type), its name and its base URL."""

    kind: str  # NODE_SERVICE or BIOSPACE_SERVICE
    name: str
    url: str  # base URL, no trailing slash, e.g. http://127.0.0.1:8710


def parse_peer_url(url: str, *, what: str = "peer") -> str:
    """Validate an ``http://host:port`` URL and return it without a trailing slash."""
    parts = urlsplit(url.strip()) if isinstance(url, str) else None
    if parts is None or parts.scheme not in ("http", "https") or not parts.hostname:
        raise ConfigError(f"{what}: {url!r} is not an http(s)://host:port URL")
    try:
        parts.port  # noqa: B018 - raises ValueError on a bad port
    except ValueError as exc:
        raise ConfigError(f"{what}: {url!r} has an invalid port") from exc
    return url.strip().rstrip("/")


def _check_interfaces(interfaces: Sequence[str]) -> list[str]:
    out = []
    for address in interfaces:
        try:
            ipaddress.ip_address(address)
        except ValueError as exc:
            raise ConfigError(f"interfaces: {address!r} is not an IP address") from exc
        out.append(address)
    if not out:
        raise ConfigError("interfaces: at least one interface address is needed")
    return out


class LoopbackOnly:
    """A datagram protocol in front of zeroconf's: datagrams from a source outside
    127.0.0.0/8 are dropped (and counted) before zeroconf sees them. zeroconf's listening
    socket is bound to 0.0.0.0:5353 (it must be, to receive multicast), so without this a
    loopback-only deployment would still parse announcements sent from the network."""

    def __init__(self, protocol) -> None:
        self._protocol = protocol
        self.dropped = 0

    def datagram_received(self, data, addr) -> None:
        try:
            loopback = ipaddress.ip_address(addr[0]).is_loopback
        except (ValueError, TypeError, IndexError):
            loopback = False
        if loopback:
            self._protocol.datagram_received(data, addr)
        else:
            self.dropped += 1

    def __getattr__(self, name):
        return getattr(self._protocol, name)


def _zeroconf(interfaces: Sequence[str]):
    """A Zeroconf on ``interfaces``; on loopback only, its readers drop datagrams from
    other sources (``LoopbackOnly``)."""
    from zeroconf import IPVersion, Zeroconf

    addresses = _check_interfaces(interfaces)
    zc = Zeroconf(interfaces=addresses, ip_version=IPVersion.V4Only)
    if all(ipaddress.ip_address(a).is_loopback for a in addresses):
        filter_non_loopback(zc)
    return zc


def filter_non_loopback(zc) -> list[LoopbackOnly]:
    """Put ``LoopbackOnly`` in front of the protocol of each of ``zc``'s reading sockets;
    the filters installed (empty where zeroconf's internals differ: then only the HMAC
    check of every discovered peer stands, see ``trust``)."""
    filters = []
    for reader in getattr(getattr(zc, "engine", None), "readers", []):
        transport = getattr(reader, "transport", reader)
        try:
            protocol = transport.get_protocol()
            if not isinstance(protocol, LoopbackOnly):
                protocol = LoopbackOnly(protocol)
                transport.set_protocol(protocol)
            filters.append(protocol)
        except (AttributeError, NotImplementedError):
            continue
    return filters


class Announcement:
    """Announce one service over DNS-SD until :meth:`close` (a goodbye packet is sent).

    ``host`` is the address the service listens on and the one announced (127.0.0.1 by default).
    """

    def __init__(
        self,
        kind: str,
        name: str,
        port: int,
        *,
        host: str = "127.0.0.1",
        path: str = "/",
        realm: str = DEFAULT_REALM,
        interfaces: Sequence[str] = LOOPBACK,
        scheme: str = "http",
    ) -> None:
        from zeroconf import ServiceInfo

        if kind not in (NODE_SERVICE, BIOSPACE_SERVICE):
            raise ConfigError(f"kind: {kind!r} is not one of {NODE_SERVICE}, {BIOSPACE_SERVICE}")
        check_name("name", name)
        check_name("realm", realm)
        if scheme not in ("http", "https"):
            raise ConfigError(f"scheme: {scheme!r} is not http or https")
        if not 0 < int(port) < 65536:
            raise ConfigError(f"port: {port} is outside 1..65535")
        self.kind, self.name, self.port = kind, name, int(port)
        self._zc = _zeroconf(interfaces)
        self._info = ServiceInfo(
            kind,
            f"{name}.{realm}.{kind}",
            addresses=[socket.inet_aton(host)],
            port=self.port,
            properties={"id": name, "path": path, "realm": realm, "scheme": scheme},
            server=f"{name}-{realm}.local.",
        )
        self._zc.register_service(self._info, allow_name_change=False)
        self._closed = False

    def close(self) -> None:
        """Withdraw the announcement (goodbye) and release the sockets; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            self._zc.unregister_service(self._info)
        finally:
            self._zc.close()

    def __enter__(self) -> Announcement:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Browser:
    """Browse DNS-SD for services of the given kinds within one realm.

    ``on_added(peer)`` and ``on_removed(peer)`` are called from the zeroconf thread; a
    callback that raises is reported once on stderr and does not stop the browser.
    """

    def __init__(
        self,
        kinds: Iterable[str],
        on_added: Callable[[Peer], None],
        on_removed: Callable[[Peer], None],
        *,
        realm: str = DEFAULT_REALM,
        interfaces: Sequence[str] = LOOPBACK,
    ) -> None:
        from zeroconf import ServiceBrowser

        self.realm = check_name("realm", realm)
        self._on_added, self._on_removed = on_added, on_removed
        self._known: dict[str, Peer] = {}
        self._lock = threading.Lock()
        self.ignored = 0  # announcements of an address outside loopback, on loopback only
        self._zc = _zeroconf(interfaces)  # checks the interfaces
        self._loopback = all(ipaddress.ip_address(a).is_loopback for a in interfaces)
        self._browsers = [ServiceBrowser(self._zc, kind, handlers=[self._handle]) for kind in kinds]

    @property
    def dropped(self) -> int:
        """Datagrams from outside 127.0.0.0/8 dropped (on loopback only)."""
        return sum(f.dropped for f in filter_non_loopback(self._zc)) if self._loopback else 0

    def peers(self) -> list[Peer]:
        """The services known now."""
        with self._lock:
            return list(self._known.values())

    def _handle(self, zeroconf, service_type, name, state_change) -> None:
        from zeroconf import ServiceStateChange

        if state_change is ServiceStateChange.Removed:
            with self._lock:
                peer = self._known.pop(name, None)
            if peer is not None:
                self._call(self._on_removed, peer)
            return
        # Added or Updated: resolve in a thread of our own (never block zeroconf's loop)
        threading.Thread(
            target=self._resolve, args=(service_type, name), daemon=True, name="dnssd-resolve"
        ).start()

    def _resolve(self, service_type: str, name: str) -> None:
        try:
            info = self._zc.get_service_info(service_type, name, timeout=2000)
        except Exception:  # noqa: BLE001 - a closed browser or a vanished service
            return
        if info is None or not info.addresses:
            return
        props = {
            (k.decode() if isinstance(k, bytes) else k): (v.decode() if isinstance(v, bytes) else v)
            for k, v in (info.properties or {}).items()
        }
        if props.get("realm") != self.realm:
            return
        address = socket.inet_ntoa(info.addresses[0])
        if self._loopback and not ipaddress.ip_address(address).is_loopback:
            self.ignored += 1  # on loopback only, nothing outside it is contacted
            return
        path = (props.get("path") or "/").rstrip("/")
        scheme = "https" if props.get("scheme") == "https" else "http"  # TLS (iot.tls)
        url = f"{scheme}://{address}:{info.port}{path}"
        peer = Peer(service_type, props.get("id") or name, url)
        with self._lock:
            old = self._known.get(name)
            self._known[name] = peer
        if old != peer:
            if old is not None:
                self._call(self._on_removed, old)
            self._call(self._on_added, peer)

    @staticmethod
    def _call(callback, peer: Peer) -> None:
        try:
            callback(peer)
        except Exception as exc:  # noqa: BLE001 - a listener's bug must not stop discovery
            import sys

            print(f"hotcold: discovery listener failed on {peer}: {exc!r}", file=sys.stderr)

    def close(self) -> None:
        for b in self._browsers:
            b.cancel()
        self._zc.close()

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class StaticPeers:
    """The fallback where multicast is unavailable: peers named by URL."""

    def __init__(self, kind: str, urls: Iterable[str]) -> None:
        self.kind = kind
        self._peers = [
            Peer(kind, urlsplit(u).netloc, u)
            for u in (parse_peer_url(url, what="peer URL") for url in urls)
        ]

    def peers(self) -> list[Peer]:
        return list(self._peers)
