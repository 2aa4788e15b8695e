"""Calling numba functions through their compiled entry points.

A numba dispatcher matches the types of its arguments on every call, which costs
microseconds a call (more for named tuples and array views); a caller that passes the same
types every time can call the compiled overload for those types directly. The models,
controllers, the sensors' sampling and a world's gusts are called this way once per control
period (:class:`EntryPoints`, one per owner); the arguments must then keep their types
(float64 arrays, and scalars made ``float``/``int``/``bool`` explicitly). An entry point does
not check an array's layout: a non-contiguous view where a C-contiguous array was typed is
read wrongly, so only the owner's own arrays go through it, never a public caller's.
"""

from __future__ import annotations


def compiled(dispatcher, args: tuple):
    """The compiled entry point of a numba function for the types of ``args`` (loaded from
    numba's cache or compiled on first use)."""
    return dispatcher.compile(tuple(dispatcher.typeof_pyval(a) for a in args))


class EntryPoints:
    """The compiled entry points one owner (a plant, a navigation) uses, found on first use."""

    def __init__(self) -> None:
        self._entry: dict = {}

    def __getstate__(self) -> dict:
        return {}  # entry points are found again after a copy or pickle (a Dask worker's world)

    def __setstate__(self, state: dict) -> None:
        self._entry = {}

    def __call__(self, dispatcher, *args):
        """``dispatcher(*args)`` through its compiled entry point for these argument types."""
        fn = self._entry.get(dispatcher)
        if fn is None:
            fn = self._entry[dispatcher] = compiled(dispatcher, args)
        return fn(*args)
