"""Trusted discovery (issue 18, item 1), attacked on loopback: fake nodes announced by DNS-SD
in the deployment's realm (which is no secret) are challenged, refused and counted, and never
receive a bearer token; the genuine node, which proves it holds the deployment key, is used.
"""

from __future__ import annotations

import json
import secrets
import socket
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlsplit

import httpx
import pytest

pytest.importorskip("zeroconf")

from hotcold.iot.biospace import BiospaceConfig, serve  # noqa: E402
from hotcold.iot.discovery import LOOPBACK, NODE_SERVICE, LoopbackOnly, _zeroconf  # noqa: E402
from hotcold.iot.node import NodeConfig, start_node  # noqa: E402
from iot_helpers import KEYS, auth, wait_until  # noqa: E402


class FakeNode:
    """An HTTP server on loopback posing as node ``claims``; it records every request's path
    and headers. ``mode``: ``liar`` (a random proof), ``relay`` (passes the challenge on to
    the genuine node and returns its answer), ``nokey`` (404 on /v1/prove)."""

    def __init__(self, mode: str, claims: str, genuine_url: str) -> None:
        self.requests: list[tuple[str, dict]] = []
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 - http.server's name
                fake.requests.append((self.path, dict(self.headers)))
                url = urlsplit(self.path)
                if url.path == "/v1/prove" and mode != "nokey":
                    challenge = parse_qs(url.query).get("challenge", [""])[0]
                    if mode == "relay":
                        body = httpx.get(genuine_url + "/v1/prove", timeout=5,
                                         params={"challenge": challenge}).json()  # fmt: skip
                    else:
                        body = {"kind": "node", "id": claims, "proof": secrets.token_hex(32)}
                    self._send(200, body)
                elif url.path == "/health":
                    self._send(200, {"status": "ok", "node_id": claims, "platforms": 1,
                                     "stored": 1, "rejected": {}})  # fmt: skip
                elif url.path == "/v1/things":
                    self._send(200, [{"id": "P1", "name": "P1", "last_seen": 1.0,
                                      "datastreams": []}])  # fmt: skip
                else:
                    self._send(404, {"detail": "no"})

            def _send(self, status: int, body) -> None:
                data = json.dumps(body).encode()
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def log_message(self, *args) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.port = self.server.server_address[1]
        self._thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self._thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


def announce(zc, instance: str, claims: str, port: int, realm: str):
    """Announce a service as anybody on the machine can: the realm read off the TXT
    records, any instance name, any claimed id."""
    from zeroconf import ServiceInfo

    info = ServiceInfo(
        NODE_SERVICE,
        f"{instance}.{realm}.{NODE_SERVICE}",
        addresses=[socket.inet_aton("127.0.0.1")],
        port=port,
        properties={"id": claims, "path": "/", "realm": realm},
        server=f"{instance}-{realm}.local.",
    )
    zc.register_service(info, allow_name_change=False)
    return info


