"""A campaign's failures (``[[failures]]`` in a spec, ``docs/campaigns.md``): which part breaks
how, and when — at a sim time or when a mission item starts — injected through the Python
API's :meth:`amsim.api.Simulation.inject_failure` (the vehicle's MAV_CMD_INJECT_FAILURE,
``docs/failures.md``).

A failure's ``at_s``, ``at_item`` and ``instance`` are values of the run like any other
(``failures.N.at_s``, N from 1 for the first ``[[failures]]``): fixed in its table, or swept
in ``[grid]`` / ``[random.ranges]`` ("a dead pump at minute 1, 2 or 3"). No I/O.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from amsim.failures import INSTANCES, SUPPORTED, Kind, Unit

__all__ = ["FAILURE_FIELDS", "SWEEPABLE", "FailureSchedule", "FailureSpec", "check_failure_value",
           "is_failure_key", "parse_failures"]

PREFIX = "failures"
#: the keys of a ``[[failures]]`` table
FAILURE_FIELDS = ("unit", "kind", "instance", "at_s", "at_item")
#: the ones a sweep may vary (numbers); ``unit`` and ``kind`` are the spec's
SWEEPABLE = ("at_s", "at_item", "instance")
TRIGGERS = ("at_s", "at_item")
EPS_S = 1e-9


class FailureError(ValueError):
    """A failure entry is wrong: ``where`` (the key) and the problem."""

    def __init__(self, where: str, problem: str) -> None:
        super().__init__(f"{where}: {problem}")


@dataclass(frozen=True)
class FailureSpec:
    """One ``[[failures]]`` entry: the part and the way it breaks; the trigger (``at_s`` or
    ``at_item``) and the instance are run values under :attr:`prefix`."""

    number: int  #: 1 for the first ``[[failures]]``
    unit: Unit
    kind: Kind
    trigger: str  #: "at_s" or "at_item"

    @property
    def prefix(self) -> str:
        return f"{PREFIX}.{self.number}"

    def key(self, field: str) -> str:
        return f"{self.prefix}.{field}"

    def describe(self, values: Mapping[str, float]) -> str:
        """In words, for a row's reason: ``MOTOR 7 OFF at 60 s``."""
        inst = int(values.get(self.key("instance"), 0.0))
        when = values.get(self.key(self.trigger))
        at = f"at {when:g} s" if self.trigger == "at_s" else f"at item {int(when or 0)}"
        return f"{self.unit.name} {inst} {self.kind.name} {at}"


def is_failure_key(key: str) -> bool:
    """``failures.N.FIELD``."""
    return key.startswith(PREFIX + ".")


def _enum(enum: type[Unit] | type[Kind], value: Any, where: str) -> Any:
    if isinstance(value, str) and value.upper() in enum.__members__:
        return enum[value.upper()]
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            return enum(value)
        except ValueError:
            pass
    raise FailureError(where, f"unknown {enum.__name__.lower()} {value!r}; known: "
                              f"{', '.join(m.name for m in enum)}")


def check_failure_value(key: str, value: float, failures: tuple[FailureSpec, ...], where: str) -> float:
    """``value`` of the failure key ``key`` (``failures.N.FIELD``) if it fits."""
    parts = key.split(".")
    if len(parts) != 3 or not parts[1].isdigit() or not 1 <= int(parts[1]) <= len(failures):
        raise FailureError(where, f"no such failure {key!r}: failures.N.FIELD with N from 1 to "
                                  f"{len(failures)} (the [[failures]] in order)")
    fail, field = failures[int(parts[1]) - 1], parts[2]
    if field not in SWEEPABLE:
        raise FailureError(where, f"{field!r} is not a failure's value; known: {', '.join(SWEEPABLE)}")
    if field in TRIGGERS and field != fail.trigger:
        raise FailureError(where, f"failure {fail.number} is triggered by {fail.trigger}, not {field}")
    if field == "at_s":
        if not 0.0 <= value <= 86400.0:
            raise FailureError(where, f"expected 0 <= at_s <= 86400 s of sim time, got {value:g}")
        return value
    top = INSTANCES.get(fail.unit, 1) if field == "instance" else 100_000
    if value != math.floor(value) or not 0 <= value <= top:
        what = "mission item (seq)" if field == "at_item" else f"instance 0..{top} (0 = all)"
        raise FailureError(where, f"expected a whole {what}, got {value:g}")
    return value


