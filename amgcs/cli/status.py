"""``amgcs status`` and ``amgcs watch``: the status screen, once or live; for a fleet
(``--connect`` repeated, ``--count``, or ``--fleet``) the fleet table, a line per vehicle."""

from __future__ import annotations

import contextlib
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import click

from amgcs.cli.app import SILENCE_S, clean, echo_json, main, settle, signing_key, vehicle
from amgcs.cli.viewing import feed_viewer, opened_viewer, plan_option, rerun_options, viewer_options
from amgcs.link.connection import Link
from amgcs.link.group import LinkGroup, expand_urls
from amgcs.telemetry import format_status
from amgcs.telemetry.fleet_table import FleetRow, format_fleet, short_link

__all__ = ["status", "watch"]

_STATUS_KINDS = {"HEARTBEAT", "GLOBAL_POSITION_INT", "SYS_STATUS", "BATTERY_STATUS", "GPS_RAW_INT",
                 "MISSION_CURRENT", "EXTENDED_SYS_STATE"}
_FLEET_KINDS = {"HEARTBEAT", "SYS_STATUS", "GLOBAL_POSITION_INT", "MISSION_CURRENT"}


def _fleet_options(func: Any) -> Any:
    func = click.option("--count", "count", type=click.IntRange(1, 5000), default=1, show_default=True,
                        help="follow each --connect URL and its COUNT-1 successors 10 ports up (the "
                             "vehicles of amsim run --count); implies --fleet")(func)
    func = click.option("--fleet", "fleet", is_flag=True,
                        help="the fleet table (a line per vehicle), also for one link")(func)
    return func


def _fleet_urls(ctx: click.Context, fleet: bool, count: int) -> list[str] | None:
    """The links of a fleet view, or None for the one-vehicle screen."""
    urls = ctx.find_root().obj.get("urls") or [ctx.find_root().obj["url"]]
    if not fleet and count <= 1 and len(urls) <= 1:
        return None
    return expand_urls(urls, count)


def tlog_paths(tlog: str, count: int) -> list[Path]:
    """A fleet's ``--tlog FILE``: one file per link, ``FILE``'s stem + ``-link<K>`` (K from 1),
    so that a sysid of one network is never mixed with the same sysid of another."""
    path = Path(tlog)
    suffix = path.suffix or ".tlog"
    return [path.with_name(f"{path.stem}-link{k + 1}{suffix}") for k in range(count)]


@contextlib.contextmanager
def _group(ctx: click.Context, urls: list[str], tlog: str | None = None) -> Iterator[LinkGroup]:
    o = ctx.find_root().obj
    key = signing_key(ctx)
    tlogs: list[Path | None] = list(tlog_paths(tlog, len(urls))) if tlog else [None] * len(urls)
    links = [Link(u, o["sysid"], o["timeout_s"], tlog=t, signing_key=key)
             for u, t in zip(urls, tlogs, strict=True)]
    group = LinkGroup(links)
    try:
        group.open(o["timeout_s"])
        yield group
    finally:
        group.close()


def _rows(group: LinkGroup) -> list[FleetRow]:
    now = group.now()
    rows = []
    for _, link, state in group.vehicles():
        heard = link.systems.get(state.sysid)
        rows.append(FleetRow(short_link(link.url), state, None if heard is None else now - heard))
    return rows


def _table(group: LinkGroup, max_lines: int | None = None) -> list[str]:
    lines = format_fleet(_rows(group), links=len(group.links), max_lines=max_lines,
                         waiting=[short_link(link.url) for link in group.silent()])
    if group.lost:
        names = ", ".join(short_link(url) for url in list(group.lost)[:4])
        lines.append(f"lost {len(group.lost)} links: {names}{', ...' if len(group.lost) > 4 else ''}"[:80])
    return lines


def _settle_fleet(group: LinkGroup, max_s: float = 3.0) -> None:
    """Pump until every vehicle heard has sent each of :data:`_FLEET_KINDS` (or ``max_s``)."""
    seen: dict[tuple[int, int], set[str]] = {}

    def note(k: int, link: Link, msg: Any) -> None:
        seen.setdefault((k, msg.get_srcSystem()), set()).add(msg.get_type())

    group.add_listener(note)
    end = group.now() + max_s
    while group.now() < end:
        group.pump(0.1)
        keys = {(k, s.sysid) for k, _, s in group.vehicles()}
        if keys and all(seen.get(key, set()) >= _FLEET_KINDS for key in keys) and not group.silent():
            return


