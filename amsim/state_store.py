"""The vehicle's state store (DESIGN §7): what survives a restart, like ArduPilot SITL's eeprom.bin.

One folder per system id under the store's root (``amsim run --state DIR``; default
``$XDG_STATE_HOME/amsim``, else ``~/.local/state/amsim``)::

    ROOT/sysid-1/missions.json   the last accepted mission, fence and rally lists (JSON)
    ROOT/sysid-1/params.toml     the parameters whose value differs from the base (TOML)

The base is what the vehicle has without the store: the defaults with the ``--params``
file over them. Order at start: defaults < ``--params FILE`` < the store (ArduPilot's
``--defaults`` file < ``eeprom.bin``); ``--wipe`` empties the store first.

Every change goes through :func:`write_atomic` (a temporary file in the same folder,
flush + fsync, ``os.replace``, fsync of the folder) and is acknowledged only once that
returned: a kill at any moment leaves the old or the new file, never a torn one. A file
that is not ours or does not parse is moved aside (``NAME.corrupt-<time>``) at load, with
one line saying so, and that part starts from the base. While a vehicle runs it holds an
exclusive lock (``flock``) on its folder, so two processes never write one store.

No MAVLink I/O here; :class:`amsim.sitl.Sitl` opens and loads the store,
:class:`amsim.mavlink.vehicle.MavlinkVehicle` writes it before it answers.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import math
import os
import tempfile
import time
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import MissionItem, validate_items
from amsim.params import Params, ParamsError, check_value, dump_toml, flatten, load_toml
from amsim.vehicle import Outcome, Result, Severity, Vehicle

__all__ = [
    "LIST_NAMES",
    "MISSIONS_FILE",
    "PARAMS_FILE",
    "StateStore",
    "StoreError",
    "StoreFileError",
    "StoredState",
    "changed_values",
    "default_root",
    "missions_text",
    "params_text",
    "parse_missions",
    "parse_params",
    "preflight_storage",
    "write_atomic",
]

FORMAT_VERSION = 1
MISSIONS_FILE = "missions.json"
MISSIONS_FORMAT = "amsim-state-missions"
PARAMS_FILE = "params.toml"
PARAMS_FORMAT = "amsim-state-params"
LIST_NAMES = {mavlink.MAV_MISSION_TYPE_MISSION: "mission", mavlink.MAV_MISSION_TYPE_FENCE: "fence",
              mavlink.MAV_MISSION_TYPE_RALLY: "rally"}
"""The stored lists: MAV_MISSION_TYPE -> key in ``missions.json``."""
_ITEM_FIELDS = tuple(f.name for f in dataclasses.fields(MissionItem))
_FLOAT_FIELDS = frozenset(f.name for f in dataclasses.fields(MissionItem) if f.type in ("float", float))
_TEMP_SUFFIX = ".tmp"


class StoreError(Exception):
    """The store cannot be used (in use by another process, folder not creatable): one line."""


class StoreFileError(ValueError):
    """A stored file that is not ours, from a newer amsim, or does not parse; names the file."""


def default_root(environ: Mapping[str, str] | None = None) -> Path:
    """``$XDG_STATE_HOME/amsim`` (when set to an absolute path, as the XDG spec asks), else
    ``~/.local/state/amsim``."""
    env = os.environ if environ is None else environ
    xdg = env.get("XDG_STATE_HOME", "")
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".local" / "state"
    return base / "amsim"


def write_atomic(path: Path, text: str) -> None:
    """Replace ``path`` by ``text`` so that a crash at any moment leaves the old or the new
    content: temporary file in the same folder, flush + fsync, ``os.replace``, fsync of the
    folder (so the rename itself is on disk). Raises OSError; the old file is then intact."""
    data = text.encode("utf-8")
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=_TEMP_SUFFIX)
    try:
        os.fchmod(fd, _mode_for(path))  # mkstemp makes 0600: keep the file's, or the umask's
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def _mode_for(path: Path) -> int:
    """The permissions ``path`` has, or a new file would get (0666 less the umask)."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _fsync_dir(folder: Path) -> None:
    dir_fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


# ------------------------------------------------------------------------------ missions.json
def _json_float(v: float) -> float | str | None:
    """NaN as null (as QGC's .plan writes it), infinities as "inf"/"-inf", else the number."""
    if math.isnan(v):
        return None
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def _item_dict(item: MissionItem) -> dict[str, Any]:
    return {name: (_json_float(getattr(item, name)) if name in _FLOAT_FIELDS else getattr(item, name))
            for name in _ITEM_FIELDS}


