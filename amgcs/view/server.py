"""Where the live Rerun view goes: the native viewer (``spawn``), Rerun's web viewer served on
127.0.0.1 (``web``), an ``.rrd`` file (``save_path``), a running viewer or server
(``connect_url``), in any combination (:class:`ViewerOptions`); :func:`open_viewer` opens
them and returns the :class:`~amgcs.view.scene.LiveViewer` to feed."""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rerun as rr

from amgcs.view.scene import APPLICATION_ID, LiveViewer
from amsim.params import Params

__all__ = ["ViewerError", "ViewerOptions", "has_display", "normalize_connect_url", "open_viewer"]


class ViewerError(RuntimeError):
    """The viewer could not be opened (port in use, bad URL, no display, ...); one line."""


@dataclass(frozen=True)
class ViewerOptions:
    """Where the live view goes; any combination. None of them: the default for the machine.

    Attributes
    ----------
    spawn
        Start (or reuse) the native Rerun viewer on ``grpc_port`` (needs a display).
    web
        Serve Rerun's web viewer on ``http://127.0.0.1:<web_port>`` with a gRPC server on
        ``127.0.0.1:<grpc_port>``; :attr:`LiveViewer.url` opens the recording.
    save_path
        Also write an ``.rrd`` file (complete after :meth:`LiveViewer.close`).
    connect_url
        Stream to a running viewer or server: ``rerun+http://HOST:PORT/proxy`` (also
        ``rerun://``, ``rerun+https://``, ``HOST:PORT`` or a bare port).
    web_port, grpc_port
        Ports for ``web`` / ``spawn``; 0 picks free ones, None the defaults (9090, 9876).
        With both ``spawn`` and ``web`` the native viewer gets a free port.
    server_memory_limit
        How much the web viewer's gRPC server buffers for viewers that connect late.
    """

    spawn: bool = False
    web: bool = False
    save_path: str | os.PathLike[str] | None = None
    connect_url: str | None = None
    web_port: int | None = 9090
    grpc_port: int | None = 9876
    server_memory_limit: str = "1GiB"


def has_display() -> bool:
    """Whether a native viewer window can open here (macOS, Windows, or X11/Wayland set)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _check_port(port: int, what: str) -> int:
    if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
        raise ViewerError(f"{what} {port!r} is not a port number (0-65535)")
    return port


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _port_in_use(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return True
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


def normalize_connect_url(url: str) -> str:
    """``rerun+http://HOST:PORT/proxy`` from a URL, ``HOST:PORT`` or a port; ViewerError if bad."""
    text = url.strip()
    if text.isdigit():
        return f"rerun+http://127.0.0.1:{_check_port(int(text), 'port')}/proxy"
    if "://" not in text:
        text = f"rerun+http://{text}/proxy"
    parts = urllib.parse.urlsplit(text)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme not in ("rerun", "rerun+http", "rerun+https") or not parts.hostname or port is None \
            or parts.path != "/proxy":
        raise ViewerError(f"bad Rerun URL {url!r}: expected rerun+http://HOST:PORT/proxy "
                          "(or rerun://, rerun+https://, HOST:PORT, PORT)")
    return text


def _rerun_executable() -> str:
    with contextlib.suppress(ImportError):
        import rerun_cli

        here = Path(rerun_cli.__file__).parent
        for cand in (here / "Rerun.app" / "Contents" / "MacOS" / "Rerun", here / "rerun",
                     here / "rerun.exe"):
            if cand.is_file():
                return str(cand)
    found = shutil.which("rerun")
    if found is None:
        raise ViewerError("the rerun viewer binary is not installed (pip install rerun-sdk)")
    return found


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


class _WebServer:
    """``rerun --serve-web`` bound to 127.0.0.1: the web viewer and a gRPC server for it."""

    def __init__(self, web_port: int, grpc_port: int, memory_limit: str) -> None:
        self.web_port = web_port or _free_port()
        self.grpc_port = grpc_port or _free_port()
        if self.web_port == self.grpc_port:
            raise ViewerError(f"web viewer and gRPC ports are both {self.web_port}; choose two ports")
        for port, what in ((self.web_port, "web viewer"), (self.grpc_port, "gRPC")):
            if _port_in_use(port):
                raise ViewerError(f"{what} port {port} is already in use on 127.0.0.1")
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 - closed in stop()
        cmd = [_rerun_executable(), "--serve-web", "--bind", "127.0.0.1", "--port", str(self.grpc_port),
               "--web-viewer-port", str(self.web_port), "--server-memory-limit", memory_limit]
        # its own session, so a Ctrl-C meant for amgcs does not cut the viewer off before the
        # last flush; it still ends with us: close() stops it, so does exit (atexit), and on
        # Linux the kernel sends it SIGTERM if we die without either (PR_SET_PDEATHSIG)
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=self._log, stderr=self._log,
                                     start_new_session=True, preexec_fn=_die_with_parent)
        atexit.register(self.stop)
        deadline = time.monotonic() + 30.0
        waiting = [self.web_port, self.grpc_port]
        while waiting:
            if self.proc.poll() is not None:
                raise ViewerError(f"the Rerun web viewer server exited: {self._last_line()}")
            if time.monotonic() > deadline:
                self.stop()
                raise ViewerError("the Rerun web viewer server did not start within 30 s")
            with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
                s.settimeout(0.2)
                if s.connect_ex(("127.0.0.1", waiting[0])) == 0:
                    waiting.pop(0)
                    continue
            time.sleep(0.05)
        self.grpc_url = f"rerun+http://127.0.0.1:{self.grpc_port}/proxy"
        self.url = f"http://127.0.0.1:{self.web_port}/?url={urllib.parse.quote(self.grpc_url, safe='')}"

    def _last_line(self) -> str:
        self._log.seek(0)
        lines = [ln for ln in self._log.read().decode("utf-8", "replace").splitlines() if ln.strip()]
        return lines[-1].strip() if lines else f"exit status {self.proc.returncode}"

    def stop(self) -> None:
        atexit.unregister(self.stop)
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        with contextlib.suppress(OSError):
            self._log.close()


