"""``QGC WPL 110`` text: read and written.

Tab-separated on write, any whitespace on read; lines starting with ``#`` and blank lines
are skipped. A WPL file holds mission items only: no planned home, speeds, fence or rally
points. Line (index) 0 is the first mission item, not a home position (see
:mod:`amsim.mission_files`).
"""

from __future__ import annotations

import math
import re

from amsim.mavlink.mission_items import MissionItem
from amsim.mission_files.model import MissionFileError, MissionPlan, check_position, checked_item

__all__ = ["WPL_HEADER", "format_wpl", "parse_wpl"]

WPL_HEADER = "QGC WPL 110"
FIELDS = ("INDEX", "CURRENT", "FRAME", "COMMAND", "P1", "P2", "P3", "P4", "LAT", "LON", "ALT", "AUTOCONTINUE")
_INT_RE = re.compile(r"[+-]?[0-9]+")
_FLOAT_RE = re.compile(
    r"[+-]?(?:[0-9]+\.?[0-9]*(?:[eE][+-]?[0-9]+)?|\.[0-9]+(?:[eE][+-]?[0-9]+)?|nan)",
    re.IGNORECASE,
)
_MAX_COMMAND = 65535
_MAX_FRAME = 255


def _int(token: str, where: str, field: str, lo: int, hi: int) -> int:
    if not _INT_RE.fullmatch(token):
        raise MissionFileError(f"{where}: {field} {token!r} is not an integer")
    value = int(token)
    if not lo <= value <= hi:
        raise MissionFileError(f"{where}: {field} {value} out of range {lo}..{hi}")
    return value


def _float(token: str, where: str, field: str) -> float:
    if not _FLOAT_RE.fullmatch(token):
        raise MissionFileError(f"{where}: {field} {token!r} is not a finite number (or nan)")
    return float(token)


def _line_item(fields: list[str], expected_index: int, where: str) -> MissionItem:
    if len(fields) != len(FIELDS):
        raise MissionFileError(f"{where}: expected {len(FIELDS)} fields, got {len(fields)}")
    index = _int(fields[0], where, "INDEX", 0, 2**31 - 1)
    if index != expected_index:
        raise MissionFileError(f"{where}: expected INDEX {expected_index}, got {index}")
    current = _int(fields[1], where, "CURRENT", 0, 1)
    frame = _int(fields[2], where, "FRAME", 0, _MAX_FRAME)
    command = _int(fields[3], where, "COMMAND", 0, _MAX_COMMAND)
    params = tuple(_float(fields[k], where, FIELDS[k]) for k in range(4, 11))
    check_position(frame, params, where, ("LAT", "LON"))
    autocontinue = _int(fields[11], where, "AUTOCONTINUE", 0, 1)
    return checked_item(command, frame, params, bool(autocontinue), bool(current), where, ("LAT", "LON"))


def parse_wpl(text: str, name: str = "<wpl>") -> MissionPlan:
    """Parse the text of a ``QGC WPL 110`` file.

    Parameters
    ----------
    text : str
        The file text.
    name : str
        File name used in error messages.

    Returns
    -------
    MissionPlan
        The plan (items only; no home, fence or rally points).

    Raises
    ------
    MissionFileError
        If the header is wrong or a line is malformed.
    """
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    if not text.strip():
        raise MissionFileError(f"{name}: empty file (expected header {WPL_HEADER!r})")
    header = lines[0].strip()
    if header != WPL_HEADER:
        hint = " (this looks like a .plan JSON file)" if text.lstrip().startswith("{") else ""
        shown = header if len(header) <= 40 else header[:40] + "..."
        raise MissionFileError(f"{name}:1: expected header {WPL_HEADER!r}, got {shown!r}{hint}")
    items: list[MissionItem] = []
    for lineno, line in enumerate(lines[1:], start=2):
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            items.append(_line_item(stripped.split(), len(items), f"{name}:{lineno}"))
    return MissionPlan(items=tuple(items))


def item_lines(text: str) -> list[int]:
    """Line number (from 1) of each item of a WPL text, in seq order."""
    lines: list[int] = []
    header = False
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        if header:
            lines.append(n)
        header = True
    return lines


def _number(value: float, where: str, field: str) -> str:
    if math.isinf(value):
        raise MissionFileError(f"{where}: {field} is {value}; only finite numbers or NaN can be saved")
    return repr(value)


def format_wpl(plan: MissionPlan, name: str = "<wpl>") -> str:
    """Write a plan's mission items as tab-separated ``QGC WPL 110`` text.

    Line (index) 0 is the first mission item; no home line is written.

    Parameters
    ----------
    plan : MissionPlan
        The plan; its fence and rally points must be empty (WPL cannot hold them).
    name : str
        File name used in error messages.

    Returns
    -------
    str
        The text, header first, one line per item, trailing newline.

    Raises
    ------
    MissionFileError
        If the plan has a fence or rally points, or an infinite parameter.
    """
    if plan.fence or plan.rally:
        raise MissionFileError(f"{name}: a QGC WPL file holds mission items only; "
                               "save a plan with a geofence or rally points as .plan")
    lines = [WPL_HEADER]
    for index, item in enumerate(plan.items):
        where = f"{name}: item {index}"
        numbers = [_number(p, where, FIELDS[k + 4]) for k, p in enumerate(item.params)]
        lines.append("\t".join([str(index), str(int(item.current)), str(item.frame), str(item.command),
                                *numbers, str(int(item.autocontinue))]))
    return "\n".join(lines) + "\n"