def missions_text(lists: Mapping[int, Sequence[MissionItem]]) -> str:
    """``missions.json``: format, version and the three lists, one item per line (every
    MissionItem field; NaN as null)."""
    parts = [f'  "format": "{MISSIONS_FORMAT}",', f'  "version": {FORMAT_VERSION},']
    for i, (mission_type, key) in enumerate(LIST_NAMES.items()):
        items = lists.get(mission_type, ())
        body = ("[\n" + ",\n".join("    " + json.dumps(_item_dict(it)) for it in items) + "\n  ]"
                if items else "[]")
        parts.append(f'  "{key}": {body}' + ("," if i < len(LIST_NAMES) - 1 else ""))
    return "{\n" + "\n".join(parts) + "\n}\n"


def _check_header(data: Any, fmt: str, source: str) -> None:
    if not isinstance(data, dict) or data.get("format") != fmt:
        raise StoreFileError(f"{source}: not an amsim state file (format is not {fmt!r})")
    version = data.get("version")
    if isinstance(version, bool) or not isinstance(version, int):
        raise StoreFileError(f"{source}: version {version!r} is not a number")
    if version != FORMAT_VERSION:
        raise StoreFileError(f"{source}: format version {version}, this amsim reads {FORMAT_VERSION}")


def _float_field(v: Any, where: str) -> float:
    if v is None:
        return math.nan
    if v in ("inf", "-inf"):
        return math.inf if v == "inf" else -math.inf
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise StoreFileError(f"{where}: {v!r} is not a number")
    return float(v)


def _item_from_dict(d: Any, where: str) -> MissionItem:
    if not isinstance(d, dict):
        raise StoreFileError(f"{where}: not an object")
    missing = [n for n in _ITEM_FIELDS if n not in d]
    unknown = sorted(set(d) - set(_ITEM_FIELDS))
    if missing or unknown:
        raise StoreFileError(f"{where}: " + (f"missing {', '.join(missing)}" if missing
                                             else f"unknown field {', '.join(unknown)}"))
    values: dict[str, Any] = {}
    for name in _ITEM_FIELDS:
        v = d[name]
        if name in _FLOAT_FIELDS:
            values[name] = _float_field(v, f"{where}.{name}")
        elif isinstance(v, bool) or not isinstance(v, int):
            raise StoreFileError(f"{where}.{name}: {v!r} is not an integer")
        else:
            values[name] = v
    return MissionItem(**values)


def parse_missions(text: str, source: str = MISSIONS_FILE) -> dict[int, tuple[MissionItem, ...]]:
    """The three lists of a ``missions.json`` text, each checked as an upload is
    (:func:`amsim.mavlink.mission_items.validate_items`). Raises :class:`StoreFileError`."""
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise StoreFileError(f"{source}: not valid JSON: {exc}") from None
    _check_header(data, MISSIONS_FORMAT, source)
    unknown = sorted(set(data) - {"format", "version", *LIST_NAMES.values()})
    if unknown:
        raise StoreFileError(f"{source}: unknown key {', '.join(unknown)}")
    out: dict[int, tuple[MissionItem, ...]] = {}
    for mission_type, key in LIST_NAMES.items():
        raw = data.get(key, [])
        if not isinstance(raw, list):
            raise StoreFileError(f"{source}: {key} is not a list")
        items = tuple(_item_from_dict(d, f"{source}: {key}[{i}]") for i, d in enumerate(raw))
        for i, item in enumerate(items):
            if item.seq != i or item.mission_type != mission_type:
                raise StoreFileError(f"{source}: {key}[{i}]: seq {item.seq} / mission_type "
                                     f"{item.mission_type}, expected {i} / {mission_type}")
        result, _, reason = validate_items(items, mission_type)
        if result != mavlink.MAV_MISSION_ACCEPTED:
            raise StoreFileError(f"{source}: {key}: {reason}")
        out[mission_type] = items
    return out


# -------------------------------------------------------------------------------- params.toml
def params_text(values: Mapping[str, float]) -> str:
    """``params.toml``: format, version and a flat ``[params]`` table of MAVLink names, in
    the order of :func:`amsim.params.flatten` (values as ``repr``, read back exactly)."""
    order = {name: i for i, name in enumerate(flatten(Params()))}
    lines = ["# amsim state store: parameters set by PARAM_SET that differ from the defaults and",
             "# --params FILE (they override both at start; amsim run --wipe clears them)",
             f'format = "{PARAMS_FORMAT}"', f"version = {FORMAT_VERSION}", "", "[params]"]
    lines += [f"{name} = {float(values[name])!r}" for name in sorted(values, key=order.__getitem__)]
    return "\n".join(lines) + "\n"


