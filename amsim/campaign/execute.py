"""A campaign carried out: its runs sent to Dask (a local cluster of worker processes, or an
existing cluster by its scheduler's address), each finished row written at once to
``DIR/rows/NNNNNN.json`` (so a stop keeps it and a rerun skips it), then every row gathered,
sorted by run id, into ``DIR/results.parquet`` and ``DIR/results.csv``.

The main process reads the files (plan, worlds) and sends objects; workers read nothing.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from amsim import mission_files
from amsim.campaign.run import ENVIRONMENTS, RunTask, run_one
from amsim.campaign.spec import CampaignSpec, Run, SpecError, expand
from amsim.campaign.worlds import WorldBuilder, world_path
from amsim.geo import Home

__all__ = ["MEASURED", "Campaign", "Progress", "connect", "read_rows"]

#: the measured columns of a row, in order (after run, seed, world and the values set)
MEASURED = ("outcome", "reason", "sim_time_s",
            *(f"{q}_{env}_{u}" for env in ENVIRONMENTS for q, u in
              (("distance", "m"), ("energy", "wh"), ("time", "s"))),
            "energy_wh", "distance_m", "legs", "battery_left_pct",
            *(f"max_track_error_{env}_m" for env in ENVIRONMENTS), "max_track_error_m",
            "touchdowns", "touchdown_max_m_s", "touchdown_ground_max_m_s", "touchdown_water_max_m_s",
            "items_reached", "items_total", "failures_injected")


@dataclass(frozen=True)
class Progress:
    """Where a campaign is: rows done (of ``total``), how many this call, the last row."""

    done: int
    total: int
    new: int
    row: dict[str, Any] | None


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def read_rows(out: Path) -> list[dict[str, Any]]:
    """Every finished row in ``out/rows``, sorted by run id."""
    rows = [json.loads(p.read_text(encoding="utf-8")) for p in sorted((out / "rows").glob("*.json"))]
    return sorted(rows, key=lambda r: r["run"])


class Campaign:
    """One spec's runs and the folder they go to.

    Parameters
    ----------
    spec : CampaignSpec
    out : Path
        ``DIR``: ``rows/``, ``campaign.json`` (the spec's fingerprint: a folder holds one
        campaign), ``results.parquet``, ``results.csv``.
    runs : int, optional
        Only the spec's first ``runs`` runs (a smoke test).
    """

    def __init__(self, spec: CampaignSpec, out: Path, runs: int | None = None) -> None:
        self.spec = spec
        self.out = Path(out)
        self.runs = expand(spec, runs)
        self.worlds = WorldBuilder(None if spec.home is None else Home.parse(spec.home))
        self.fingerprint = self._fingerprint()

    def _fingerprint(self) -> str:
        spec = self.spec
        mission = "" if spec.mission is None else spec.mission.read_text(encoding="utf-8")
        failures = [(f.number, f.unit.name, f.kind.name, f.trigger) for f in spec.failures]
        text = json.dumps([spec.name, mission,
                           [world_path(w).read_text(encoding="utf-8") for w in spec.worlds],
                           spec.seeds, spec.time_limit_s, spec.fixed, spec.grid, spec.random_ranges,
                           spec.random_samples, spec.random_seed, spec.home]
                          + ([spec.kind, spec.test, failures] if spec.test or failures else []))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def columns(self) -> list[str]:
        keys = [k for k, _ in self.spec.fixed] + list(self.spec.swept_keys)
        if self.spec.test is not None:
            from amsim.campaign.step import measured_columns

            return ["run", "seed", "world", *keys, *measured_columns(self.spec.test)]
        return ["run", "seed", "world", *keys, *MEASURED]

    def prepare(self) -> None:
        """Check every run's world (the world's reader on the values put over it), then make
        ``DIR`` (or check it holds this campaign's rows)."""
        try:
            for run in self.runs:
                self.worlds.build(run.world, run.value_map())
        except SpecError as exc:
            raise SpecError(f"{self.spec.source}: {exc}") from None
        rows = self.out / "rows"
        rows.mkdir(parents=True, exist_ok=True)
        stamp = self.out / "campaign.json"
        if stamp.exists():
            have = json.loads(stamp.read_text(encoding="utf-8")).get("fingerprint")
            if have != self.fingerprint:
                raise SpecError(f"{self.out}: holds the rows of another spec (or an edited one, or "
                                f"other mission or world files); use another --out")
        else:
            _write_atomic(stamp, json.dumps({"name": self.spec.name, "spec": str(self.spec.source),
                                             "fingerprint": self.fingerprint}, indent=1) + "\n")
        for tmp in rows.glob("*.tmp"):
            tmp.unlink()

    def _row_path(self, run: int) -> Path:
        return self.out / "rows" / f"{run:06d}.json"

    def pending(self) -> list[Run]:
        """The runs without a row yet."""
        return [r for r in self.runs if not self._row_path(r.run).exists()]

    def tasks(self, runs: Iterable[Run]) -> list[RunTask]:
        spec = self.spec
        plan = None if spec.mission is None else mission_files.load(spec.mission)
        return [RunTask(r, plan, self.worlds.build(r.world, r.value_map()), world_path(r.world).name,
                        spec.time_limit_s, spec.failures, spec.test) for r in runs]

    def save_row(self, row: dict[str, Any]) -> None:
        _write_atomic(self._row_path(row["run"]), json.dumps(row) + "\n")

    def execute(self, client: Any, on_progress: Callable[[Progress], None] | None = None) -> int:
        """Send the pending runs to a ``dask.distributed.Client``; each row is saved as it
        comes. Returns the rows done. A KeyboardInterrupt cancels what is left (the rows
        saved stay) and is raised again."""
        from dask.distributed import as_completed

        self.prepare()
        todo = self.pending()
        done = len(self.runs) - len(todo)
        if on_progress is not None:
            on_progress(Progress(done, len(self.runs), 0, None))
        if not todo:
            return done
        futures = client.map(run_one, self.tasks(todo), pure=False)
        new = 0
        try:
            for future in as_completed(futures):
                row = future.result()
                self.save_row(row)
                done, new = done + 1, new + 1
                if on_progress is not None:
                    on_progress(Progress(done, len(self.runs), new, row))
        finally:
            client.cancel([f for f in futures if not f.done()])
        return done

    def write_results(self) -> list[dict[str, Any]]:
        """``results.csv`` and ``results.parquet`` from every row saved (sorted by run id)."""
        rows = [r for r in read_rows(self.out) if r["run"] < len(self.runs)]
        cols = self.columns
        with (self.out / "results.csv").open("w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
            writer.writeheader()
            for row in rows:
                writer.writerow({k: _csv_value(row.get(k)) for k in cols})
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist([{k: row.get(k) for k in cols} for row in rows],
                                     schema=_schema(pa, cols, rows))
        pq.write_table(table, self.out / "results.parquet")
        return rows


def _csv_value(v: Any) -> Any:
    return repr(v) if isinstance(v, float) else v


def _schema(pa: Any, cols: list[str], rows: list[dict[str, Any]]) -> Any:
    """Column types: strings for the words, 64-bit integers for counts, doubles otherwise."""
    strings, ints = {"world", "outcome", "reason"}, {"run", "seed", "legs", "touchdowns",
                                                     "items_reached", "items_total", "failures_injected"}
    return pa.schema([(c, pa.string() if c in strings else pa.int64() if c in ints else pa.float64())
                      for c in cols])


def connect(workers: int | None, scheduler: str | None) -> tuple[Any, Any]:
    """A Dask client: on an existing cluster (``scheduler``'s address) or on a new local
    cluster of ``workers`` processes (default: every core), one thread each. Returns
    ``(client, cluster)``; cluster is None for an existing one."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise SpecError("campaigns run on Dask: pip install 'amsim[cluster]'") from None
    if scheduler is not None:
        try:
            return Client(scheduler, timeout="30s"), None
        except OSError as exc:
            raise SpecError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                           processes=True, dashboard_address=None, silence_logs=40)
    return Client(cluster), cluster
