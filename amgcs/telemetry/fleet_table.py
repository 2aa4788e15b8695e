"""The fleet status table (``amgcs watch``/``status`` with several links or ``--fleet``):
one fixed-width line per vehicle, no I/O.

Readable at 100 vehicles: rows in the order given (links in order, sysids sorted within a
link: the swarm's instance order), every column of fixed width, each line at most
:data:`WIDTH` characters; a longer list than the screen holds is cut with a last line
saying how many more there are.

Examples
--------
>>> lines = format_fleet([FleetRow("tcp:5760", VehicleState(sysid=1, mode="DRIVE"), 0.4)])
>>> lines[1].split()[:3]
['SYSID', 'LINK', 'MODE']
>>> lines[2].split()[:3]
['1', 'tcp:5760', 'DRIVE']
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

from amgcs.telemetry.state import VehicleState

__all__ = ["COLUMNS", "SILENT_S", "WIDTH", "FleetRow", "format_fleet", "short_link"]

WIDTH = 80  # characters per line: fits the narrowest terminal
SILENT_S = 3.0  # no heartbeat for this long: the row says "silent"
#: (title, width, right-aligned)
COLUMNS: tuple[tuple[str, int, bool], ...] = (
    ("SYSID", 5, True), ("LINK", 17, False), ("MODE", 7, False), ("ENV", 6, False),
    ("ARMED", 5, False), ("BAT%", 4, True), ("MISSION", 9, True), ("ALT_M", 7, True),
    ("HEARD", 10, True),
)


@dataclass(frozen=True)
class FleetRow:
    """One vehicle: the link it is heard on, its state, seconds since its last heartbeat
    (None: none yet)."""

    link: str
    state: VehicleState
    heard_s_ago: float | None


def short_link(url: str) -> str:
    """A link's name in the table: ``tcp:5760`` for a loopback URL, else the URL (cut to
    the column, keeping its end, where the port is)."""
    scheme, _, rest = url.partition(":")
    host, _, port = rest.rpartition(":")
    if host in ("127.0.0.1", "localhost", "0.0.0.0") and port.isdigit():
        return f"{scheme}:{port}"
    width = COLUMNS[1][1]
    return url if len(url) <= width else "…" + url[-(width - 1):]


def _cell(value: str, width: int, right: bool) -> str:
    value = value if len(value) <= width else value[:width - 1] + "…"
    return value.rjust(width) if right else value.ljust(width)


def _heard(age: float | None) -> str:
    if age is None:
        return "never"
    return f"{age:.1f} s" if age < SILENT_S else f"silent {age:.0f}s"


def _mission(s: VehicleState) -> str:
    if not s.mission_total:
        return "-"
    return f"{s.mission_seq if s.mission_seq is not None else 0}/{s.mission_total}"


def _cells(row: FleetRow) -> tuple[str, ...]:
    s = row.state
    armed = "-" if s.armed is None else ("yes" if s.armed else "no")
    return (str(s.sysid) if s.sysid is not None else "-", row.link, s.mode or "-", s.environment or "-",
            armed, "-" if s.battery_pct is None else str(s.battery_pct), _mission(s),
            "-" if s.alt_rel_m is None else f"{s.alt_rel_m:.1f}", _heard(row.heard_s_ago))


def _line(cells: Sequence[str]) -> str:
    return " ".join(_cell(c, w, right) for c, (_, w, right) in zip(cells, COLUMNS, strict=True)).rstrip()


def _summary(rows: Sequence[FleetRow], links: int) -> str:
    armed = sum(1 for r in rows if r.state.armed)
    silent = sum(1 for r in rows if r.heard_s_ago is None or r.heard_s_ago >= SILENT_S)
    modes = Counter(r.state.mode or "-" for r in rows)
    text = (f"fleet: {len(rows)} vehicles on {links} links, {armed} armed, {silent} silent; "
            + ", ".join(f"{m} {n}" for m, n in sorted(modes.items(), key=lambda kv: (-kv[1], kv[0]))))
    return _cell(text, WIDTH, False).rstrip()


def format_fleet(rows: Sequence[FleetRow], links: int | None = None, max_lines: int | None = None,
                 waiting: Sequence[str] = ()) -> list[str]:
    """The table: a summary line, the column titles, one line per row.

    Parameters
    ----------
    rows : sequence of FleetRow
        The vehicles, in the order to show.
    links : int, optional
        How many links are followed (default: the distinct links of the rows).
    max_lines : int, optional
        At most this many lines (a terminal's height); the rows that do not fit are
        counted in the last line.
    waiting : sequence of str
        Links whose vehicle has not been heard yet (one line names them).
    """
    n_links = links if links is not None else len({r.link for r in rows})
    lines = [_summary(rows, n_links), _line([title for title, _, _ in COLUMNS])]
    body = [_line(_cells(r)) for r in rows]
    if waiting:
        names = ", ".join(waiting[:4]) + (", ..." if len(waiting) > 4 else "")
        body.append(_cell(f"no heartbeat yet on {len(waiting)} links: {names}", WIDTH, False).rstrip())
    if max_lines is not None and len(lines) + len(body) > max_lines:
        keep = max(0, max_lines - len(lines) - 1)
        lines += body[:keep]
        lines.append(f"... and {len(body) - keep} more lines (a taller terminal, or amgcs status --fleet)")
        return lines
    return lines + body