@main.command()
@click.option("--json", "as_json", is_flag=True, help="print the state as JSON")
@_fleet_options
@click.pass_context
def status(ctx: click.Context, as_json: bool, fleet: bool, count: int) -> None:
    """One screen of what matters: mode, environment, armed, position, battery, GPS, mission
    (several links or --fleet: a line per vehicle)."""
    urls = _fleet_urls(ctx, fleet, count)
    if urls is not None:
        with _group(ctx, urls) as group:
            _settle_fleet(group)
            if as_json:
                echo_json(clean([{"link": link.url, **state.to_dict()}
                                 for _, link, state in group.vehicles()]))
            else:
                for line in _table(group):
                    click.echo(line)
        return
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
              help="record every received frame to a .tlog (several links: one file each, FILE's "
                   "name + -link1, -link2, ...)")
@click.option("--interval", "interval_s", type=click.FloatRange(min=0.05), default=1.0, show_default=True,
              help="seconds between screen updates")
@click.option("--duration", "duration_s", type=click.FloatRange(min=0.0), default=None,
              help="stop after this many seconds (default: until Ctrl-C)")
@_fleet_options
@click.pass_context
def watch(ctx: click.Context, rerun: bool, spawn: bool, web: bool, save: str | None,
          connect_rerun: str | None, tlog: str | None, interval_s: float, duration_s: float | None,
          fleet: bool, count: int) -> None:
    """Keep the status screen live in the terminal (Ctrl-C stops); with several links (or
    --fleet) the fleet table, and every vehicle in the Rerun view."""
    wants = rerun or spawn or web or bool(save) or bool(connect_rerun)
    opts = viewer_options(spawn, web, save, connect_rerun, default=wants) if wants else None
    urls = _fleet_urls(ctx, fleet, count)
    if urls is not None:
        with opened_viewer(opts) as viewer, _group(ctx, urls, tlog) as group:
            _watch_fleet(group, viewer, interval_s, duration_s)
            if tlog:
                paths = tlog_paths(tlog, len(urls))
                frames = sum(link.tlog.frames for link in group.links if link.tlog is not None)
                click.echo(f"recorded {frames} frames to {len(paths)} files, one per link: {paths[0]}"
                           + (f" … {paths[-1]}" if len(paths) > 1 else ""), err=True)
        return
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
                _show(lines, tty)
        except KeyboardInterrupt:
            pass
        if tlog:
            click.echo(f"recorded {client.tlog.frames if client.tlog else 0} frames to {tlog}", err=True)


def _show(lines: list[str], tty: bool) -> None:
    if tty:
        click.echo("\x1b[H\x1b[2J" + "\n".join(lines), nl=True)
    else:
        click.echo("\n".join(lines) + "\n")


def _feed_fleet_viewer(group: LinkGroup, viewer: Any) -> None:
    """Every vehicle of every link into the view, one entity tree each: a sysid is
    ``world/vehicles/<sysid>`` for the first link that has it; the same sysid on another link
    (another MAVLink network, docs/swarms.md) is ``<sysid>-link<K>`` (K: that link's place in
    the ``--connect`` list, from 1), said once."""
    if viewer is None:
        return
    names: dict[tuple[int, int], str] = {}

    def draw(k: int, link: Link, msg: Any) -> None:
        sysid = msg.get_srcSystem()
        state = link.fleet.get(sysid)
        if state is None:
            return
        name = names.get((k, sysid))
        if name is None:  # the first link with this sysid among those heard (open() heard them all)
            first = min((j for j, other in enumerate(group.links) if sysid in other.fleet.sysids), default=k)
            first = min(first, k)
            name = names[(k, sysid)] = str(sysid) if first == k else f"{sysid}-link{k + 1}"
            if first != k:
                click.echo(f"view: system {sysid} on {link.url} is drawn as {name} (system {sysid} of "
                           f"{group.links[first].url} is {sysid}: another MAVLink network)", err=True)
        viewer.log_state(state, msg.get_type(), name)

    group.add_listener(draw)


def _watch_fleet(group: LinkGroup, viewer: Any, interval_s: float, duration_s: float | None) -> None:
    _feed_fleet_viewer(group, viewer)
    tty = sys.stdout.isatty()
    end = None if duration_s is None else group.now() + duration_s
    try:
        while end is None or group.now() < end:
            group.pump(interval_s if end is None else max(0.0, min(interval_s, end - group.now())))
            group.check_alive(SILENCE_S)
            height = shutil.get_terminal_size((80, 50)).lines - 1 if tty else None
            lines = _table(group, max_lines=height)
            if viewer is not None and getattr(viewer, "url", None):
                lines.append(f"web viewer: {viewer.url}")
            _show(lines, tty)
    except KeyboardInterrupt:
        pass
