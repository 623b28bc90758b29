"""What the kernel knows of a UDP socket: its receive buffer and the datagrams it dropped.

A datagram that arrives while the socket's receive buffer is full is dropped by the kernel,
before the node ever sees it; only the kernel counts it. On Linux the count is the ``drops``
column of ``/proc/net/udp`` (``udp6`` for IPv6) on the line of the socket's inode; elsewhere
it is not known (None). ``SO_RCVBUF`` is the buffer as the kernel sizes it (Linux doubles the
value asked for, for its bookkeeping, and caps it at ``net.core.rmem_max`` unless the process
may exceed it).
"""

from __future__ import annotations

import os
import socket
from dataclasses import dataclass
from pathlib import Path

__all__ = ["UDP_RCVBUF", "UdpStats", "udp_stats"]

PROC_NET = Path("/proc/net")
#: the receive buffer a node asks for [bytes]: absorbs bursts while a batch is committed
UDP_RCVBUF = 4 << 20


@dataclass(frozen=True)
class UdpStats:
    rcvbuf_bytes: int  # SO_RCVBUF as the kernel reports it
    kernel_drops: int | None  # datagrams the kernel dropped on this socket (None: unknown)
    queued_bytes: int | None  # bytes waiting in the receive queue now (None: unknown)


def udp_stats(sock: socket.socket, proc_net: Path = PROC_NET) -> UdpStats:
    """The kernel's view of the bound UDP socket ``sock`` (call off the event loop: it reads
    a file with one line per UDP socket of the machine)."""
    rcvbuf = sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    inode = str(os.fstat(sock.fileno()).st_ino)
    table = "udp6" if sock.family == socket.AF_INET6 else "udp"
    try:
        lines = (proc_net / table).read_text().splitlines()[1:]
    except OSError:  # not Linux, or no /proc
        return UdpStats(rcvbuf, None, None)
    for line in lines:
        fields = line.split()
        # sl local rem st tx_queue:rx_queue tr:tm retrnsmt uid timeout inode ref pointer drops
        if len(fields) >= 13 and fields[9] == inode:
            return UdpStats(rcvbuf, int(fields[12]), int(fields[4].partition(":")[2], 16))
    return UdpStats(rcvbuf, None, None)