def parse_params(text: str, source: str = PARAMS_FILE) -> dict[str, float]:
    """``{NAME: value}`` of a ``params.toml`` text, every name known and every value in its
    range. Raises :class:`StoreFileError`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StoreFileError(f"{source}: not valid TOML: {exc}") from None
    _check_header(data, PARAMS_FORMAT, source)
    unknown = sorted(set(data) - {"format", "version", "params"})
    table = data.get("params", {})
    if unknown or not isinstance(table, dict):
        raise StoreFileError(f"{source}: " + (f"unknown key {', '.join(unknown)}" if unknown
                                              else "[params] is not a table"))
    out: dict[str, float] = {}
    for name, v in table.items():
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise StoreFileError(f"{source}: [params] {name}: {v!r} is not a number")
        try:
            out[name] = check_value(name, v)
        except ParamsError as exc:
            raise StoreFileError(f"{source}: [params] {exc}") from None
    return out


def changed_values(params: Params, base: Params) -> dict[str, float]:
    """The parameters of ``params`` that differ from ``base`` as MAVLink carries them
    (float32: a GCS setting AIR_MASS to 3.9 sends float32(3.9), which is the default)."""
    b = flatten(base)
    return {n: v for n, v in flatten(params).items() if np.float32(v) != np.float32(b[n])}


# ------------------------------------------------------------------------------------ store
@dataclass(frozen=True)
class StoredState:
    """What :meth:`StateStore.load` found.

    Attributes
    ----------
    lists : dict
        MAV_MISSION_TYPE -> items, for MISSION, FENCE and RALLY (empty when nothing stored).
    params : dict
        ``{NAME: value}`` to set over the base.
    problems : tuple of str
        One line per file that was moved aside (not ours, newer, or corrupt).
    """

    lists: dict[int, tuple[MissionItem, ...]] = field(
        default_factory=lambda: {t: () for t in LIST_NAMES})
    params: dict[str, float] = field(default_factory=dict)
    problems: tuple[str, ...] = ()

    @property
    def empty(self) -> bool:
        return not self.params and not any(self.lists.values())

    def summary(self) -> str:
        """``mission 12 items, fence 5 items, rally none, 2 parameters (AIR_MASS=4.1, ...)``."""
        parts = [f"{key} {len(self.lists[t])} items" if self.lists[t] else f"{key} none"
                 for t, key in LIST_NAMES.items()]
        if self.params:
            shown = [f"{n}={v:g}" for n, v in list(self.params.items())[:4]]
            more = len(self.params) - len(shown)
            parts.append(f"{len(self.params)} parameter{'s' if len(self.params) > 1 else ''} "
                         f"({', '.join(shown)}{f', +{more} more' if more else ''})")
        else:
            parts.append("no parameters")
        return ", ".join(parts)


class StateStore:
    """The state store of one system id: ``root/sysid-N/``.

    Parameters
    ----------
    root : Path
        The store's root (``--state DIR``).
    system_id : int
        The vehicle's MAVLink system id.
    base : Params
        The parameters without the store (defaults + ``--params`` file): the store keeps
        what differs from them (:func:`changed_values`).

    Attributes
    ----------
    params : dict
        ``{NAME: value}`` as stored now (the file's content).
    failed_writes : int
        Writes that failed (each answered as not accepted).
    """

    def __init__(self, root: Path, system_id: int, base: Params | None = None) -> None:
        self.root = Path(root)
        self.system_id = system_id
        self.folder = self.root / f"sysid-{system_id}"
        self.base = base if base is not None else Params()
        self.params: dict[str, float] = {}
        self.failed_writes = 0
        self._lock_fd: int | None = None

    # ------------------------------------------------------------------ life cycle
    def open(self, wipe: bool = False) -> None:
        """Create the folder, take its lock, remove temporary files a killed process left;
        with ``wipe`` remove the stored files. Raises :class:`StoreError`."""
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.folder, os.O_RDONLY | os.O_DIRECTORY)
        except OSError as exc:
            raise StoreError(f"state store {self.folder}: cannot create: {exc.strerror or exc} "
                             "(choose another with --state DIR, or --state off)") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise StoreError(f"state store {self.folder} is in use by another amsim process "
                             "(give each vehicle its own --sysid or --state DIR)") from None
        self._lock_fd = fd
        try:
            for name in (MISSIONS_FILE, PARAMS_FILE):  # write_atomic's names: .NAME.XXXXXXXX.tmp
                for stale in self.folder.glob(f".{name}.*{_TEMP_SUFFIX}"):
                    stale.unlink()
            if wipe:
                for name in (MISSIONS_FILE, PARAMS_FILE):
                    (self.folder / name).unlink(missing_ok=True)
                _fsync_dir(self.folder)
        except OSError as exc:
            self.close()
            raise StoreError(f"state store {self.folder}: {exc.strerror or exc}") from None

    def close(self) -> None:
        """Release the lock (a killed process releases it too)."""
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    # ----------------------------------------------------------------------- load
    def load(self) -> StoredState:
        """Read the stored files; a bad one is moved aside and that part starts empty.

        Safe to call again (a reboot, MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, will call it)."""
        problems: list[str] = []
        lists = self._read(MISSIONS_FILE, parse_missions, problems, "mission, fence and rally start empty")
        params = self._read(PARAMS_FILE, parse_params, problems,
                            "parameters start from the defaults and --params")
        self.params = dict(params or {})
        return StoredState(lists or {t: () for t in LIST_NAMES}, dict(self.params), tuple(problems))

    def _read(self, name: str, parse, problems: list[str], consequence: str):
        path = self.folder / name
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError) as exc:
            text, error = None, StoreFileError(f"{path}: cannot read: {exc}")
        if text is not None:
            try:
                return parse(text, str(path))
            except StoreFileError as exc:
                error = exc
        aside = path.with_name(f"{name}.corrupt-{time.strftime('%Y%m%dT%H%M%S')}")
        n = 1
        while aside.exists():
            n += 1
            aside = aside.with_name(f"{name}.corrupt-{time.strftime('%Y%m%dT%H%M%S')}-{n}")
        try:
            path.rename(aside)
            kept = f"moved aside to {aside.name}"
        except OSError as exc:
            kept = f"left in place ({exc.strerror or exc})"
        problems.append(f"{error}; {kept}; {consequence}")
        return None

    # ---------------------------------------------------------------------- write
    def save_missions(self, lists: Mapping[int, Sequence[MissionItem]]) -> str | None:
        """Make the three lists durable; None when done, else why not (the file is unchanged)."""
        return self._write(MISSIONS_FILE, missions_text(lists))

    def save_params(self, params: Params) -> str | None:
        """Store what of ``params`` differs from the base; None when durable, else why not."""
        values = changed_values(params, self.base)
        if values == self.params:
            return None
        error = self._write(PARAMS_FILE, params_text(values))
        if error is None:
            self.params = values
        return error

    def rebase(self, base: Params, params: Params) -> str | None:
        """A new base (the ``--params`` file was read or written): store what of ``params``
        differs from it. None when durable, else why not (then nothing changed)."""
        old = self.base
        self.base = base
        error = self.save_params(params)
        if error is not None:
            self.base = old
        return error

    def _write(self, name: str, text: str) -> str | None:
        try:
            write_atomic(self.folder / name, text)
        except OSError as exc:
            self.failed_writes += 1
            return f"{name}: {exc.strerror or exc}"
        return None

    def describe(self) -> str:
        return f"state store {self.folder}"


def preflight_storage(action: float, vehicle: Vehicle, params_path: Path | None,
                      store: StateStore | None) -> Outcome:
    """MAV_CMD_PREFLIGHT_STORAGE on the ``--params`` file: param1 1 writes every parameter to
    it, 0 reads it over the live ones. With a state store the file becomes the new base, so
    a restart comes back with what is live now (the store keeps only what differs)."""
    if not math.isfinite(action):
        return Outcome(Result.DENIED, "param1 must be 0 (read) or 1 (write)")
    if params_path is None:
        vehicle.say("No --params file to save to", Severity.WARNING)
        return Outcome(Result.FAILED, "no parameter file")
    if round(action) == 1:  # write
        try:
            write_atomic(params_path, dump_toml(vehicle.params))
        except OSError as exc:
            vehicle.say(f"Cannot write {params_path.name}: {exc.strerror}", Severity.ERROR)
            return Outcome(Result.FAILED, str(exc))
        if store is not None:  # the file holds every live value now: nothing differs
            store.rebase(vehicle.params, vehicle.params)
        vehicle.say(f"Parameters saved to {params_path.name}")
        return Outcome(Result.ACCEPTED)
    if round(action) == 0:  # read
        try:
            params = load_toml(params_path, vehicle.params)
            base = load_toml(params_path) if store is not None else params
        except ParamsError as exc:
            vehicle.say(str(exc), Severity.WARNING)
            return Outcome(Result.FAILED, str(exc))
        error = None if store is None else store.rebase(base, params)
        if error is not None:
            vehicle.say(f"Not stored: {error}", Severity.ERROR)
            return Outcome(Result.FAILED, error)
        vehicle.set_params(params)
        return Outcome(Result.ACCEPTED)
    return Outcome(Result.UNSUPPORTED)

