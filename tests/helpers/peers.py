"""Real MAVLink peers driven from tests: MAVProxy as a subprocess fed on standard input, and
``poll`` for MAVSDK's (or any) getters on a deadline."""

from __future__ import annotations

import os
import subprocess
import threading
import time
from pathlib import Path

from amsim.mavlink.modes import install_mavproxy_mode_map
from tests.helpers.sitl import require_tool

TIMEOUT_S = 30.0


class MavProxy:
    """A MAVProxy subprocess fed on standard input, its output collected by a thread."""

    def __init__(self, master: str, home: Path) -> None:
        exe = require_tool("mavproxy.py")
        install_mavproxy_mode_map(home)
        env = dict(os.environ, HOME=str(home))
        self.lines: list[str] = []
        self._lock = threading.Lock()
        self.proc = subprocess.Popen(
            [exe, f"--master={master}", "--nodtr", "--source-system=255"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, env=env, cwd=home, bufsize=1)
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._lock:
                self.lines.append(line)

    @property
    def output(self) -> str:
        with self._lock:
            return "".join(self.lines)

    def wait_for(self, text: str, timeout: float = TIMEOUT_S, start: int = 0) -> int:
        """Wait until ``text`` appears after character ``start``; return the end offset."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            out = self.output
            i = out.find(text, start)
            if i >= 0:
                return i + len(text)
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        raise AssertionError(f"MAVProxy never printed {text!r}; output:\n{self.output[-3000:]}")

    def send(self, command: str) -> int:
        """Write one command; return the output offset at which it was sent."""
        mark = len(self.output)
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        return mark

    def close(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=5)


def poll(fn, pred, timeout: float = TIMEOUT_S, what: str = ""):
    deadline = time.monotonic() + timeout
    value = fn()
    while time.monotonic() < deadline:
        value = fn()
        if pred(value):
            return value
        time.sleep(0.2)
    raise AssertionError(f"{what or fn}: last value {value}")
