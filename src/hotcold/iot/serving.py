"""Run an ASGI app with uvicorn in a background thread, on a socket bound before it starts."""

from __future__ import annotations

import socket
import threading
import time

from hotcold.errors import ConfigError

__all__ = ["ServerThread", "bind"]


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (``port=0``: a free port)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise ConfigError(f"--http: cannot listen on {host}:{port}: {exc.strerror or exc}") from exc
    sock.listen(128)
    sock.setblocking(False)
    return sock


class ServerThread:
    """``ServerThread(app).start()`` serves ``app`` on 127.0.0.1 until :meth:`stop`."""

    def __init__(
        self,
        app,
        host: str = "127.0.0.1",
        port: int = 0,
        *,
        on_stop=None,
        tls: dict | None = None,
        sock: socket.socket | None = None,  # bound already (bind()): host and port unused
    ) -> None:
        import uvicorn

        self._on_stop = on_stop  # called first in stop(), e.g. to end open streams
        self._sock = sock if sock is not None else bind(host, port)
        self.host, self.port = self._sock.getsockname()[:2]
        config = uvicorn.Config(
            app,
            log_level="warning",
            access_log=False,
            lifespan="on",
            timeout_graceful_shutdown=1,
            **(tls or {}),  # ssl_certfile/ssl_keyfile (hotcold.iot.tls.server_options)
        )
        self.scheme = "https" if tls else "http"
        self.server = uvicorn.Server(config)
        self._thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self._sock]}, daemon=True, name="uvicorn"
        )

    @property
    def url(self) -> str:
        return f"{self.scheme}://{self.host}:{self.port}"

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def start(self, timeout_s: float = 10.0) -> ServerThread:
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while not self.server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError(f"server on {self.url} did not start")
            time.sleep(0.01)
        return self

    def stop(self, timeout_s: float = 5.0) -> None:
        if self._on_stop is not None:
            self._on_stop()
            time.sleep(0.05)
        self.server.should_exit = True
        if self._thread.ident is not None:  # started
            self._thread.join(timeout_s)
        self._sock.close()

    def __enter__(self) -> ServerThread:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
