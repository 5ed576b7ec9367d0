"""A meshcat server on 127.0.0.1 only, owned by the caller and stopped with it.

``python -m swingleg_pin.visualization.server [--port P]`` runs meshcat's
ZMQ/websocket bridge bound to ``127.0.0.1`` (never all interfaces);
:class:`LocalViewer` starts it as a child process, connects a
``meshcat.Visualizer`` to it, and stops it on ``close()`` (or on leaving a
``with`` block).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import io
import re
import signal
import socket
import subprocess
import sys
import time

import meshcat

from swingleg_pin.checkpoints import checkpoint
from swingleg_pin.errors import VisualizationError

HOST = "127.0.0.1"


def _die_with_parent() -> None:
    """In the server child (Linux): get SIGTERM when the parent dies, however it dies."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: close() and atexit still stop it
        pass


def port_is_free(port: int, host: str = HOST) -> bool:
    """True if ``host:port`` can be bound now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


class LocalViewer:
    """A live meshcat viewer served on 127.0.0.1.

    Attributes:
        url: the page to open in a browser.
        viewer: the connected ``meshcat.Visualizer``.
    """

    def __init__(self, port: int | None = None, timeout: float = 20.0) -> None:
        if port is not None:
            if not 1 <= int(port) <= 65535:
                raise VisualizationError(f"port must be 1-65535, got {port}")
            if not port_is_free(int(port)):
                raise VisualizationError(f"port {port} on {HOST} is already in use")
        args = [sys.executable, "-u", "-m", "swingleg_pin.visualization.server"]
        if port is not None:
            args += ["--port", str(int(port))]
        self._proc = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=_die_with_parent
        )
        try:
            checkpoint("viewer-server-started")
            self._connect(timeout)
        except BaseException:  # Ctrl-C during start-up included: no server left behind
            self.close()
            raise

    def _connect(self, timeout: float) -> None:
        zmq_url = web_url = None
        deadline = time.monotonic() + timeout
        stdout = self._proc.stdout
        assert stdout is not None  # started with stdout=PIPE
        while (zmq_url is None or web_url is None) and time.monotonic() < deadline:
            line = stdout.readline().decode()
            if not line:
                break
            if m := re.match(r"zmq_url=(\S+)", line):
                zmq_url = m.group(1)
            if m := re.match(r"web_url=(\S+)", line):
                web_url = m.group(1)
        if zmq_url is None or web_url is None:
            stderr = self._proc.stderr
            died = self._proc.poll() is not None and stderr is not None
            err = stderr.read().decode().strip().splitlines() if died and stderr else []
            self.close()
            reason = err[-1] if err else "no answer"
            raise VisualizationError(f"the meshcat server did not start: {reason}")
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
            self.viewer = meshcat.Visualizer(zmq_url=zmq_url)
        self.url = web_url
        self.zmq_url = zmq_url

    def close(self) -> None:
        """Stop the server (idempotent)."""
        proc = getattr(self, "_proc", None)
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if proc is not None:
            for stream in (proc.stdout, proc.stderr):
                if stream is not None:
                    stream.close()

    @property
    def pid(self) -> int:
        """Process id of the server (its sockets are the ones to inspect)."""
        return self._proc.pid

    @property
    def running(self) -> bool:
        """Whether the server process is alive."""
        return self._proc.poll() is None

    def __enter__(self) -> LocalViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()


def _loopback_bridge(port: int | None):  # noqa: ANN202
    """meshcat's ZMQ/websocket bridge with its web server bound to 127.0.0.1 too.

    meshcat 0.3.2's ``ZMQWebSocketBridge(host=...)`` gives the host to ZMQ only
    and calls tornado's ``Application.listen(port)`` without an address, which
    listens on every interface (IPv4 and IPv6). The subclass hands meshcat an
    application whose ``listen`` always binds ``HOST``; the rest of meshcat
    (its handlers, its port search) is unchanged.
    """
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self):  # noqa: ANN202
            app = super().make_app()
            app.listen = functools.partial(app.listen, address=HOST)
            return app

    return LoopbackBridge(host=HOST, port=port)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="meshcat server bound to 127.0.0.1")
    parser.add_argument("--port", type=int, default=None, help="HTTP port (default: first free)")
    args = parser.parse_args(argv)
    try:
        bridge = _loopback_bridge(args.port)
    except OSError as exc:
        print(f"cannot listen on {HOST}:{args.port}: {exc}", file=sys.stderr)
        return 1
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
