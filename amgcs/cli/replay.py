"""``amgcs replay FILE.tlog``: a recorded flight into Rerun."""

from __future__ import annotations

import click

from amgcs.cli.app import main
from amgcs.cli.viewing import linger, opened_viewer, remember_world, viewer_options
from amgcs.link import iter_tlog
from amgcs.telemetry import Fleet, StatusTextJoiner, whole_texts

__all__ = ["replay"]


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--save", "save", metavar="FILE.rrd", default=None, type=click.Path(dir_okay=False),
              help="write a Rerun .rrd file")
@click.option("--spawn", is_flag=True, help="start the Rerun viewer")
@click.option("--web", is_flag=True, help="serve the Rerun web viewer (prints its URL; Ctrl-C stops)")
@click.option("--world", metavar="FILE", default=None, expose_value=False, callback=remember_world,
              help="world file whose lakes the 3D view draws (default: amsim's default world; 'none')")
def replay(file: str, save: str | None, spawn: bool, web: bool) -> None:
    """Feed a recorded FILE.tlog into Rerun."""
    opts = viewer_options(spawn, web, save, None, default=True)
    count = 0
    with opened_viewer(opts) as viewer:
        joiner = StatusTextJoiner()  # long STATUSTEXTs shown whole, as in watch
        fleet = Fleet()
        for msg in iter_tlog(file):
            for whole in whole_texts(msg, joiner):
                state = fleet.feed(whole)
                if state is not None:
                    viewer.log_state(state, whole.get_type())
            count += 1
        click.echo(f"replayed {count} messages from {file}" + (f" into {save}" if save else ""))
        linger(opts, always=True)
