"""``amgcs status`` and ``amgcs watch``: the status screen, once or live."""

from __future__ import annotations

import sys

import click

from amgcs.cli.app import SILENCE_S, clean, echo_json, main, settle, vehicle
from amgcs.cli.viewing import feed_viewer, opened_viewer, plan_option, rerun_options, viewer_options
from amgcs.telemetry import format_status

__all__ = ["status", "watch"]

_STATUS_KINDS = {"HEARTBEAT", "GLOBAL_POSITION_INT", "SYS_STATUS", "BATTERY_STATUS", "GPS_RAW_INT",
                 "MISSION_CURRENT", "EXTENDED_SYS_STATE"}


@main.command()
@click.option("--json", "as_json", is_flag=True, help="print the state as JSON")
@click.pass_context
def status(ctx: click.Context, as_json: bool) -> None:
    """One screen of what matters: mode, environment, armed, position, battery, GPS, mission."""
    with vehicle(ctx) as client:
        settle(client, _STATUS_KINDS)
        if as_json:
            data = client.state.to_dict()
            data["systems"] = sorted(client.systems)
            echo_json(clean(data))
        else:
            for line in format_status(client.state):
                click.echo(line)


@main.command()
@click.option("--rerun", "rerun", is_flag=True,
              help="also stream into Rerun (default --web without a display, --spawn with one)")
@rerun_options
@plan_option
@click.option("--tlog", metavar="FILE", type=click.Path(dir_okay=False), default=None,
              help="record every received frame to a .tlog")
@click.option("--interval", "interval_s", type=click.FloatRange(min=0.05), default=1.0, show_default=True,
              help="seconds between screen updates")
@click.option("--duration", "duration_s", type=click.FloatRange(min=0.0), default=None,
              help="stop after this many seconds (default: until Ctrl-C)")
@click.pass_context
def watch(ctx: click.Context, rerun: bool, spawn: bool, web: bool, save: str | None,
          connect_rerun: str | None, tlog: str | None, interval_s: float, duration_s: float | None) -> None:
    """Keep the status screen live in the terminal (Ctrl-C stops)."""
    wants = rerun or spawn or web or bool(save) or bool(connect_rerun)
    opts = viewer_options(spawn, web, save, connect_rerun, default=wants) if wants else None
    tty = sys.stdout.isatty()
    with opened_viewer(opts) as viewer, vehicle(ctx, tlog) as client:
        feed_viewer(client, viewer)
        end = None if duration_s is None else client.now() + duration_s
        try:
            while end is None or client.now() < end:
                wait = interval_s if end is None else max(0.0, min(interval_s, end - client.now()))
                client.pump(wait)
                client.check_alive(SILENCE_S)
                lines = format_status(client.state)
                if viewer is not None and getattr(viewer, "url", None):
                    lines.append(f"web viewer   {viewer.url}")
                if tty:
                    click.echo("\x1b[H\x1b[2J" + "\n".join(lines), nl=True)
                else:
                    click.echo("\n".join(lines) + "\n")
        except KeyboardInterrupt:
            pass
        if tlog:
            click.echo(f"recorded {client.tlog.frames if client.tlog else 0} frames to {tlog}", err=True)
