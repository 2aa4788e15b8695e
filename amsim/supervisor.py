"""``amsim run --count N --processes K``: one command, K processes, one swarm.

The supervisor cuts instances ``0 .. N-1`` (the layout of :mod:`amsim.swarm`) into K
contiguous shares, starts one ``amsim run --count n --instance-offset I`` child per share
with the user's other options, and then only waits: Ctrl-C and SIGTERM are forwarded to
every child (each stops within a control period, as a lone ``amsim run`` does); when a child
ends with a non-zero status (or by a signal) while nobody asked to stop, the others are
stopped and the supervisor exits non-zero. It exits 0 when every child ended with 0 (after
``--duration``, or stopped by the signal it forwarded). A supervisor killed outright
(SIGKILL, nothing to forward) takes its children with it: on Linux each child is started with
the parent-death signal SIGTERM (``prctl(PR_SET_PDEATHSIG)``) and stops as after Ctrl-C.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import subprocess
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

__all__ = ["Share", "Supervisor", "shares"]

PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _parent_death_signal(parent_pid: int) -> Callable[[], None] | None:
    """A ``preexec_fn`` giving the child SIGTERM when ``parent_pid`` dies (Linux; None
    elsewhere). If the parent died before the call took effect, the child ends at once."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        prctl = libc.prctl
    except (OSError, AttributeError):
        return None

    def preexec() -> None:
        prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        if os.getppid() != parent_pid:
            os.kill(os.getpid(), signal.SIGTERM)

    return preexec


@dataclass(frozen=True)
class Share:
    """The instances one child runs: ``offset .. offset+count-1``."""

    offset: int
    count: int


def shares(count: int, processes: int) -> list[Share]:
    """``count`` instances in ``processes`` contiguous shares, sizes differing by at most 1
    (the first ones get the extra vehicle); never an empty share."""
    if count < 1 or processes < 1:
        raise ValueError("a swarm has at least one vehicle and one process")
    processes = min(processes, count)
    base, extra = divmod(count, processes)
    out, offset = [], 0
    for k in range(processes):
        n = base + (1 if k < extra else 0)
        out.append(Share(offset, n))
        offset += n
    return out


@dataclass
class Supervisor:
    """Children started from ``commands`` (argument lists), watched until all have ended.

    ``log(line)`` gets the supervisor's console lines.
    """

    commands: Sequence[Sequence[str]]
    log: Callable[[str], None]
    procs: list[subprocess.Popen] = field(default_factory=list)
    stopping: bool = False
    failed: str | None = None

    def start(self) -> None:
        """Start every child (a failed start stops the ones started: OSError)."""
        preexec = _parent_death_signal(os.getpid())
        try:
            for cmd in self.commands:
                self.procs.append(subprocess.Popen(list(cmd), preexec_fn=preexec))
        except OSError:
            self.stop(signal.SIGTERM)
            raise
        if self.stopping:  # a signal came while they were starting
            self.stop(signal.SIGTERM)

    def stop(self, signum: int = signal.SIGTERM, *_: object) -> None:
        """Forward ``signum`` to every child still running (the signal handler)."""
        self.stopping = True
        for proc in self.procs:
            if proc.returncode is None:
                with contextlib.suppress(ProcessLookupError):  # ended since the last wait
                    proc.send_signal(signum)

    def install_signal_handlers(self) -> None:
        """Ctrl-C and SIGTERM: forwarded to the children."""
        signal.signal(signal.SIGINT, self.stop)
        signal.signal(signal.SIGTERM, self.stop)

    def wait(self) -> int:
        """Wait until every child has ended; the exit status of the swarm (0: all ended
        with 0; 1: a child failed, and the others were stopped)."""
        by_pid = {proc.pid: (k, proc) for k, proc in enumerate(self.procs)}
        while any(proc.returncode is None for proc in self.procs):
            pid, status = os.waitpid(-1, 0)  # blocks; a forwarded signal does not end it
            if pid not in by_pid:
                continue
            k, proc = by_pid[pid]
            proc.returncode = os.waitstatus_to_exitcode(status)
            if proc.returncode != 0 and not self.stopping:
                how = (f"was killed by signal {-proc.returncode}" if proc.returncode < 0
                       else f"exited with status {proc.returncode}")
                self.failed = f"process {k + 1} (pid {pid}) {how}"
                self.log(f"{self.failed}: stopping the others")
                self.stop(signal.SIGTERM)
        if self.failed is not None:
            return 1
        return 0 if all(proc.returncode == 0 for proc in self.procs) else 1
