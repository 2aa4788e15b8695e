"""Waiting on many sockets at once, and the process's open-file limit.

``select.select`` cannot watch a descriptor numbered 1024 or above (``ValueError:
filedescriptor out of range``): a thousand idle TCP clients used to end the process.
:class:`SocketWatcher` uses :class:`selectors.DefaultSelector` (epoll on Linux, kqueue
on BSD and macOS), which has no such limit, and keeps its registrations from one wait
to the next.
"""

from __future__ import annotations

import contextlib
import selectors
import socket
import time
from collections.abc import Hashable, Iterable

__all__ = ["SocketWatcher", "raise_open_file_limit"]


class SocketWatcher:
    """Sockets in groups (a vehicle's links, say), watched together for input.

    :meth:`sync` brings a group's registrations up to date with the sockets it has now
    (TCP clients come and go, and a closed socket's number is soon reused);
    :meth:`wait` blocks until a socket of any group has input and says which groups.
    """

    def __init__(self) -> None:
        self._selector = selectors.DefaultSelector()
        self._groups: dict[Hashable, dict[int, socket.socket]] = {}
        self._owner: dict[int, Hashable] = {}

    def sync(self, group: Hashable, socks: Iterable[socket.socket]) -> None:
        """Watch exactly ``socks`` for ``group`` (closed sockets are skipped)."""
        now = {fd: s for s in socks if (fd := s.fileno()) >= 0}
        before = self._groups.setdefault(group, {})
        if now.keys() == before.keys() and all(before[fd] is s for fd, s in now.items()):
            return
        for fd, sock in list(before.items()):
            if now.get(fd) is not sock:
                self._forget(fd)
        for fd, sock in now.items():
            if before.get(fd) is not sock:
                if fd in self._owner:  # a number another group's closed socket had
                    self._forget(fd)
                self._selector.register(fd, selectors.EVENT_READ, group)
                self._owner[fd] = group
                self._groups[group][fd] = sock

    def _forget(self, fd: int) -> None:
        group = self._owner.pop(fd, None)
        if group is not None:
            self._groups[group].pop(fd, None)
        with contextlib.suppress(KeyError, ValueError):  # not (or no longer) registered
            self._selector.unregister(fd)

    @property
    def watching(self) -> bool:
        """Whether any socket is watched."""
        return bool(self._owner)

    def wait(self, timeout_s: float) -> set[Hashable]:
        """Groups with input, after at most ``timeout_s`` (empty: none came)."""
        timeout_s = max(timeout_s, 0.0)
        if not self._owner:
            time.sleep(timeout_s)
            return set()
        return {key.data for key, _events in self._selector.select(timeout_s)}

    def close(self) -> None:
        """Release the selector (the sockets stay open)."""
        self._selector.close()
        self._groups.clear()
        self._owner.clear()


def raise_open_file_limit() -> tuple[int, int]:
    """Raise this process's soft limit of open files to its hard limit.

    A fleet (``--count N``) holds a few sockets per vehicle plus its TCP clients; the
    usual soft limit of 1024 would stop a large one with "too many open files" while the
    hard limit allows far more.

    Returns
    -------
    tuple of int
        The (soft, hard) limits now; (-1, -1) where the platform has none to set.
    """
    try:
        import resource
    except ImportError:  # not on Windows
        return -1, -1
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    target = hard if hard != resource.RLIM_INFINITY else max(soft, 1 << 16)
    if soft != resource.RLIM_INFINITY and soft < target:
        # (macOS caps the soft limit below an infinite hard one: then it stays)
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))
    return resource.getrlimit(resource.RLIMIT_NOFILE)
