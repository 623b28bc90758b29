"""Bounded requests (issue 18, item 4), over real HTTP on loopback: body-size limits on every
endpoint of the node and the Biospace, the ingest item limit, ingest validation off the event
loop, the Biospace validating its parameters as the node does, and a read-only user unable to
change what others see."""

from __future__ import annotations

import asyncio
import json
import socket
import threading
import time

import httpx
import pytest

from hotcold.iot.biospace import BiospaceConfig, serve
from hotcold.iot.limits import DEFAULT_MAX_BODY, INGEST_MAX_BODY
from hotcold.iot.node import NodeConfig, start_node
from hotcold.iot.store import Observation
from iot_helpers import KEY1, KEYS, Sender, auth, wait_until

pytest.importorskip("zeroconf")


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    n = start_node(NodeConfig(db=tmp_path_factory.mktemp("bounds") / "n.db", keys=KEYS))
    s = Sender("P1", KEY1, n.udp_address, seq=1)
    s.send(3)
    wait_until(lambda: n.node.store.count() == 3, what="seed data")
    yield n
    n.stop()


@pytest.fixture(scope="module")
def template(node) -> dict:
    ob = httpx.get(node.url + "/v1/things/P1/latest", headers=auth(node.admin_token)).json()
    ob["readings"]["ecg_mv"] = [1.234] * 100  # the largest an observation gets
    return ob


JSON = {"Content-Type": "application/json"}


def post_raw(url: str, path: str, body: bytes, token: str | None, chunked: bool = False) -> tuple:
    """POST over a plain socket (bounded: 10 s), with or without Content-Length; returns
    (status, JSON body)."""
    host, port = url.removeprefix("http://").split(":")
    head = [f"POST {path} HTTP/1.1", f"Host: {host}", "Content-Type: application/json"]
    if token:
        head.append(f"Authorization: Bearer {token}")
    head.append("Transfer-Encoding: chunked" if chunked else f"Content-Length: {len(body)}")
    with socket.create_connection((host, int(port)), timeout=10) as sock:
        sock.sendall(("\r\n".join(head) + "\r\n\r\n").encode())
        try:
            if chunked:
                for i in range(0, len(body), 65536):
                    part = body[i : i + 65536]
                    sock.sendall(b"%x\r\n%s\r\n" % (len(part), part))
                sock.sendall(b"0\r\n\r\n")
            else:
                sock.sendall(body)
        except (BrokenPipeError, ConnectionResetError):
            pass  # the server answered and closed before the whole body was sent
        data = b""
        while b"\r\n\r\n" not in data or len(data) < data.index(b"\r\n\r\n") + 4 + _length(data):
            chunk = sock.recv(65536)
            if not chunk:
                break
            data += chunk
    status = int(data.split(b" ", 2)[1])
    return status, json.loads(data.partition(b"\r\n\r\n")[2] or b"null")


def _length(data: bytes) -> int:
    for line in data.partition(b"\r\n\r\n")[0].split(b"\r\n"):
        if line.lower().startswith(b"content-length:"):
            return int(line.split(b":")[1])
    return 0


@pytest.mark.parametrize("chunked", [False, True], ids=["content-length", "chunked"])
def test_an_ingest_body_over_the_limit_is_413_and_stores_nothing(node, chunked) -> None:
    before = node.node.store.count()
    body = b'{"observations":[' + b",".join([b"0"] * 1_200_000) + b"]}"  # 2.3 MiB
    assert len(body) > INGEST_MAX_BODY
    status, doc = post_raw(node.url, "/v1/ingest", body, node.admin_token, chunked=chunked)
    assert status == 413 and "too large" in doc["detail"], doc
    assert node.node.store.count() == before


def test_every_other_endpoint_refuses_a_body_over_16_kib(node) -> None:
    r = httpx.request("GET", node.url + "/health", content=b"x" * (DEFAULT_MAX_BODY + 1),
                      headers=auth(node.admin_token), timeout=10)  # fmt: skip
    assert r.status_code == 413 and "too large" in r.json()["detail"]
    r = httpx.get(node.url + "/health", headers=auth(node.admin_token), timeout=10)
    assert r.status_code == 200