def _file_sink(path: str | os.PathLike[str]) -> Any:
    """An ``.rrd`` sink, the file created now so that an unwritable path fails at once."""
    save = Path(path)
    if save.is_dir():
        raise ViewerError(f"{save} is a directory, not an .rrd file")
    try:
        save.parent.mkdir(parents=True, exist_ok=True)
        with open(save, "wb"):
            pass
    except OSError as exc:
        raise ViewerError(f"cannot write {save}: {exc.strerror or exc}") from None
    return rr.FileSink(save)


def _spawn_sink(grpc_port: int, web: bool, connect: str | None) -> Any | None:
    """Start the native viewer; the sink to it (None when ``connect`` already goes there)."""
    port = grpc_port if (grpc_port and not web) else _free_port()
    try:
        rr.spawn(port=port, connect=False, hide_welcome_screen=True, executable_path=_rerun_executable())
    except Exception as exc:
        raise ViewerError(f"could not start the native Rerun viewer: {exc}") from None
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    return None if url == connect else rr.GrpcSink(url)


def _recording(sinks: list[Any]) -> rr.RecordingStream:
    rec = rr.RecordingStream(APPLICATION_ID)
    try:
        rec.set_sinks(*sinks)
    except ValueError as exc:
        raise ViewerError(f"cannot open the Rerun sinks: {exc}") from None
    rec.send_recording_name("amgcs live telemetry")
    return rec


def _checked(opts: ViewerOptions) -> tuple[bool, bool, int, int, str | None]:
    """spawn, web (the machine's default when nothing is asked), the web and gRPC ports, the URL
    to connect to; ViewerError for a bad port or URL, or spawn without a display."""
    spawn, web = bool(opts.spawn), bool(opts.web)
    if not (spawn or web or opts.save_path or opts.connect_url):
        spawn, web = (True, False) if has_display() else (False, True)
    web_port = _check_port(9090 if opts.web_port is None else opts.web_port, "web port")
    grpc_port = _check_port(9876 if opts.grpc_port is None else opts.grpc_port, "gRPC port")
    connect = normalize_connect_url(opts.connect_url) if opts.connect_url else None
    if spawn and not has_display():
        raise ViewerError("no display for the native Rerun viewer (DISPLAY is not set); "
                          "use --web or --save FILE.rrd")
    return spawn, web, web_port, grpc_port, connect


def open_viewer(opts: ViewerOptions, *, params: Params | None = None,
                wall_clock: Callable[[], float] = time.monotonic) -> LiveViewer:
    """Open the sinks ``opts`` asks for and return the viewer to feed.

    With none of ``spawn``, ``web``, ``save_path``, ``connect_url`` set: the native
    viewer where there is a display (:func:`has_display`), else the web viewer.

    Raises
    ------
    ViewerError
        A port in use, a bad URL, no display for ``spawn``, an unwritable file, or the
        viewer failing to start.
    """
    spawn, web, web_port, grpc_port, connect = _checked(opts)
    sinks: list[Any] = [] if opts.save_path is None else [_file_sink(opts.save_path)]
    if connect is not None:
        sinks.append(rr.GrpcSink(connect))
    server = None
    if web:
        server = _WebServer(web_port, grpc_port, opts.server_memory_limit)
        sinks.append(rr.GrpcSink(server.grpc_url))
    try:
        native = _spawn_sink(grpc_port, web, connect) if spawn else None
        rec = _recording(sinks if native is None else [*sinks, native])
    except BaseException:
        if server is not None:
            server.stop()
        raise
    return LiveViewer(rec, url=server.url if server else None, params=params,
                      on_close=server.stop if server else None, wall_clock=wall_clock)
