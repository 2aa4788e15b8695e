"""The Rerun options shared by ``watch``, ``fly`` and ``replay``, and the viewer they open."""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

import click

from amgcs.link import Client

__all__ = ["feed_viewer", "linger", "live_view", "opened_viewer", "plan_option", "remember_world",
           "rerun_options", "viewer_options"]


def live_view() -> Any:
    """amgcs.view (Rerun), imported only when a viewer is asked for; None if absent."""
    try:
        from amgcs import view
    except ImportError:  # pragma: no cover - depends on the install
        return None
    return view


def viewer_options(spawn: bool, web: bool, save: str | None, connect_rerun: str | None,
                    default: bool) -> Any:
    """ViewerOptions for the chosen options, or None when no viewer is asked for."""
    chosen = sum(bool(x) for x in (spawn, web, save, connect_rerun))  # any combination
    if chosen == 0 and not default:
        return None
    if chosen == 0:
        has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
        spawn, web = has_display, not has_display
    live = live_view()
    if live is None:
        raise click.ClickException("the Rerun live view (amgcs.view) is not available in this install")
    return live.ViewerOptions(spawn=spawn, web=web, save_path=save, connect_url=connect_rerun)


@contextlib.contextmanager
def opened_viewer(opts: Any) -> Iterator[Any]:
    if opts is None:
        yield None
        return
    world = world_to_draw()
    viewer = live_view().open_viewer(opts)
    if getattr(viewer, "url", None):
        click.echo(f"web viewer: {viewer.url}", err=True)
    if world is not None:
        viewer.log_world(world)
    ctx = click.get_current_context(silent=True)
    plan_file = ctx.meta.get("amgcs.plan") if ctx is not None else None
    if plan_file is not None:
        from amgcs.planner.plan_file import read_legs

        viewer.log_plan_legs(read_legs(plan_file))
    try:
        yield viewer
    finally:
        viewer.close()


def linger(opts: Any, always: bool = False) -> None:
    """Keep a web viewer served until Ctrl-C (for ``fly`` only when run from a terminal)."""
    if opts is None or not opts.web or not (always or sys.stdin.isatty()):
        return
    click.echo("the web viewer stays up; Ctrl-C ends", err=True)
    with contextlib.suppress(KeyboardInterrupt):
        while True:
            time.sleep(1.0)


def feed_viewer(client: Client, viewer: Any) -> None:
    """Every vehicle the link hears into the view, as its state after each message."""
    if viewer is None:
        return

    def draw(msg: Any) -> None:
        state = client.fleet.get(msg.get_srcSystem())
        if state is not None:
            viewer.log_state(state, msg.get_type())

    client.listeners.append(draw)


def world_to_draw() -> Any:
    """The world whose water bodies the 3D view draws: ``--world FILE``, else amsim's
    default world (``--world none`` draws none)."""
    ctx = click.get_current_context(silent=True)
    choice = ctx.meta.get("amgcs.world") if ctx is not None else None
    if choice is not None and str(choice).lower() == "none":
        return None
    from amsim.geo import Home
    from amsim.world import WorldError, default_world, load_world

    try:
        return default_world(Home()) if choice is None else load_world(choice, Home())
    except (WorldError, OSError) as exc:
        raise click.ClickException(str(exc)) from None


def remember_world(ctx: click.Context, _param: click.Parameter, value: str | None) -> None:
    if value is not None:
        ctx.meta["amgcs.world"] = value


def plan_option(func: Callable[..., Any]) -> Callable[..., Any]:
    """``--plan FILE.plan``: the view also draws the legs ``amgcs plan`` recorded in it."""

    def remember(ctx: click.Context, _param: click.Parameter, value: str | None) -> None:
        if value is not None:
            ctx.meta["amgcs.plan"] = value

    return click.option("--plan", "plan_file", metavar="FILE.plan", default=None, expose_value=False,
                        callback=remember, type=click.Path(dir_okay=False, exists=True),
                        help="draw the legs amgcs plan recorded in FILE.plan, coloured by environment"
                        )(func)


def rerun_options(func: Callable[..., Any]) -> Callable[..., Any]:
    func = click.option("--world", metavar="FILE", default=None, expose_value=False,
                        callback=remember_world,
                        help="world file whose lakes the 3D view draws (default: amsim's default "
                             "world; 'none' for none)")(func)
    func = click.option("--connect-rerun", metavar="URL", default=None,
                        help="stream to a running Rerun viewer (e.g. rerun+http://127.0.0.1:9876/proxy)")(func)
    func = click.option("--save", "save", metavar="FILE.rrd", default=None,
                        type=click.Path(dir_okay=False), help="record to a Rerun .rrd file")(func)
    func = click.option("--web", is_flag=True, help="serve the Rerun web viewer (prints its URL)")(func)
    func = click.option("--spawn", is_flag=True, help="start the Rerun viewer")(func)
    return func
