"""Reading a Rerun recording back with Rerun's own API (``rerun.chunk.RrdReader``; the
installed rerun-sdk has no ``rerun.dataframe``), shared by the recording tests."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
from rerun.chunk import Chunk, RrdReader

from amsim import viz_blueprint as vb


def chunks_by_entity(path: Path) -> dict[str, list[Chunk]]:
    """Every chunk of the recording at ``path``, by entity path (without the leading /)."""
    by_entity: dict[str, list[Chunk]] = defaultdict(list)
    for chunk in RrdReader(path).stream().to_chunks():
        by_entity[chunk.entity_path.lstrip("/")].append(chunk)
    return by_entity


def temporal_rows(chunks: list[Chunk], component: str) -> tuple[np.ndarray, list]:
    """``(sim_time in ns, rows)`` of a temporal component, time-sorted; each row is the
    list of its instances."""
    times, rows = [], []
    for c in chunks:
        if c.is_static:
            continue
        batch = c.to_record_batch()
        if component not in batch.schema.names:
            continue
        times.append(batch.column(vb.TIMELINE).cast(pa.int64()).to_numpy())
        rows += batch.column(component).to_pylist()
    t = np.concatenate(times) if times else np.zeros(0, dtype=np.int64)
    order = np.argsort(t, kind="stable")
    return t[order], [rows[i] for i in order]


def static_rows(chunks: list[Chunk], component: str) -> list:
    """The static rows (each a list of instances) of one component."""
    rows = []
    for c in chunks:
        batch = c.to_record_batch()
        if c.is_static and component in batch.schema.names:
            rows += batch.column(component).to_pylist()
    return rows
