"""``hotcold demo`` stopped by SIGTERM cleans up as Ctrl-C does (issue 18, item 6): status
143, one line, the temporary folder with its keys and database removed, the port freed; and
a second interruption while it stops does not leave the folder behind."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_sigterm_stops_the_demo_and_removes_its_temporary_folder(tmp_path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "hotcold", "demo", "--http", "127.0.0.1:0", "--no-discovery"],
        env={**os.environ, "PYTHONPATH": str(ROOT / "src"), "TMPDIR": str(tmp_path)},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        lines: list[str] = []
        deadline = time.monotonic() + 120  # the first start compiles (slow under load)
        while time.monotonic() < deadline and not any(x.startswith("token") for x in lines):
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
        text = "".join(lines)
        url = re.search(r"dashboard: (http://127\.0\.0\.1:\d+)/", text).group(1)
        (workdir,) = tmp_path.glob("hotcold-demo-*")
        assert {p.name for p in workdir.iterdir()} >= {"keys.json", "node.db"}
        proc.send_signal(signal.SIGTERM)
        rest, _ = proc.communicate(timeout=30)
        assert proc.returncode == 143, rest
        assert "interrupted by SIGTERM" in rest and "Traceback" not in rest, rest
        assert not workdir.exists()  # keys and database gone
        assert list(tmp_path.iterdir()) == []
        with socket.socket() as s:  # nothing listens there any more
            assert s.connect_ex(("127.0.0.1", int(url.rsplit(":", 1)[1]))) != 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)


def test_an_interruption_while_the_demo_stops_still_removes_the_folder() -> None:
    from hotcold.iot.demo import Demo

    d = Demo(3, http=("127.0.0.1", 0))  # not started: its folder exists, nothing runs
    folder = Path(d.workdir)
    (folder / "node.db").write_text("vitals")
    later = []
    d._parts.append(lambda: later.append("stopped"))  # stopped last (parts go newest first)

    def interrupted() -> None:
        raise KeyboardInterrupt  # a second SIGTERM (cli.signals) as a part is stopped

    d._parts.append(interrupted)
    with pytest.raises(KeyboardInterrupt):
        d.stop()
    assert later == ["stopped"]
    assert not folder.exists()
