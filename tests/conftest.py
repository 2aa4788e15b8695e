"""Shared fixtures: a real ``amsim run`` process on free loopback ports."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

# pymavlink's mavutil picks its dialect module at import: MAVLink 2 (v20), like the vehicle
os.environ.setdefault("MAVLINK20", "1")

ROOT = Path(__file__).resolve().parent.parent


def pytest_configure(config: pytest.Config) -> None:
    """A safety net for test isolation: an ``amsim run`` started without ``--state`` uses a
    store of this session (``$XDG_STATE_HOME``), never the user's ``~/.local/state/amsim``.
    :func:`start_sitl` gives every vehicle its own store; other spawns pass ``--state off``."""
    root = tempfile.mkdtemp(prefix="amsim-test-xdg-state-")
    config.stash[_XDG_KEY] = root
    os.environ["XDG_STATE_HOME"] = root


def pytest_unconfigure(config: pytest.Config) -> None:
    root = config.stash.get(_XDG_KEY, None)
    if root is not None:
        shutil.rmtree(root, ignore_errors=True)


_XDG_KEY = pytest.StashKey[str]()


def pytest_sessionstart(session: pytest.Session) -> None:
    """Compile and cache the numba code once, before any test starts an ``amsim`` process
    (on a fresh checkout the first vehicle update would otherwise compile for tens of
    seconds inside the first SITL a test starts)."""
    import numpy as np

    from amsim import closed_loop
    from amsim.control import sail as sail_ctl
    from amsim.geo import Home
    from amsim.params import Params, kernel
    from amsim.sensors import SensorConfig
    from amsim.vehicle import Vehicle
    from amsim.world import default_world

    params = Params()
    v = Vehicle(params, Home(), default_world(Home()), sensors=SensorConfig(seed=0))
    v.advance()  # ground, sensors, estimator
    v.arm()
    v.takeoff(1.0)
    v.advance()  # air
    closed_loop.run_sail_estimated(np.zeros(6), sail_ctl.make_target(1.0, 1.0, 1.0),
                                   np.zeros(sail_ctl.N_CTRL), np.zeros(5), kernel(params.sail),
                                   kernel(params.limits), kernel(params.water),
                                   params.air.mass_kg, params.air.Izz_kg_m2, 0.0025, 8, False,
                                   np.zeros(6))


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A loopback port nobody listens on now."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def require_tool(name: str) -> str:
    """Path of an external tool; skipped on a laptop without it, a failure in CI."""
    path = shutil.which(name) or (str(Path(sys.executable).parent / name)
                                  if (Path(sys.executable).parent / name).exists() else None)
    if path is None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"{name} is required in CI but not installed")
        pytest.skip(f"{name} not installed")
    return path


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


@pytest.fixture
def sitl() -> Iterator[SitlProcess]:
    s = start_sitl()
    yield s
    stop_sitl(s)
