"""One live Rerun viewer for a whole evaluation: eval starts it (or finds it) once, and every trial's
sink, in any worker, streams to it over gRPC.

- `serve`: a Rerun gRPC proxy with the web viewer (`python -m rerun --serve-web`), bound to
  127.0.0.1 unless another address is asked for, detached so that it keeps serving the recordings
  after eval ends, as a spawned viewer does (its pid is printed: stop it with `kill PID`);
- `spawn`: the native viewer (`rr.spawn`), whose gRPC server listens on the same port;
- `connect`: a viewer already running there (`rerun`, or one an earlier eval started).

A port already listening is taken to be an earlier Rerun viewer and is connected to (Rerun's own
`spawn` does the same) if it answers as one. If nothing can be started the caller falls back to
saving `.rrd` files: `start` returns None with the reason.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from dataclasses import dataclass

DEFAULT_GRPC_PORT = 9876  # Rerun's
DEFAULT_WEB_PORT = 9090


@dataclass(frozen=True)
class Viewer:
    url: str  # the gRPC proxy the sinks connect to
    web: str | None  # the web viewer's address (serve)
    pid: int | None  # the server we started; None when an earlier one was found


def rerun_command() -> list[str]:
    """The Rerun binary itself (rerun-sdk's `rerun_cli` package; `python -m rerun` would run it as a
    child, and its pid would not be the server's)."""
    path = os.environ.get("RERUN_CLI_PATH")
    if not path:
        try:
            import rerun_cli

            path = os.path.join(os.path.dirname(rerun_cli.__file__), "rerun")
        except ImportError:
            path = ""
    return [path] if path and os.path.isfile(path) else [sys.executable, "-m", "rerun"]


def proxy_url(host: str, port: int) -> str:
    return f"rerun+http://{host}:{port}/proxy"


def listening(host: str, port: int, timeout: float = 0.2) -> bool:
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


def answers(host: str, port: int, timeout: float = 2.0) -> bool:
    """Whether what listens there speaks HTTP (a Rerun gRPC proxy answers a plain GET with a 400): a
    listener that never answers would hang the sinks' gRPC client."""
    try:
        with socket.create_connection((host, port), timeout=timeout) as s:
            s.sendall(f"GET / HTTP/1.1\r\nHost: {host}\r\n\r\n".encode())
            return s.recv(5) == b"HTTP/"
    except OSError:
        return False


def _free(host: str, port: int) -> bool:
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        s.bind((host, port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def start(mode: str, bind: str = "127.0.0.1", grpc_port: int = DEFAULT_GRPC_PORT,
          web_port: int = DEFAULT_WEB_PORT, wait_s: float = 15.0) -> tuple[Viewer | None, str]:
    """(the viewer, a line for the user); (None, why) when none could be started or found."""
    host = "127.0.0.1" if bind in ("0.0.0.0", "::") else bind
    if mode == "connect" and not listening(host, grpc_port):
        return None, f"rerun: no viewer listens on {host}:{grpc_port}"
    if listening(host, grpc_port):
        if not answers(host, grpc_port):
            return None, f"rerun: port {host}:{grpc_port} is in use by something that is not a Rerun viewer"
        return Viewer(proxy_url(host, grpc_port), None, None), \
            f"rerun: streaming to the viewer already listening on {host}:{grpc_port}"
    if mode == "serve":
        if not _free(bind, web_port):
            return None, f"rerun: cannot serve the web viewer: port {bind}:{web_port} is in use"
        cmd = [*rerun_command(), "--serve-web", "--bind", bind, "--port", str(grpc_port),
               "--web-viewer-port", str(web_port), "--server-memory-limit", "25%"]
    elif mode == "spawn":
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or sys.platform == "darwin"):
            return None, "rerun: cannot spawn a viewer: no display"
        cmd = [*rerun_command(), "--port", str(grpc_port), "--expect-data-soon"]
    else:
        raise ValueError(f"viewer mode {mode!r}")
    try:
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
    except OSError as exc:
        return None, f"rerun: cannot start the viewer ({exc})"
    end = time.monotonic() + wait_s
    while time.monotonic() < end:
        if listening(host, grpc_port):
            web = f"http://{host}:{web_port}/?url={proxy_url(host, grpc_port)}" if mode == "serve" else None
            where = f"web viewer {web}" if web else f"viewer on {host}:{grpc_port}"
            return Viewer(proxy_url(host, grpc_port), web, proc.pid), \
                f"rerun: {where} (pid {proc.pid}; it keeps running after eval: kill {proc.pid} to stop it)"
        if proc.poll() is not None:
            return None, f"rerun: the viewer exited at start (exit {proc.returncode})"
        time.sleep(0.1)
    proc.kill()
    return None, f"rerun: the viewer did not listen on {host}:{grpc_port} within {wait_s:.0f} s"
