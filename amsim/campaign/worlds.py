"""The worlds of a campaign: a world file (or the shipped default) with the run's world values
(``wind.speed_m_s`` ...) put over it, checked by the world's own reader, and written back as a
world file (JSON, which ``amsim run --world`` reads) for the replay of one run."""

from __future__ import annotations

import json
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from amsim.campaign.spec import DEFAULT_WORLD, SpecError, is_world_key
from amsim.geo import Home
from amsim.world import World, WorldError, default_world_path, world_from_mapping

__all__ = ["WorldBuilder", "world_path"]


def world_path(world: str) -> Path:
    """The file of a spec's world (``"default"``: the shipped default world)."""
    return default_world_path() if world == DEFAULT_WORLD else Path(world)


def _read(path: Path) -> dict[str, Any]:
    text = path.read_text(encoding="utf-8")
    return tomllib.loads(text) if path.suffix.lower() == ".toml" else json.loads(text)


class WorldBuilder:
    """Worlds by (file, values), built once each; the home is the default (``amsim run``'s)."""

    def __init__(self, home: Home | None = None) -> None:
        self.home = home or Home()
        self._files: dict[str, dict[str, Any]] = {}
        self._built: dict[tuple[str, tuple[tuple[str, float], ...]], World] = {}

    def mapping(self, world: str, values: Mapping[str, float]) -> dict[str, Any]:
        """The world file's content with ``values`` (``SECTION.KEY``) over it; GeoJSON files
        named by absolute path, so the mapping can be written anywhere."""
        path = world_path(world)
        if world not in self._files:
            try:
                self._files[world] = _read(path)
            except (OSError, ValueError) as exc:
                raise SpecError(f"{path}: cannot read the world: {exc}") from None
        data = json.loads(json.dumps(self._files[world]))  # a deep copy of plain data
        for key, v in values.items():
            section, name = key.split(".", 1)
            table = data.setdefault(section, {})
            if isinstance(table, dict):
                table[name] = v
        water = data.get("water", [])
        for entry in water if isinstance(water, list) else [water]:
            if isinstance(entry, dict) and isinstance(entry.get("geojson"), str):
                entry["geojson"] = str((path.parent / entry["geojson"]).resolve())
        return data

    def build(self, world: str, values: Mapping[str, float]) -> World:
        """The world with the world values among ``values`` (others ignored)."""
        own = tuple(sorted((k, v) for k, v in values.items() if is_world_key(k)))
        key = (world, own)
        if key not in self._built:
            path = world_path(world)
            try:
                self._built[key] = world_from_mapping(self.mapping(world, dict(own)), self.home,
                                                      source=str(path), base_dir=path.parent,
                                                      name=path.name)
            except WorldError as exc:
                raise SpecError(f"{exc} (with {', '.join(f'{k} = {v:g}' for k, v in own)})") from None
        return self._built[key]

    def write(self, world: str, values: Mapping[str, float], path: Path) -> Path:
        """Write the run's world as a JSON world file (``amsim run --world PATH``)."""
        own = {k: v for k, v in values.items() if is_world_key(k)}
        path.write_text(json.dumps(self.mapping(world, own), indent=1) + "\n", encoding="utf-8")
        return path
