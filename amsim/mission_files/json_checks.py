"""Checked reading of JSON values for the ``.plan`` reader: each helper returns the value or
raises :class:`~amsim.mission_files.model.MissionFileError` naming where it is and what is wrong."""

from __future__ import annotations

import json
import math
from typing import Any

from amsim.mission_files.model import MissionFileError

__all__ = ["array", "boolean", "finite", "integer", "is_number", "json_param", "lat_lon", "number", "obj",
           "version"]


def is_number(value: Any) -> bool:
    """A JSON number that fits a float (booleans and huge integers are not)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        float(value)
    except OverflowError:
        return False
    return True


def number(value: Any, where: str, what: str, *, null_ok: bool = False) -> float:
    """A finite JSON number (or null -> NaN when allowed)."""
    if value is None and null_ok:
        return math.nan
    if not is_number(value):
        expected = "a number or null" if null_ok else "a number"
        raise MissionFileError(f"{where}: {what} must be {expected}, got {json.dumps(value)}")
    result = float(value)
    if not math.isfinite(result):
        raise MissionFileError(f"{where}: {what} must be finite, got {value}")
    return result


def integer(value: Any, where: str, what: str, lo: int, hi: int) -> int:
    """A JSON integer within lo..hi."""
    if not is_number(value) or not float(value).is_integer():
        raise MissionFileError(f"{where}: {what} must be an integer, got {json.dumps(value)}")
    result = int(value)
    if not lo <= result <= hi:
        raise MissionFileError(f"{where}: {what} {result} out of range {lo}..{hi}")
    return result


def boolean(value: Any, where: str, what: str) -> bool:
    """true/false (or 0/1)."""
    if isinstance(value, bool):
        return value
    if is_number(value) and value in (0, 1):
        return bool(value)
    raise MissionFileError(f"{where}: {what} must be true or false, got {json.dumps(value)}")


def obj(value: Any, where: str, what: str) -> dict[str, Any]:
    """A JSON object."""
    if not isinstance(value, dict):
        raise MissionFileError(f"{where}: {what} must be a JSON object, got {_kind(value)}")
    return value


def array(value: Any, where: str, what: str) -> list[Any]:
    """A JSON array."""
    if not isinstance(value, list):
        raise MissionFileError(f"{where}: {what} must be a JSON array, got {_kind(value)}")
    return value


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    return "an object"


def version(section: dict[str, Any], expected: int, where: str, what: str) -> None:
    """The section's ``version`` is ``expected``."""
    if "version" not in section:
        raise MissionFileError(f"{where}: {what} has no version (expected {expected})")
    found = section["version"]
    if not is_number(found) or found != expected:
        raise MissionFileError(
            f"{where}: unsupported {what} version {json.dumps(found)} (expected {expected})")


def lat_lon(values: list[Any], where: str, what: str) -> tuple[float, float]:
    """``[lat, lon, ...]`` as two numbers in range."""
    lat = number(values[0], where, f"{what} latitude")
    lon = number(values[1], where, f"{what} longitude")
    if abs(lat) > 90.0 or abs(lon) > 180.0:
        raise MissionFileError(f"{where}: {what} latitude {lat} / longitude {lon} out of range")
    return lat, lon


def json_param(value: float, where: str, what: str) -> float | None:
    """A parameter to write: NaN as null; infinities refused."""
    if math.isnan(value):
        return None
    if not math.isfinite(value):
        raise MissionFileError(f"{where}: {what} is {value}; only finite numbers or NaN can be saved")
    return value


def finite(value: float, where: str, what: str) -> float:
    """A number to write, which must be finite."""
    if not math.isfinite(value):
        raise MissionFileError(f"{where}: {what} must be finite, got {value}")
    return value
