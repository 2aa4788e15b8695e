"""Mission files on disk: the format chosen by extension, read whole, written atomically."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from amsim.mission_files.model import MissionFileError, MissionPlan
from amsim.mission_files.plan import format_plan, parse_plan
from amsim.mission_files.wpl import format_wpl, parse_wpl

__all__ = ["PLAN_SUFFIXES", "WPL_SUFFIXES", "format_of", "load", "read_text", "save"]

PLAN_SUFFIXES: tuple[str, ...] = (".plan",)
WPL_SUFFIXES: tuple[str, ...] = (".waypoints", ".txt", ".mission")


def format_of(path: str | os.PathLike[str]) -> str:
    """``"plan"`` or ``"wpl"`` by the file's extension; MissionFileError for another."""
    suffix = Path(path).suffix.lower()
    if suffix in PLAN_SUFFIXES:
        return "plan"
    if suffix in WPL_SUFFIXES:
        return "wpl"
    known = ", ".join((*PLAN_SUFFIXES, *WPL_SUFFIXES))
    raise MissionFileError(
        f"{os.fspath(path)}: unknown mission file extension {suffix or '(none)'!r} (use one of {known})"
    )


def read_text(path: str | os.PathLike[str]) -> str:
    """The text of a mission file (UTF-8, a BOM allowed); MissionFileError if unreadable or binary."""
    name = os.fspath(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise MissionFileError(f"{name}: cannot read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MissionFileError(f"{name}: not UTF-8 text (bad byte at offset {exc.start})") from None
    if "\x00" in text:
        raise MissionFileError(f"{name}: binary file (contains NUL bytes)")
    return text


def load(path: str | os.PathLike[str]) -> MissionPlan:
    """Read a mission file, choosing the format by extension.

    Parameters
    ----------
    path : str or path-like
        ``.plan`` (QGC JSON) or ``.waypoints`` / ``.txt`` / ``.mission`` (QGC WPL 110).

    Returns
    -------
    MissionPlan
        The plan.

    Raises
    ------
    MissionFileError
        If the file cannot be read or is not a valid mission file.
    """
    kind = format_of(path)
    text = read_text(path)
    name = os.fspath(path)
    return parse_plan(text, name) if kind == "plan" else parse_wpl(text, name)


def save(plan: MissionPlan, path: str | os.PathLike[str]) -> None:
    """Write a mission file, choosing the format by extension.

    The file is replaced atomically (written next to it, then renamed).

    Parameters
    ----------
    plan : MissionPlan
        The plan.
    path : str or path-like
        ``.plan`` (QGC JSON) or ``.waypoints`` / ``.txt`` / ``.mission`` (QGC WPL 110).

    Raises
    ------
    MissionFileError
        If the extension is unknown, the plan cannot be stored in that format, or the
        file cannot be written.
    """
    name = os.fspath(path)
    kind = format_of(path)
    text = format_plan(plan, name) if kind == "plan" else format_wpl(plan, name)
    target = Path(path)
    tmp_name = None
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
            handle.write(text)
        os.replace(tmp_name, target)
        tmp_name = None
    except OSError as exc:
        raise MissionFileError(f"{name}: cannot write: {exc.strerror or exc}") from None
    finally:
        if tmp_name is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp_name)