def test_more_than_1000_items_are_refused_before_they_are_validated(node, template) -> None:
    items = [0] * 100_000  # 200 KiB: within the body limit, far over the item limit
    r = httpx.post(node.url + "/v1/ingest", json={"observations": items},
                   headers=auth(node.admin_token), timeout=10)  # fmt: skip
    assert r.status_code == 422
    (error,) = r.json()["detail"]
    assert error["type"] == "too_long" and "1000" in error["msg"]
    assert len(r.content) < 1000  # the input is not echoed back


@pytest.mark.parametrize("bad", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_a_nan_or_infinity_in_an_ingest_body_is_a_422(node, template, bad) -> None:
    good = json.dumps({"observations": [dict(template, thing="NAN1", seq=1)]})
    body = good.replace(f'"time": {json.dumps(template["time"])}', f'"time": {bad}', 1)
    assert body != good
    r = httpx.post(node.url + "/v1/ingest", content=body.encode(), timeout=10,
                   headers={**auth(node.admin_token), **JSON})  # fmt: skip
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][0] == "body"
    assert not node.node.store.has_seq("NAN1", 1)
    # the connection is still good: the next request on a fresh one is served
    assert httpx.get(node.url + "/health", headers=auth(node.admin_token)).status_code == 200


def _max_loop_stall(loop, during) -> tuple[float, float]:
    """While ``during()``: the most CPU time the node's loop thread spent between two runs of
    a 5 ms timer (work done on the loop, which no other request can interleave: what a
    heavy request must not do), and the longest wall-clock lag of that timer (which also
    counts waiting for a CPU, and so grows with the machine's load). Returns (cpu, wall)."""
    state = {"cpu": 0.0, "wall": 0.0, "stop": False}
    started = threading.Event()

    async def monitor() -> None:
        loop = asyncio.get_running_loop()
        started.set()
        while not state["stop"]:
            t, c = loop.time(), time.thread_time()
            await asyncio.sleep(0.005)
            state["wall"] = max(state["wall"], loop.time() - t - 0.005)
            state["cpu"] = max(state["cpu"], time.thread_time() - c)

    fut = asyncio.run_coroutine_threadsafe(monitor(), loop)
    assert started.wait(10)
    try:
        during()
    finally:
        state["stop"] = True
        fut.result(10)
    return state["cpu"], state["wall"]


def test_a_full_ingest_batch_does_not_stall_the_event_loop(node, template) -> None:
    """1000 observations of 100 ECG samples (1 MiB): validated off the loop, item by item, and
    their stream frames made on the writer thread. Before: the loop stood still for 150 ms
    on a quiet machine (7.5 s for a 2,000,000-item body)."""
    batch = [dict(template, thing="BIG", seq=i) for i in range(1000)]
    body = json.dumps({"observations": batch}).encode()
    assert len(body) <= INGEST_MAX_BODY

    def post() -> None:
        r = httpx.post(node.url + "/v1/ingest", content=body, timeout=60,
                       headers={**auth(node.admin_token), **JSON})  # fmt: skip
        assert r.json() == {"accepted": 1000, "duplicates": 0}

    cpu, wall = _max_loop_stall(node._loop, post)
    assert cpu < 0.1, f"the event loop stalled for {cpu * 1000:.0f} ms ({wall * 1000:.0f} wall)"
    cpu, wall = _max_loop_stall(node._loop, lambda: httpx.get(
        node.url + "/v1/things/BIG/observations", params={"limit": 1000},
        headers=auth(node.admin_token), timeout=60).raise_for_status())  # fmt: skip
    assert cpu < 0.1, f"a page of 1000 stalled the loop for {cpu * 1000:.0f} ms ({wall * 1000:.0f})"


