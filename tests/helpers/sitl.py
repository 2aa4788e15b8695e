"""A real ``amsim run`` process on free loopback ports (:func:`start_sitl`), the
external tools the interop tests need, and where the checkout is."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent.parent


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A loopback port nobody listens on now."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_port_block(count: int, kind: int = socket.SOCK_STREAM, step: int = 10) -> int:
    """A loopback port P with P, P + step, ..., P + step (count - 1) all free now (of ``kind``):
    the ports of ``amsim run --count`` vehicles."""
    for _ in range(200):
        base = free_port(kind)
        if base + step * count > 65535:
            continue
        ok = True
        for i in range(1, count):
            with socket.socket(socket.AF_INET, kind) as t:
                try:
                    t.bind(("127.0.0.1", base + step * i))
                except OSError:
                    ok = False
                    break
        if ok:
            return base
    raise RuntimeError("no free port range")


def require_tool(name: str) -> str:
    """Path of an external tool; skipped on a laptop without it, a failure in CI."""
    path = shutil.which(name) or (str(Path(sys.executable).parent / name)
                                  if (Path(sys.executable).parent / name).exists() else None)
    if path is None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"{name} is required in CI but not installed")
        pytest.skip(f"{name} not installed")
    return path


def need_external(reason: str) -> None:
    """Skip for a missing external tool -- but fail in CI, where everything must run."""
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI is set: external tools must be present)")
    pytest.skip(reason)


@dataclass
class SitlProcess:
    """A running ``amsim run`` and where to reach it."""

    proc: subprocess.Popen
    tcp_port: int
    udp_port: int
    sysid: int
    state_dir: Path | None = None  # its --state root (None: --state off or given in extra)
    owns_state: bool = False  # a temporary store start_sitl made: removed by stop_sitl

    @property
    def tcp_url(self) -> str:
        return f"tcp:127.0.0.1:{self.tcp_port}"


def start_sitl(*extra: str, speedup: float = 10.0, sysid: int = 1,
               state: Path | str | None = None) -> SitlProcess:
    """``amsim run`` on free loopback ports. Its state store is ``state`` (a folder, kept, to
    restart a vehicle with what it stored; or "off"), else a fresh temporary folder that
    :func:`stop_sitl` removes: no test sees what another stored, none writes the user's home."""
    tcp, udp = free_port(), free_port(socket.SOCK_DGRAM)
    owns = state is None and "--state" not in extra
    if owns:
        # inside the session's folder (pytest_configure), so a test that stops its vehicle
        # itself leaves nothing behind either
        state = tempfile.mkdtemp(prefix="amsim-state-", dir=os.environ.get("XDG_STATE_HOME"))
    state_args = [] if state is None else ["--state", str(state)]
    cmd = [sys.executable, "-m", "amsim.cli", "run", "--tcp", f"127.0.0.1:{tcp}",
           "--out", f"udpout:127.0.0.1:{udp}", "--speedup", str(speedup), "--sysid", str(sysid),
           *state_args, *extra]
    state_dir = None if state is None or str(state) == "off" else Path(state)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=ROOT)
    # ready when its loop runs: the first telemetry on TCP. On a fresh checkout the first
    # vehicle update compiles the numba code (tens of seconds), after the ports are open.
    deadline = time.monotonic() + 180.0
    while time.monotonic() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", tcp), timeout=0.2) as conn:
                conn.settimeout(max(deadline - time.monotonic(), 0.1))
                if conn.recv(1):
                    return SitlProcess(proc, tcp, udp, sysid, state_dir, owns)
        except OSError:
            if proc.poll() is not None:
                if owns:
                    shutil.rmtree(str(state), ignore_errors=True)
                raise RuntimeError(f"amsim exited: {proc.stderr.read()}") from None
            time.sleep(0.1)
    proc.kill()
    if owns:
        shutil.rmtree(str(state), ignore_errors=True)
    raise RuntimeError("amsim sent no telemetry within 180 s")


def stop_sitl(sitl: SitlProcess) -> None:
    sitl.proc.terminate()
    try:
        sitl.proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        sitl.proc.kill()
        sitl.proc.wait()
    if sitl.owns_state and sitl.state_dir is not None:
        shutil.rmtree(sitl.state_dir, ignore_errors=True)
