"""A cap on the streams one token holds open (issue 18, item 4), over real HTTP on loopback:
one stream over the cap gets 429 with a body naming the cap, on the node and on the Biospace;
a closed stream gives its place back; a burst of requests cannot pass the cap together."""

from __future__ import annotations

import asyncio
import contextlib
import secrets

import httpx
import pytest

from hotcold.errors import ConfigError
from hotcold.iot.node import NodeConfig, start_node
from iot_helpers import KEYS, auth, wait_until

CAP = 2


def opened(stack: contextlib.ExitStack, client: httpx.Client, url: str, token: str):
    """Open a stream and hold it open (its response headers have arrived)."""
    return stack.enter_context(client.stream("GET", url, headers=auth(token), timeout=10))


def refused_for_the_cap(r: httpx.Response) -> None:
    r.read()
    assert r.status_code == 429, r.status_code
    assert r.json()["detail"].startswith(
        f"too many open streams for this token: at most {CAP} at once"
    ), r.json()
    assert r.headers["retry-after"] == "1"


def test_a_node_refuses_a_token_one_stream_over_its_cap(tmp_path) -> None:
    with start_node(NodeConfig(db=tmp_path / "n.db", keys=KEYS, max_streams_per_token=CAP)) as n:
        url = n.url + "/v1/stream"
        reader = n.node.tokens.create("reader", ["read"])
        other = n.node.tokens.create("other", ["read"])
        with httpx.Client() as client, contextlib.ExitStack() as held:
            first = opened(held, client, url, reader)
            second = opened(held, client, url, reader)
            assert (first.status_code, second.status_code) == (200, 200)
            with client.stream("GET", url, headers=auth(reader), timeout=10) as third:
                refused_for_the_cap(third)
            with client.stream("GET", url, headers=auth(other), timeout=10) as theirs:
                assert theirs.status_code == 200  # the cap is per token
            first.close()  # its place is given back once the node sees it gone
            wait_until(lambda: n.node.streams.count(reader) == 1, 10, "the closed stream")
            again = opened(held, client, url, reader)
            assert again.status_code == 200
        wait_until(lambda: n.node.streams.count(reader) == 0, 10, "every stream closed")
        assert n.node.streams.refused == 1


def test_a_burst_of_stream_requests_gets_no_more_than_the_cap(tmp_path) -> None:
    with start_node(NodeConfig(db=tmp_path / "n.db", keys=KEYS, max_streams_per_token=CAP)) as n:
        burst = n.node.tokens.create("burst", ["read"])

        async def main() -> list[int]:
            async with httpx.AsyncClient(timeout=10) as client, contextlib.AsyncExitStack() as st:

                async def one() -> int:
                    req = client.build_request("GET", n.url + "/v1/stream", headers=auth(burst))
                    r = await client.send(req, stream=True)
                    st.push_async_callback(r.aclose)
                    return r.status_code

                return sorted(await asyncio.gather(*(one() for _ in range(6))))

        assert asyncio.run(main()) == [200] * CAP + [429] * (6 - CAP)


def test_a_cap_below_one_is_refused_before_anything_is_made(tmp_path) -> None:
    from hotcold.iot.biospace import BiospaceConfig

    with pytest.raises(ConfigError, match="max_streams_per_token: must be a whole number >= 1"):
        start_node(NodeConfig(db=tmp_path / "n.db", keys=KEYS, max_streams_per_token=0))
    assert not (tmp_path / "n.db").exists()
    with pytest.raises(ConfigError, match="max_streams_per_token"):
        BiospaceConfig(name="b", tokens=tmp_path / "t.db", token="x", max_streams_per_token=0)


def test_a_biospace_refuses_a_token_one_stream_over_its_cap(tmp_path) -> None:
    pytest.importorskip("zeroconf")
    from hotcold.iot.biospace import BiospaceConfig, serve

    tokens = tmp_path / "n.db"
    node = start_node(NodeConfig(db=tokens, keys=KEYS))
    space, server = serve(BiospaceConfig(
        name="bs", tokens=tokens, token=node.admin_token, nodes=(node.url,), discovery=False,
        announce=False, realm="t-" + secrets.token_hex(4), max_streams_per_token=CAP))  # fmt: skip
    try:
        reader = node.node.tokens.create("reader", ["read"])

        def sid() -> str | None:
            r = httpx.get(server.url + "/v1/services", headers=auth(reader), timeout=10)
            return next((s["id"] for s in r.json() if not s["stale"]), None)

        wait_until(sid, 20, "the node's service")
        url = f"{server.url}/v1/services/{sid()}/stream"
        with httpx.Client() as client, contextlib.ExitStack() as held:
            assert [opened(held, client, url, reader).status_code for _ in range(CAP)] == [
                200
            ] * CAP
            with client.stream("GET", url, headers=auth(reader), timeout=10) as third:
                refused_for_the_cap(third)
        r = httpx.get(server.url + "/health", headers=auth(reader), timeout=10)
        assert r.json()["streams"] == {"max_per_token": CAP, "refused": 1}
        wait_until(lambda: space.streams.count(reader) == 0, 10, "the streams given back")
    finally:
        server.stop()
        node.stop()