# --- the Biospace -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def space(node, tmp_path_factory):
    import secrets

    tokens = tmp_path_factory.mktemp("bs") / "tokens.db"
    config = BiospaceConfig(name="bs-bounds", tokens=tokens, token=node.admin_token,
                            nodes=(node.url,), discovery=False, announce=False,
                            realm="t-" + secrets.token_hex(4))  # fmt: skip
    biospace, server = serve(config)
    reader = biospace.tokens.create("reader", ["read"])
    flips: list = []
    try:
        c = httpx.Client(base_url=server.url, headers=auth(reader), timeout=10)
        wait_until(lambda: any(not s["stale"] for s in c.get("/v1/services").json()), 15,
                   "the node's service live")  # fmt: skip
        biospace.registry.add_listener(lambda change, s: flips.append(s.get("stale")))
        yield biospace, c, flips
    finally:
        server.stop()


@pytest.mark.parametrize(
    "params,headers",
    [
        ({"since": "nan"}, {}),
        ({"until": "inf"}, {}),
        ({"after_id": "-5"}, {}),
        ({"after_id": str(2**63)}, {}),
        ({"limit": "5001"}, {}),
        ({"limit": "0"}, {}),
    ],
)
def test_the_biospace_refuses_what_the_node_refuses_and_nobody_sees_it_stale(
    space, params, headers
) -> None:
    biospace, c, flips = space
    (sid,) = [s["id"] for s in c.get("/v1/services").json()]
    r = c.get(f"/v1/services/{sid}/things/P1/observations", params=params, headers=headers)
    assert r.status_code == 422, r.text
    assert True not in flips, "a read-only user's request made the service stale"
    assert c.get(f"/v1/services/{sid}").json()["stale"] is False


@pytest.mark.parametrize("last", ["-1", str(2**63), "abc"])
def test_the_biospace_refuses_a_bad_last_event_id_itself(space, last) -> None:
    biospace, c, flips = space
    (sid,) = [s["id"] for s in c.get("/v1/services").json()]
    with c.stream("GET", f"/v1/services/{sid}/stream", headers={"Last-Event-ID": last}) as r:
        assert r.status_code == 422
    with c.stream("GET", f"/v1/services/{sid}/stream", params={"after_id": last}) as r:
        assert r.status_code == 422


def test_the_biospace_refuses_a_body_over_16_kib(space) -> None:
    biospace, c, flips = space
    r = c.request("GET", "/health", content=b"x" * (DEFAULT_MAX_BODY + 1))
    assert r.status_code == 413 and "too large" in r.json()["detail"]


def test_pages_of_5000_through_the_biospace_run_to_the_end(space, node) -> None:
    """``limit=5000`` (the Biospace's maximum) reads the node's pages of 1000 until it has
    5000; before, the node refused the limit and the Biobot marked its service stale."""
    biospace, c, flips = space
    base = Observation.from_json(
        httpx.get(node.url + "/v1/things/P1/latest", headers=auth(node.admin_token)).json()
    )
    from dataclasses import replace

    obs = [replace(base, thing="PAGED", seq=i, time=base.time + i) for i in range(6500)]
    for i in range(0, len(obs), 1000):
        node.call(node.node.insert, obs[i : i + 1000])
    (sid,) = [s["id"] for s in c.get("/v1/services").json()]
    wait_until(lambda: c.get(f"/v1/services/{sid}/things/PAGED/latest").status_code == 200, 10,
               "the Biobot to know PAGED")  # fmt: skip
    seqs, after, pages = [], None, 0

    def read_pages() -> None:
        nonlocal after, pages, seqs
        while pages < 10:
            params = {"limit": 5000} | ({"after_id": after} if after is not None else {})
            body = c.get(f"/v1/services/{sid}/things/PAGED/observations", params=params,
                         timeout=60).json()  # fmt: skip
            assert body["stale"] is False, f"page {pages + 1} answered from the cache"
            seqs += [o["seq"] for o in body["items"]]
            pages += 1
            after = body["next_after_id"]
            if after is None:
                break

    # and the Biospace's loop is not held while it reads and renders 5000 (before: 2.5 s)
    cpu, wall = _max_loop_stall(biospace._loop, read_pages)
    assert seqs == list(range(6500)) and pages == 2
    assert True not in flips
    assert cpu < 0.1, f"the Biospace's loop stalled for {cpu * 1000:.0f} ms ({wall * 1000:.0f})"
