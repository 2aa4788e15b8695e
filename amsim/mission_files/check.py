"""A plan checked offline with the vehicle's own rules
(:func:`amsim.mavlink.mission_items.validate_items`), every problem named by its place."""

from __future__ import annotations

import contextlib
import dataclasses
import re
from pathlib import Path

from amsim.mavlink.dialect import enum_name, mavlink
from amsim.mavlink.mission_items import MissionItem, validate_items
from amsim.mission_files.files import WPL_SUFFIXES, read_text
from amsim.mission_files.model import MissionFileError, MissionPlan
from amsim.mission_files.wpl import item_lines

__all__ = ["check_plan"]

_ACCEPTED = mavlink.MAV_MISSION_ACCEPTED


def _result_name(result: int) -> str:
    return enum_name("MAV_MISSION_RESULT", result) or f"result {int(result)}"


def _harmless(seq: int, mission_type: int) -> MissionItem:
    """A zero delay in the place of a bad item, to look for the next problem."""
    return MissionItem(seq, mavlink.MAV_FRAME_MISSION, mavlink.MAV_CMD_NAV_DELAY, 0, 1, 0.0, -1.0, -1.0, -1.0,
                       0, 0, 0.0, mission_type)


def _wpl_lines(name: str) -> list[int] | None:
    if Path(name).suffix.lower() not in WPL_SUFFIXES:
        return None
    with contextlib.suppress(MissionFileError):
        return item_lines(read_text(name))
    return []


def _where(name: str, label: str, bad: int, wpl_lines: list[int] | None) -> str:
    if wpl_lines is not None and not label and bad < len(wpl_lines):
        return f"{name}:{wpl_lines[bad]}: seq {bad}"
    if not label:
        return f"{name}: item {bad + 1} (seq {bad})"
    return f"{name}: {label}item {bad}"


def _problems(items: list[MissionItem], mission_type: int, name: str, label: str,
              wpl_lines: list[int] | None) -> list[str]:
    problems: list[str] = []
    for _ in range(len(items) + 1):
        result, bad, reason = validate_items(items, mission_type)
        if result == _ACCEPTED:
            break
        reason = re.sub(r"^item \d+: ", "", reason)
        code = _result_name(result)
        if bad is None:
            problems.append(f"{name}: {label}{reason} ({code})")
            break
        problems.append(f"{_where(name, label, bad, wpl_lines)}: {reason} ({code})")
        items[bad] = _harmless(bad, mission_type)
        if mission_type != mavlink.MAV_MISSION_TYPE_MISSION:
            break
    return problems


def check_plan(plan: MissionPlan, name: str) -> list[str]:
    """Every problem the vehicle would find in ``plan``, one line each, naming the item.

    For a WPL file the line number is given, for a ``.plan`` the item number in its
    ``items`` array (from 1) and the seq (from 0); fence and rally problems name the item of
    that list. An empty list: the vehicle accepts the plan.
    """
    wpl_lines = _wpl_lines(name)
    lists = ((mavlink.MAV_MISSION_TYPE_MISSION, "", plan.items),
             (mavlink.MAV_MISSION_TYPE_FENCE, "fence ", plan.fence_mission_items()),
             (mavlink.MAV_MISSION_TYPE_RALLY, "rally ", plan.rally_mission_items()))
    problems: list[str] = []
    for mission_type, label, items in lists:
        numbered = [dataclasses.replace(it, seq=seq, mission_type=mission_type)
                    for seq, it in enumerate(items)]
        problems += _problems(numbered, mission_type, name, label, wpl_lines)
    return problems
