"""Shared fixtures: a real ``amsim run`` process on free loopback ports."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

# pymavlink's mavutil picks its dialect module at import: MAVLink 2 (v20), like the vehicle
os.environ.setdefault("MAVLINK20", "1")

ROOT = Path(__file__).resolve().parent.parent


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

    @property
    def tcp_url(self) -> str:
        return f"tcp:127.0.0.1:{self.tcp_port}"


def start_sitl(*extra: str, speedup: float = 10.0, sysid: int = 1) -> SitlProcess:
    tcp, udp = free_port(), free_port(socket.SOCK_DGRAM)
    cmd = [sys.executable, "-m", "amsim.cli", "run", "--tcp", f"127.0.0.1:{tcp}",
           "--out", f"udpout:127.0.0.1:{udp}", "--speedup", str(speedup), "--sysid", str(sysid),
           *extra]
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
                    return SitlProcess(proc, tcp, udp, sysid)
        except OSError:
            if proc.poll() is not None:
                raise RuntimeError(f"amsim exited: {proc.stderr.read()}") from None
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("amsim sent no telemetry within 180 s")


def stop_sitl(sitl: SitlProcess) -> None:
    sitl.proc.terminate()
    try:
        sitl.proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        sitl.proc.kill()


@pytest.fixture
def sitl() -> Iterator[SitlProcess]:
    s = start_sitl()
    yield s
    stop_sitl(s)