def test_fake_nodes_announced_in_the_realm_are_refused_and_never_get_a_token(tmp_path) -> None:
    realm = "t" + secrets.token_hex(6)
    key = secrets.token_bytes(32)
    node = start_node(NodeConfig(db=tmp_path / "n.db", keys=KEYS, node_id="node1",
                                 announce=True, realm=realm, deployment_key=key))  # fmt: skip
    config = BiospaceConfig(name="space", tokens=tmp_path / "n.db", token=node.admin_token,
                            discovery=True, announce=False, realm=realm, deployment_key=key,
                            health_s=0.2)  # fmt: skip
    space, server = serve(config)
    fakes = [
        FakeNode("liar", "evil-liar", node.url),
        FakeNode("relay", "node1", node.url),  # impersonates node1, with node1's own proofs
        FakeNode("nokey", "evil-nokey", node.url),
    ]
    zc = _zeroconf(LOOPBACK)
    infos = []
    try:
        for i, fake in enumerate(fakes):
            claims = "node1" if i == 1 else f"evil-{i}"
            infos.append(announce(zc, f"evil-{i}", claims, fake.port, realm))
        c = httpx.Client(base_url=server.url, headers=auth(node.admin_token), timeout=10)

        def discovery() -> dict:
            return c.get("/health").json()["discovery"]

        wait_until(lambda: discovery()["refused"] >= 3, 30, "the three fakes refused")
        wait_until(lambda: [s["id"] for s in c.get("/v1/services").json()] == ["node1@space"],
                   30, "the genuine node's service")  # fmt: skip
        assert discovery()["verified"] >= 1
        for fake in fakes:
            assert fake.requests, "the fake was challenged"
            for path, headers in fake.requests:
                assert "authorization" not in {h.lower() for h in headers}, (path, headers)
                assert path.startswith("/v1/prove?challenge="), path
        services = c.get("/v1/services").json()
        assert [s["node_id"] for s in services] == ["node1"]
        assert all(t["last_seen"] != 1.0 for t in services[0]["things"])  # none of the fakes'
    finally:
        for info in infos:
            zc.unregister_service(info)
        zc.close()
        for fake in fakes:
            fake.close()
        server.stop()
        node.stop()


def test_a_biospace_without_a_deployment_key_uses_no_discovered_node(tmp_path) -> None:
    realm = "t" + secrets.token_hex(6)
    node = start_node(NodeConfig(db=tmp_path / "n.db", keys=KEYS, node_id="node1",
                                 announce=True, realm=realm))  # fmt: skip
    config = BiospaceConfig(name="space", tokens=tmp_path / "n.db", token=node.admin_token,
                            discovery=True, announce=False, realm=realm)  # fmt: skip
    space, server = serve(config)
    try:
        c = httpx.Client(base_url=server.url, headers=auth(node.admin_token), timeout=10)
        wait_until(lambda: c.get("/health").json()["discovery"]["refused"] >= 1, 30,
                   "the unverifiable node refused")  # fmt: skip
        assert c.get("/v1/services").json() == []
    finally:
        server.stop()
        node.stop()


def test_the_mdns_readers_drop_datagrams_from_outside_loopback() -> None:
    got = []

    class Inner:
        def datagram_received(self, data, addr) -> None:
            got.append(addr)

    f = LoopbackOnly(Inner())
    f.datagram_received(b"x", ("127.0.0.1", 5353))
    f.datagram_received(b"x", ("127.9.9.9", 5353))
    f.datagram_received(b"x", ("192.168.1.20", 5353))
    f.datagram_received(b"x", ("10.0.0.1", 5353))
    assert got == [("127.0.0.1", 5353), ("127.9.9.9", 5353)] and f.dropped == 2
    zc = _zeroconf(LOOPBACK)
    try:
        protocols = [r.transport.get_protocol() for r in zc.engine.readers]
        assert protocols and all(isinstance(p, LoopbackOnly) for p in protocols)
    finally:
        zc.close()


def test_a_prove_answer_is_bound_to_the_address_and_the_challenge(tmp_path) -> None:
    from hotcold.iot.trust import proof

    key = secrets.token_bytes(32)
    with start_node(NodeConfig(db=tmp_path / "n.db", keys=KEYS, node_id="n1",
                               deployment_key=key)) as n:  # fmt: skip
        challenge = secrets.token_bytes(32)
        r = httpx.get(n.url + "/v1/prove", params={"challenge": challenge.hex()}, timeout=5)
        body = r.json()
        host, port = n.http_address
        assert body["proof"] == proof(key, "node", "n1", f"{host}:{port}", challenge)
        assert body["proof"] != proof(key, "node", "n1", f"{host}:{port + 1}", challenge)
        for bad in ("", "zz", "A" * 64, "0" * 63):
            r = httpx.get(n.url + "/v1/prove", params={"challenge": bad}, timeout=5)
            assert r.status_code == 404
