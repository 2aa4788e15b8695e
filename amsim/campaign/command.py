"""``amsim campaign SPEC.toml --out DIR``: the command (``docs/campaigns.md``).

Imports only click at load time: ``amsim --help`` stays fast; Dask, pyarrow and matplotlib
are loaded when a campaign runs.
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import click

__all__ = ["campaign"]


class _Meter:
    """Progress on stderr: rows done of all, the rate of this call, the time left (wall clock:
    what a person waits; nothing is decided on it)."""

    def __init__(self) -> None:
        self.started = time.monotonic()
        self.last = -1.0

    def __call__(self, p) -> None:
        now = time.monotonic()
        if p.done < p.total and p.new and now - self.last < 0.5:
            return
        self.last = now
        elapsed = now - self.started
        rate = p.new / elapsed if p.new and elapsed > 0 else 0.0
        eta = f", ETA {(p.total - p.done) / rate:.0f} s" if rate > 0 and p.done < p.total else ""
        click.echo(f"campaign: {p.done}/{p.total} runs, {rate:.2f} runs/s{eta}", err=True)


def _interrupt_as_keyboard(signum, frame) -> None:  # SIGTERM (and SIGINT) stop like Ctrl-C
    raise KeyboardInterrupt


@click.command()
@click.argument("spec_path", metavar="SPEC.toml", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", "out", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="folder for rows/, results.parquet, results.csv, report.html (a rerun resumes)")
@click.option("--workers", type=click.IntRange(1, 1024), default=None,
              help="local worker processes (a Dask LocalCluster) [default: every core]")
@click.option("--scheduler", default=None, metavar="tcp://HOST:PORT",
              help="send the runs to this existing Dask distributed cluster instead")
@click.option("--runs", "runs", type=click.IntRange(min=1), default=None,
              help="only the spec's first N runs (a smoke test)")
@click.option("--no-report", is_flag=True, default=False, help="write the results, not report.html")
def campaign(spec_path: Path, out: Path, workers: int | None, scheduler: str | None,
             runs: int | None, no_report: bool) -> None:
    """Run a campaign: many seeded headless missions and sweeps (DESIGN §11).

    One row per run in DIR/results.parquet and DIR/results.csv (sorted by run id: the same
    on any number of workers), DIR/report.html. Ctrl-C keeps the finished rows; the same
    command again resumes."""
    from amsim.campaign.execute import Campaign, connect
    from amsim.campaign.spec import SpecError, load_spec

    if workers is not None and scheduler is not None:
        raise click.ClickException("give --workers or --scheduler, not both")
    try:
        spec = load_spec(spec_path)
        camp = Campaign(spec, out, runs)
        camp.prepare()
        todo = len(camp.pending())
        where = f"scheduler {scheduler}" if scheduler else f"{workers or 'all'} local workers"
        click.echo(f"campaign: {spec.name}: {len(camp.runs)} runs ({len(camp.runs) - todo} done "
                   f"before), {where}", err=True)
        client, cluster = connect(workers, scheduler) if todo else (None, None)
    except SpecError as exc:
        raise click.ClickException(str(exc)) from None
    stopped = False
    # SIGTERM stops like Ctrl-C; SIGINT too even where it came in ignored (a script's background
    # job: `kill -INT` still stops the campaign cleanly, as it stops `amsim run`)
    previous = {sig: signal.signal(sig, _interrupt_as_keyboard) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        if client is not None:
            camp.execute(client, _Meter())
    except KeyboardInterrupt:
        stopped = True
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    rows = camp.write_results()
    click.echo(f"campaign: {len(rows)} rows in {out / 'results.parquet'} and {out / 'results.csv'}", err=True)
    if stopped:
        click.echo(f"campaign: stopped: {len(rows)} of {len(camp.runs)} rows kept; the same command "
                   f"resumes", err=True)
        sys.exit(130)
    if not no_report:
        from amsim.campaign.report import write_report

        click.echo(f"campaign: report {write_report(camp, rows)}", err=True)