def _entry(n: int, table: dict[str, Any], swept: tuple[str, ...]
           ) -> tuple[FailureSpec, list[tuple[str, float]]]:
    """The ``n``-th ``[[failures]]`` table: the failure and its values set there."""
    where = f"{PREFIX}.{n}"
    for key in table:
        if key not in FAILURE_FIELDS:
            raise FailureError(f"{where}.{key}", f"unknown key; known: {', '.join(FAILURE_FIELDS)}")
    if "unit" not in table:
        raise FailureError(f"{where}.unit", "missing: the part that fails (GPS, MOTOR, ...)")
    unit = _enum(Unit, table["unit"], f"{where}.unit")
    kind = _enum(Kind, table.get("kind", "OFF"), f"{where}.kind")
    if kind not in SUPPORTED[unit]:
        raise FailureError(f"{where}.kind", f"{unit.name} does not simulate {kind.name}; it has "
                                            f"{', '.join(sorted(k.name for k in SUPPORTED[unit]))}")
    triggers = [t for t in TRIGGERS if t in table or f"{where}.{t}" in swept]
    if len(triggers) != 1:
        raise FailureError(f"{where}.at_s", "give at_s (sim time) or at_item (a mission item), "
                                            "set or swept, one of the two")
    fail = FailureSpec(n, unit, kind, triggers[0])
    fixed: list[tuple[str, float]] = []
    for field in SWEEPABLE:
        if fail.key(field) in swept:
            if field in table:
                raise FailureError(fail.key(field), "set in the failure and swept")
            continue
        if field not in table and field != "instance":
            continue
        raw = table.get(field, 0)  # the instance: 0 (all) unless given
        if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
            raise FailureError(fail.key(field), f"expected a number, got {raw!r}")
        fixed.append((fail.key(field), float(raw)))
    return fail, fixed


def parse_failures(data: Any, swept: tuple[str, ...]) -> tuple[tuple[FailureSpec, ...],
                                                                 list[tuple[str, float]]]:
    """The ``[[failures]]`` array: the failures and their fixed values (``failures.N.FIELD``).
    A trigger may be left to a sweep (``swept`` holds the keys swept)."""
    if not isinstance(data, list) or not all(isinstance(t, dict) for t in data):
        raise FailureError(PREFIX, "expected [[failures]] tables")
    out: list[FailureSpec] = []
    fixed: list[tuple[str, float]] = []
    for n, table in enumerate(data, start=1):
        fail, values = _entry(n, table, swept)
        out.append(fail)
        fixed += values
    done = tuple(out)
    for key, value in fixed:
        check_failure_value(key, value, done, key)
    return done, fixed


class FailureSchedule:
    """The failures of one run, injected when due (the run calls :meth:`apply` between
    slices of sim time and cuts its slices at :meth:`next_time_s`)."""

    def __init__(self, failures: tuple[FailureSpec, ...], values: Mapping[str, float]) -> None:
        self._pending = [(f, float(values[f.key(f.trigger)]), int(values.get(f.key("instance"), 0.0)))
                         for f in failures]
        self.injected: list[str] = []
        self._values = dict(values)
        self.origin_s = 0.0  #: the sim time ``at_s`` counts from (a step's command; 0 for a mission)

    def next_time_s(self) -> float:
        """The sim time of the next failure due by time (inf: none)."""
        return self.origin_s + min((at for f, at, _ in self._pending if f.trigger == "at_s"),
                                   default=math.inf)

    def apply(self, sim: Any) -> None:
        """Inject every failure due: its time reached, or its mission item running (or past)."""
        now, item = sim.time_s - self.origin_s, sim.mission_progress.current
        due = [p for p in self._pending
               if (now >= p[1] - EPS_S if p[0].trigger == "at_s" else item >= p[1])]
        for entry in due:
            self._pending.remove(entry)
            fail, _, instance = entry
            sim.inject_failure(fail.unit, fail.kind, instance)
            self.injected.append(f"{fail.describe(self._values)} (injected at {sim.time_s:.2f} s)")
