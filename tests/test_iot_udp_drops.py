"""Kernel UDP drops and the receive buffer in the node's /health (issue 18, item 6): a node
with a small receive buffer is flooded over loopback while its event loop is held, so that
the kernel must drop; every datagram sent is then either accepted or counted as dropped."""

from __future__ import annotations

import asyncio
import socket
import sys
import threading
import time

import pytest

from hotcold.iot.node import NodeConfig, start_node
from iot_helpers import KEYS, Sender, health, wait_until

SENT = 400  # bounded: 400 datagrams of ~600 bytes into a buffer of a few KiB
RCVBUF = 4096


def kernel_rcvbuf(asked: int) -> int:
    """SO_RCVBUF as the kernel reports it for ``asked`` (the reference: a socket of our own)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, asked)
        return s.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)


@pytest.mark.skipif(sys.platform != "linux", reason="the drop counter is read from /proc/net/udp")
def test_a_flood_into_a_small_buffer_shows_its_kernel_drops(tmp_path) -> None:
    config = NodeConfig(db=tmp_path / "n.db", keys=KEYS, udp_rcvbuf=RCVBUF)
    with start_node(config) as n:
        before = health(n.url, n.admin_token)["udp"]
        assert before == {"rcvbuf_bytes": kernel_rcvbuf(RCVBUF), "kernel_drops": 0,
                          "queued_bytes": 0}  # fmt: skip
        held, release = threading.Event(), threading.Event()

        async def hold_the_loop() -> None:  # the node reads nothing while this runs
            held.set()
            release.wait(30)

        blocked = asyncio.run_coroutine_threadsafe(hold_the_loop(), n._loop)
        assert held.wait(10)
        sender = Sender("P1", KEYS["P1"], n.udp_address, seq=int(time.time() * 1000))
        sender.send(SENT)
        release.set()
        blocked.result(10)

        def settled() -> bool:
            h = health(n.url, n.admin_token)
            return n.node.accepted + h["udp"]["kernel_drops"] == SENT

        wait_until(settled, 15, "every datagram accepted or counted as dropped")
        after = health(n.url, n.admin_token)
        assert after["udp"]["kernel_drops"] > 0
        assert after["stored"] == n.node.accepted == SENT - after["udp"]["kernel_drops"]
        assert after["udp"]["queued_bytes"] == 0


def test_the_receive_buffer_size_is_validated(tmp_path) -> None:
    from hotcold.errors import ConfigError

    with pytest.raises(ConfigError, match="udp_rcvbuf: must be 1024 to 2"):
        start_node(NodeConfig(db=tmp_path / "n.db", keys=KEYS, udp_rcvbuf=10))
    assert not (tmp_path / "n.db").exists()
