"""``amgcs`` as a user runs it: a subprocess, and what its result must look like."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

from tests.helpers.sitl import ROOT, SitlProcess

SPEEDUP = 20.0  # the vehicles the amgcs tests talk to
POLL_LIMIT_S = 60.0  # generous bound on polling loops, never an assertion on speed


def amgcs(*args: str, sitl: SitlProcess | None = None, tcp: bool = False, url: str | None = None,
          timeout_s: float = 120.0, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """Run ``python -m amgcs.cli`` connected to ``sitl`` (its UDP link, or TCP with ``tcp``)
    or to ``url``; no display, so no native viewer."""
    if sitl is not None:
        url = sitl.tcp_url if tcp else f"udpin:127.0.0.1:{sitl.udp_port}"
    pre = [] if url is None else ["--connect", url]
    run_env = dict(os.environ, **(env or {}))
    run_env.pop("DISPLAY", None)
    run_env.pop("WAYLAND_DISPLAY", None)
    return subprocess.run([sys.executable, "-m", "amgcs.cli", *pre, *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=timeout_s, env=run_env)


def ok(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 0, f"exit {result.returncode}\n{result.stdout}\n{result.stderr}"
    assert "Traceback" not in result.stderr
    return result.stdout


def fails(result: subprocess.CompletedProcess[str]) -> str:
    """A user error: exit 1, one ``Error:`` line, no traceback; returns that line."""
    assert result.returncode == 1, f"exit {result.returncode}\n{result.stdout}\n{result.stderr}"
    assert "Traceback" not in result.stderr, result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("Error: ")]
    assert errors, result.stderr
    return errors[-1]


def state(sitl: SitlProcess, **kw) -> dict:
    """``amgcs status --json`` of ``sitl``."""
    return json.loads(ok(amgcs("status", "--json", sitl=sitl, **kw)))


def poll_state(sitl: SitlProcess, predicate) -> dict:
    """:func:`state` until ``predicate`` accepts it (or :data:`POLL_LIMIT_S` has passed)."""
    deadline = time.monotonic() + POLL_LIMIT_S
    while True:
        s = state(sitl)
        if predicate(s) or time.monotonic() > deadline:
            return s
        time.sleep(0.2)
