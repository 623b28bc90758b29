"""HTTPS for node, relay and Biospace (issue 18, item 5), over real sockets on 127.0.0.1: the
deployment's certificates come from ``hotcold keys tls``; every client verifies against the
deployment's CA, so a server with a certificate from another CA (``trustme``) is refused,
and a client that does not know the CA is refused by a genuine server."""

from __future__ import annotations

import ssl
import stat
import subprocess
import sys
import threading
from pathlib import Path

import httpx
import pytest

pytest.importorskip("cryptography")
trustme = pytest.importorskip("trustme")

from hotcold.iot.biospace import BiospaceConfig, serve  # noqa: E402
from hotcold.iot.client import BiospaceClient  # noqa: E402
from hotcold.iot.node import NodeConfig, start_node  # noqa: E402
from hotcold.iot.relay import RelayConfig  # noqa: E402
from hotcold.iot.rssi_source import NodeRssiSource  # noqa: E402
from hotcold.iot.serving import ServerThread  # noqa: E402
from hotcold.iot.tls import client_verify  # noqa: E402
from iot_helpers import KEYS, Sender, auth, wait_until  # noqa: E402

CLI = [sys.executable, "-m", "hotcold"]


@pytest.fixture(scope="module")
def pki(tmp_path_factory) -> Path:
    """A deployment made by the command itself: ca.crt, node.*, relay.*, biospace.*."""
    out = tmp_path_factory.mktemp("pki") / "tls"
    res = subprocess.run(
        [*CLI, "keys", "tls", "--out", str(out), "--name", "node", "--name", "upstream",
         "--name", "biospace=10.0.0.2,bio.lan"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    return out


def tls_node(tmp_path: Path, pki: Path, name: str, **kw):
    return start_node(NodeConfig(db=tmp_path / f"{name}.db", keys=KEYS, node_id=name,
                                 tls_cert=pki / f"{name}.crt", tls_key=pki / f"{name}.key",
                                 heartbeat_s=1.0, **kw))  # fmt: skip


def test_keys_tls_makes_a_ca_and_certificates_that_verify(pki: Path) -> None:
    for name in ("ca", "node", "upstream", "biospace"):
        assert stat.S_IMODE((pki / f"{name}.key").stat().st_mode) == 0o600
    ctx = ssl.create_default_context(cafile=str(pki / "ca.crt"))
    assert ctx.get_ca_certs()[0]["subject"][0][0][1] == "hotcold deployment CA"
    from cryptography import x509

    cert = x509.load_pem_x509_certificate((pki / "biospace.crt").read_bytes())
    san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    names = {str(v) for v in san.get_values_for_type(x509.DNSName)}
    ips = {str(v) for v in san.get_values_for_type(x509.IPAddress)}
    assert names == {"biospace", "localhost", "bio.lan"} and ips == {"127.0.0.1", "10.0.0.2"}
    # a second run over the same folder overwrites nothing: exit 2, one line
    before = (pki / "ca.key").read_bytes()
    res = subprocess.run([*CLI, "keys", "tls", "--out", str(pki), "--name", "other"],
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert res.returncode == 2 and "ca.crt exists" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert (pki / "ca.key").read_bytes() == before and not (pki / "other.crt").exists()


def test_a_node_serves_https_that_only_the_deployments_ca_verifies(tmp_path, pki) -> None:
    with tls_node(tmp_path, pki, "node") as node:
        assert node.url.startswith("https://127.0.0.1:")
        verify = client_verify(pki / "ca.crt")
        r = httpx.get(node.url + "/health", headers=auth(node.admin_token), verify=verify,
                      timeout=10)  # fmt: skip
        assert r.status_code == 200 and r.json()["node_id"] == "node"
        with pytest.raises(httpx.ConnectError, match="CERTIFICATE_VERIFY_FAILED"):
            httpx.get(node.url + "/health", timeout=10)  # the system CAs do not know it
        other = trustme.CA()
        ctx = ssl.create_default_context()
        other.configure_trust(ctx)
        with pytest.raises(httpx.ConnectError, match="CERTIFICATE_VERIFY_FAILED"):
            httpx.get(node.url + "/health", verify=ctx, timeout=10)
        plain = "http://" + node.url.removeprefix("https://")
        with pytest.raises(httpx.HTTPError):  # no plain HTTP on the TLS port
            httpx.get(plain + "/health", headers=auth(node.admin_token), timeout=10)


@pytest.fixture
def impostor():
    """An HTTPS server on 127.0.0.1 with a valid certificate for 127.0.0.1 from another CA
    (trustme's): it records the Authorization headers it is sent."""
    from fastapi import FastAPI, Request

    ca = trustme.CA()
    leaf = ca.issue_cert("127.0.0.1", "localhost")
    seen: list[str] = []
    got = threading.Event()
    app = FastAPI()

    @app.api_route("/{rest:path}", methods=["GET", "POST"])
    async def anything(rest: str, request: Request):
        seen.append(request.headers.get("authorization", ""))
        got.set()
        return {"status": "ok"}

    with (
        leaf.cert_chain_pems[0].tempfile() as crt,
        leaf.private_key_pem.tempfile() as key,
        ServerThread(app, tls={"ssl_certfile": crt, "ssl_keyfile": key}) as server,
    ):
        yield server, seen


def test_a_relay_over_https_delivers_and_refuses_a_server_of_another_ca(
    tmp_path, pki, impostor
) -> None:
    upstream = tls_node(tmp_path, pki, "upstream")
    fake, seen = impostor
    verify = client_verify(pki / "ca.crt")
    try:
        token = upstream.node.tokens.create("edge", ["ingest"], things=["P1"])
        edge = start_node(NodeConfig(
            db=tmp_path / "edge.db", keys=KEYS, node_id="edge",
            relays=[RelayConfig(upstream.url, token, verify=verify),
                    RelayConfig(fake.url, "hct_secret_of_edge", verify=verify,
                                max_backoff_s=0.2)],
        ))  # fmt: skip
        with edge:
            Sender("P1", KEYS["P1"], edge.udp_address).send(20)
            wait_until(lambda: upstream.node.store.count() == 20, 20, "20 relayed over HTTPS")
            wait_until(lambda: edge.node.relays[1].failures >= 2, 20, "refusals of the impostor")
            assert edge.node.relays[1].sent == 0
        assert seen == []  # the TLS handshake failed: the impostor never saw the token
    finally:
        upstream.stop()


def test_biospace_client_and_robot_over_https(tmp_path, pki, impostor) -> None:
    node = tls_node(tmp_path, pki, "node")
    fake, seen = impostor
    try:
        config = BiospaceConfig(
            name="space", tokens=tmp_path / "node.db", token=node.admin_token,
            nodes=(node.url, fake.url), discovery=False, announce=False,
            tls_cert=pki / "biospace.crt", tls_key=pki / "biospace.key", tls_ca=pki / "ca.crt",
        )  # fmt: skip
        space, server = serve(config)
        try:
            assert server.url.startswith("https://")
            Sender("P1", KEYS["P1"], node.udp_address).send(5)
            verify = client_verify(pki / "ca.crt")
            with BiospaceClient(server.url, node.admin_token, verify=verify) as client:
                wait_until(lambda: any(s["id"] == "node@space" and not s["stale"]
                                       and s["things"] for s in client.services()),
                           20, "the node's service, live over HTTPS")  # fmt: skip
                latest = client.latest("node@space", "P1")
                assert latest["thing"] == "P1"
            with (
                pytest.raises(Exception, match="CERTIFICATE_VERIFY_FAILED|certificate"),
                BiospaceClient(server.url, node.admin_token) as client,  # the system CAs
            ):
                client.services()
            # the robot's RSSI source follows the node's stream over HTTPS
            source = NodeRssiSource(node.url, node.admin_token, thing="P1", verify=verify)
            try:
                assert source.connected.wait(20)
                Sender("P1", KEYS["P1"], node.udp_address, seq=5000).send(3)
                wait_until(lambda: source.poll(0.0), 20, "readings over HTTPS")
            finally:
                source.close()
            assert seen == []  # the Biospace never sent its token to the impostor
        finally:
            server.stop()
    finally:
        node.stop()


@pytest.mark.parametrize(
    ("extra", "names"),
    [
        (["--tls-cert", "{pki}/node.crt"], "--tls-cert and --tls-key go together"),
        (["--tls-cert", "{pki}/node.crt", "--tls-key", "{pki}/ca.crt"], "--tls-cert/--tls-key"),
        (["--tls-cert", "{pki}/nope.crt", "--tls-key", "{pki}/node.key"], "--tls-cert"),
        (["--tls-cert", "{pki}/ca.key", "--tls-key", "{pki}/node.key"], "--tls-cert/--tls-key"),
    ],
)
@pytest.mark.parametrize("command", ["node", "biospace"])
def test_bad_tls_files_are_refused_before_anything_is_written(
    command, extra, names, pki, tmp_path
) -> None:
    args = [a.replace("{pki}", str(pki)) for a in extra]
    if command == "node":
        (tmp_path / "keys.json").write_text("{}")
        argv = [command, "--keys", "keys.json", "--http", "127.0.0.1:0",
                "--listen-udp", "127.0.0.1:0", "--no-announce", *args]  # fmt: skip
    else:
        argv = [command, "--http", "127.0.0.1:0", "--no-discovery", *args]
    env_token = {"HOTCOLD_TOKEN": "hct_x"}
    import os

    res = subprocess.run([*CLI, *argv], cwd=tmp_path, capture_output=True, text=True,
                         timeout=60, env={**os.environ, **env_token})  # fmt: skip
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.returncode == 2, res.stderr
    assert len(lines) == 1 and names in lines[0], res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == (["keys.json"] if command == "node"
                                                           else [])  # fmt: skip
