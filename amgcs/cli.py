"""``amgcs``: the ground station command line (DESIGN §5, docs/amgcs.md).

Every error a user can cause (no heartbeat, a refused command, a bad file, an unknown
mode) ends with a one-line ``Error: ...`` and exit status 1, never a traceback.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import re
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import click

from amgcs import missions as mf
from amgcs.flight import Flight, format_legs
from amgcs.link import (
    COMMAND_RETRIES,
    COMMAND_RETRY_S,
    DEFAULT_URL,
    PARAM_RETRIES,
    PARAM_RETRY_S,
    Client,
    GcsError,
    LinkLost,
    MissionRejected,
    ParamError,
    iter_tlog,
    mode_by_name,
)
from amgcs.link import mission_transfer as mt
from amgcs.telemetry import Fleet, StatusTextJoiner, format_status, whole_texts
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.signing import SigningKeyError, read_key

__all__ = ["main"]

FLY_TIMEOUT_S = 3600.0
SILENCE_S = 5.0
_USER_ERRORS: tuple[type[BaseException], ...] = (GcsError, mf.MissionFileError)


def _live_view() -> Any:
    """amgcs.view (Rerun), imported only when a viewer is asked for; None if absent."""
    try:
        from amgcs import view
    except ImportError:  # pragma: no cover - depends on the install
        return None
    return view


def _is_user_error(exc: BaseException) -> bool:
    if isinstance(exc, _USER_ERRORS):
        return True
    live = sys.modules.get("amgcs.view.server")
    viewer_error = getattr(live, "ViewerError", None) if live is not None else None
    return viewer_error is not None and isinstance(exc, viewer_error)


class _Group(click.Group):
    """Turns the errors users cause into one-line click errors (exit 1)."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except Exception as exc:
            if not _is_user_error(exc):
                raise
            raise click.ClickException(str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None


def _echo_json(data: Any) -> None:
    click.echo(json.dumps(data, indent=2, allow_nan=False, default=_json_default))


def _json_default(value: Any) -> Any:
    raise TypeError(f"not JSON: {value!r}")


def _clean(value: Any) -> Any:
    """NaN -> None, recursively (JSON has no NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--connect", "url", default=DEFAULT_URL, show_default=True, metavar="URL",
              envvar="AMGCS_CONNECT",
              help="udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or a serial device (/dev/ttyUSB0,57600)")
@click.option("--sysid", type=click.IntRange(1, 255), default=None,
              help="vehicle system id when several talk (default: the first heard)")
@click.option("--timeout", "timeout_s", type=click.FloatRange(min=0.1), default=10.0, show_default=True,
              help="seconds to wait for the vehicle's heartbeat and for each answer")
@click.option("--retry-s", "retry_s", type=click.FloatRange(min=0.001), default=None, envvar="AMGCS_RETRY_S",
              help="re-send a mission, command or parameter message after this many seconds without "
                   f"an answer  [default: {mt.TIMEOUT_S:g} for missions, {COMMAND_RETRY_S:g} for commands, "
                   f"{PARAM_RETRY_S:g} for parameters]")
@click.option("--retries", type=click.IntRange(min=0), default=None, envvar="AMGCS_RETRIES",
              help=f"re-sends of one message before giving up  [default: {mt.MAX_RETRIES} for missions, "
                   f"{COMMAND_RETRIES} for commands, {PARAM_RETRIES} for a parameter]")
@click.option("--signing-key", "signing_key_path", metavar="FILE", default=None, envvar="AMGCS_SIGNING_KEY",
              help="MAVLink 2 signing key (32 bytes, 64 hex digits or a passphrase): sign what is sent, "
                   "accept only what is signed with it (docs/signing.md)")
@click.version_option(package_name="amsim", prog_name="amgcs")
@click.pass_context
def main(ctx: click.Context, url: str, sysid: int | None, timeout_s: float, retry_s: float | None,
         retries: int | None, signing_key_path: str | None) -> None:
    """Ground station for the amsim multi-environment robot."""
    ctx.obj = {"url": url, "sysid": sysid, "timeout_s": timeout_s, "retry_s": retry_s, "retries": retries,
               "signing_key_path": signing_key_path}


@contextlib.contextmanager
def _vehicle(ctx: click.Context, tlog: str | None = None) -> Iterator[Client]:
    o = ctx.find_root().obj
    key_path = o.get("signing_key_path")
    try:
        key = None if key_path is None else read_key(key_path)
    except SigningKeyError as exc:
        raise click.ClickException(str(exc)) from None
    client = Client(o["url"], o["sysid"], o["timeout_s"], tlog=tlog, signing_key=key)
    client.on_note = lambda text: click.echo(text, err=True)
    client.retry_s, client.retries = o.get("retry_s"), o.get("retries")
    try:
        client.open()
        yield client
    finally:
        client.close()


def _settle(client: Client, kinds: set[str], max_s: float = 3.0) -> None:
    """Pump until each message kind in ``kinds`` has come from the vehicle (or ``max_s``)."""
    seen: set[str] = set()

    def done(msg: Any) -> bool:
        if client.from_vehicle(msg):
            seen.add(msg.get_type())
        return kinds <= seen

    client.pump(max_s, done)


# --------------------------------------------------------------------------- status / watch

_STATUS_KINDS = {"HEARTBEAT", "GLOBAL_POSITION_INT", "SYS_STATUS", "BATTERY_STATUS", "GPS_RAW_INT",
                 "MISSION_CURRENT", "EXTENDED_SYS_STATE"}


@main.command()
@click.option("--json", "as_json", is_flag=True, help="print the state as JSON")
@click.pass_context
def status(ctx: click.Context, as_json: bool) -> None:
    """One screen of what matters: mode, environment, armed, position, battery, GPS, mission."""
    with _vehicle(ctx) as client:
        _settle(client, _STATUS_KINDS)
        if as_json:
            data = client.state.to_dict()
            data["systems"] = sorted(client.systems)
            _echo_json(_clean(data))
        else:
            for line in format_status(client.state):
                click.echo(line)


def _viewer_options(spawn: bool, web: bool, save: str | None, connect_rerun: str | None,
                    default: bool) -> Any:
    """ViewerOptions for the chosen options, or None when no viewer is asked for."""
    chosen = sum(bool(x) for x in (spawn, web, save, connect_rerun))  # any combination
    if chosen == 0 and not default:
        return None
    if chosen == 0:
        has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
        spawn, web = has_display, not has_display
    live = _live_view()
    if live is None:
        raise click.ClickException("the Rerun live view (amgcs.view) is not available in this install")
    return live.ViewerOptions(spawn=spawn, web=web, save_path=save, connect_url=connect_rerun)


@contextlib.contextmanager
def _viewer(opts: Any) -> Iterator[Any]:
    if opts is None:
        yield None
        return
    world = _world_to_draw()
    viewer = _live_view().open_viewer(opts)
    if getattr(viewer, "url", None):
        click.echo(f"web viewer: {viewer.url}", err=True)
    if world is not None:
        viewer.log_world(world)
    try:
        yield viewer
    finally:
        viewer.close()


def _linger(opts: Any, always: bool = False) -> None:
    """Keep a web viewer served until Ctrl-C (for ``fly`` only when run from a terminal)."""
    if opts is None or not opts.web or not (always or sys.stdin.isatty()):
        return
    click.echo("the web viewer stays up; Ctrl-C ends", err=True)
    with contextlib.suppress(KeyboardInterrupt):
        while True:
            time.sleep(1.0)


def _feed_viewer(client: Client, viewer: Any) -> None:
    """Every vehicle the link hears into the view, as its state after each message."""
    if viewer is None:
        return

    def draw(msg: Any) -> None:
        state = client.fleet.get(msg.get_srcSystem())
        if state is not None:
            viewer.log_state(state, msg.get_type())

    client.listeners.append(draw)


def _world_to_draw() -> Any:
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


def _remember_world(ctx: click.Context, _param: click.Parameter, value: str | None) -> None:
    if value is not None:
        ctx.meta["amgcs.world"] = value


def _rerun_options(func: Callable[..., Any]) -> Callable[..., Any]:
    func = click.option("--world", metavar="FILE", default=None, expose_value=False,
                        callback=_remember_world,
                        help="world file whose lakes the 3D view draws (default: amsim's default "
                             "world; 'none' for none)")(func)
    func = click.option("--connect-rerun", metavar="URL", default=None,
                        help="stream to a running Rerun viewer (e.g. rerun+http://127.0.0.1:9876/proxy)")(func)
    func = click.option("--save", "save", metavar="FILE.rrd", default=None,
                        type=click.Path(dir_okay=False), help="record to a Rerun .rrd file")(func)
    func = click.option("--web", is_flag=True, help="serve the Rerun web viewer (prints its URL)")(func)
    func = click.option("--spawn", is_flag=True, help="start the Rerun viewer")(func)
    return func


@main.command()
@click.option("--rerun", "rerun", is_flag=True,
              help="also stream into Rerun (default --web without a display, --spawn with one)")
@_rerun_options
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
    opts = _viewer_options(spawn, web, save, connect_rerun, default=wants) if wants else None
    tty = sys.stdout.isatty()
    with _viewer(opts) as viewer, _vehicle(ctx, tlog) as client:
        _feed_viewer(client, viewer)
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


# --------------------------------------------------------------------------- simple commands


@main.command()
@click.argument("name")
@click.pass_context
def mode(ctx: click.Context, name: str) -> None:
    """Change mode: FLY TAKEOFF HOLD AUTO RTL LAND DRIVE SAIL (any case)."""
    wanted = mode_by_name(name)  # an unknown name fails before connecting
    with _vehicle(ctx) as client:
        client.set_mode(wanted)
        click.echo(f"mode {wanted.name}: accepted")


@main.command()
@click.option("--force", is_flag=True, help="skip the pre-arm checks")
@click.pass_context
def arm(ctx: click.Context, force: bool) -> None:
    """Arm the vehicle."""
    with _vehicle(ctx) as client:
        client.arm(force)
        click.echo("armed")


@main.command()
@click.option("--force", is_flag=True, help="disarm even in the air (the vehicle falls)")
@click.pass_context
def disarm(ctx: click.Context, force: bool) -> None:
    """Disarm the vehicle."""
    with _vehicle(ctx) as client:
        client.disarm(force)
        click.echo("disarmed")


@main.command()
@click.argument("alt_m", type=float, metavar="ALT_M")
@click.pass_context
def takeoff(ctx: click.Context, alt_m: float) -> None:
    """Take off to ALT_M metres above the surface (the vehicle must be armed)."""
    with _vehicle(ctx) as client:
        client.takeoff(alt_m)
        click.echo(f"takeoff to {alt_m:g} m: accepted")


@main.command()
@click.pass_context
def land(ctx: click.Context) -> None:
    """Land on whatever is below (then DRIVE on ground, SAIL on water)."""
    with _vehicle(ctx) as client:
        client.land()
        click.echo("land: accepted")


@main.command()
@click.pass_context
def rtl(ctx: click.Context) -> None:
    """Return to launch."""
    with _vehicle(ctx) as client:
        client.rtl()
        click.echo("return to launch: accepted")


@main.command()
@click.pass_context
def hold(ctx: click.Context) -> None:
    """Stop and keep position (mode HOLD)."""
    with _vehicle(ctx) as client:
        client.hold()
        click.echo("mode HOLD: accepted")


@main.command()
@click.argument("lat", type=click.FloatRange(-90, 90))
@click.argument("lon", type=click.FloatRange(-180, 180))
@click.argument("alt_m", type=float, required=False, metavar="[ALT_M]")
@click.pass_context
def goto(ctx: click.Context, lat: float, lon: float, alt_m: float | None) -> None:
    """Go to LAT LON (degrees), at ALT_M metres above home if given (else keep altitude)."""
    with _vehicle(ctx) as client:
        client.goto(lat, lon, alt_m)
        click.echo(f"go to {lat:.7f}, {lon:.7f}" + (f" at {alt_m:g} m" if alt_m is not None else "")
                   + ": accepted")


# --------------------------------------------------------------------------- missions


@main.group(cls=_Group)
def mission() -> None:
    """Upload, download, clear, validate and show missions (.plan, QGC WPL 110)."""


def _progress(label: str, total: int) -> Any:
    return click.progressbar(length=max(total, 1), label=label, file=sys.stderr, show_pos=True)


def _load_checked(file: str) -> mf.MissionPlan:
    plan = mf.load(file)
    problems = mf.check_plan(plan, file)
    if problems:
        for line in problems[1:]:
            click.echo(f"Error: {line}", err=True)
        raise click.ClickException(problems[0])
    return plan


def _items_table(items: tuple[MissionItem, ...]) -> list[str]:
    lines = [f"{'seq':>4}  {'command':>7}  {'frame':>5}  item"]
    for seq, it in enumerate(items):
        mark = "*" if it.current else " "
        lines.append(f"{seq:>3}{mark}  {it.command:>7}  {it.frame:>5}  {mf.describe_item(it)}")
    return lines


def _item_dict(seq: int, it: MissionItem) -> dict[str, Any]:
    return _clean({"seq": seq, "command": it.command, "frame": it.frame, "params": list(it.params),
                   "autocontinue": bool(it.autocontinue), "current": bool(it.current),
                   "description": mf.describe_item(it)})


def _plan_dict(plan: mf.MissionPlan) -> dict[str, Any]:
    return {
        "items": [_item_dict(i, it) for i, it in enumerate(plan.items)],
        "fence": [_item_dict(i, it) for i, it in enumerate(plan.fence_mission_items())],
        "rally": [_item_dict(i, it) for i, it in enumerate(plan.rally)],
        "planned_home": list(plan.planned_home) if plan.planned_home else None,
        "cruise_speed_m_s": plan.cruise_speed_m_s,
        "hover_speed_m_s": plan.hover_speed_m_s,
    }


def _show_plan(plan: mf.MissionPlan) -> None:
    for line in _items_table(plan.items):
        click.echo(line)
    if plan.planned_home:
        lat, lon, alt = plan.planned_home
        click.echo(f"planned home {lat:.7f}, {lon:.7f}, {alt:.1f} m AMSL")
    if plan.fence:
        click.echo(f"geofence: {len(plan.fence)} shapes")
    if plan.rally:
        click.echo(f"rally points: {len(plan.rally)}")


def _upload(client: Client, plan: mf.MissionPlan, name: str = "") -> None:
    n = len(plan.items)
    with _progress("uploading", n) as bar:
        done = [0]

        def progress(sent: int, _total: int) -> None:
            if sent > done[0]:
                bar.update(sent - done[0])
                done[0] = sent

        try:
            client.upload_mission(plan, progress)
        except MissionRejected as exc:
            # name the file and the place (line or item); the vehicle's STATUSTEXT is cut at
            # 50 characters: add what our copy of its check says about the same item
            where, ours = name, ""
            if exc.item is not None and str(exc).startswith("mission "):
                key = f"seq {exc.item}"
                local = [p for p in mf.check_plan(plan, name) if f"{key})" in p or f"{key}:" in p]
                if local:
                    end = local[0].index(key) + len(key)
                    end += local[0][end:end + 1] == ")"
                    where, ours = local[0][:end], local[0][end:].lstrip("):").strip()
            extra = f" [our check: {ours}]" if ours and ours not in str(exc) else ""
            raise click.ClickException(f"{where}: {exc}{extra}" if where else f"{exc}{extra}") from None


@mission.command("upload")
@click.argument("file", type=click.Path(dir_okay=False))
@click.pass_context
def mission_upload(ctx: click.Context, file: str) -> None:
    """Upload FILE (.plan or QGC WPL 110) to the vehicle."""
    plan = mf.load(file)
    with _vehicle(ctx) as client:
        _upload(client, plan, file)
        click.echo(f"uploaded {len(plan.items)} items from {file}")


@mission.command("download")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="write to this file (.plan or .waypoints, by extension)")
@click.option("--json", "as_json", is_flag=True, help="print the mission as JSON")
@click.pass_context
def mission_download(ctx: click.Context, output: str | None, as_json: bool) -> None:
    """Download the vehicle's mission (and fence and rally points)."""
    if output is not None:
        mf.format_of(output)  # an unknown extension fails before connecting
    with _vehicle(ctx) as client:
        _settle(client, {"HOME_POSITION"}, 2.5)
        plan = client.download_mission()
    if output is not None:
        mf.save(plan, output)
        click.echo(f"downloaded {len(plan.items)} items to {output}")
    elif as_json:
        _echo_json(_plan_dict(plan))
    else:
        _show_plan(plan)


@mission.command("clear")
@click.pass_context
def mission_clear(ctx: click.Context) -> None:
    """Clear the vehicle's mission, fence and rally points."""
    with _vehicle(ctx) as client:
        client.clear_mission()
        click.echo("mission cleared")


@mission.command("validate")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="print the result as JSON")
def mission_validate(file: str, as_json: bool) -> None:
    """Check FILE offline against what the vehicle supports (no vehicle needed)."""
    try:
        plan = mf.load(file)
    except mf.MissionFileError as exc:
        if as_json:
            _echo_json({"file": file, "ok": False, "problems": [str(exc)]})
            sys.exit(1)
        raise
    problems = mf.check_plan(plan, file)
    if as_json:
        _echo_json({"file": file, "ok": not problems, "items": len(plan.items), "problems": problems})
        if problems:
            sys.exit(1)
        return
    if problems:
        for line in problems[1:]:
            click.echo(f"Error: {line}", err=True)
        raise click.ClickException(problems[0] + (f" (and {len(problems) - 1} more)" if len(problems) > 1
                                                  else ""))
    extra = []
    if plan.fence:
        extra.append(f"{len(plan.fence)} fence shapes")
    if plan.rally:
        extra.append(f"{len(plan.rally)} rally points")
    click.echo(f"{file}: {len(plan.items)} items" + (", " + ", ".join(extra) if extra else "") + ": OK")


@mission.command("show")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="print the items as JSON")
def mission_show(file: str, as_json: bool) -> None:
    """Show the items of FILE as a table, in words."""
    plan = mf.load(file)
    if as_json:
        _echo_json(_plan_dict(plan))
    else:
        _show_plan(plan)


# --------------------------------------------------------------------------- fly


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--timeout", "flight_timeout_s", type=click.FloatRange(min=0.0), default=FLY_TIMEOUT_S,
              show_default=True, help="give up after this many seconds of vehicle time")
@click.option("--tlog", metavar="FILE", type=click.Path(dir_okay=False), default=None,
              help="record every received frame to a .tlog")
@_rerun_options
@click.option("--json", "as_json", is_flag=True, help="print the summary as JSON")
@click.pass_context
def fly(ctx: click.Context, file: str, flight_timeout_s: float, tlog: str | None, spawn: bool, web: bool,
        save: str | None, connect_rerun: str | None, as_json: bool) -> None:
    """Upload FILE, arm, start the mission and follow it to the end; print a per-leg summary.

    Exit status 0 only when the mission completed.
    """
    plan = _load_checked(file)
    opts = _viewer_options(spawn, web, save, connect_rerun, default=False)
    echo = (lambda text: click.echo(text, err=True)) if as_json else click.echo
    with _viewer(opts) as viewer, _vehicle(ctx, tlog) as client:
        _feed_viewer(client, viewer)
        _settle(client, {"GLOBAL_POSITION_INT", "BATTERY_STATUS", "HOME_POSITION"}, 3.0)
        _upload(client, plan, file)
        echo(f"uploaded {len(plan.items)} items from {file}")
        if viewer is not None:
            shown = plan if plan.planned_home else dataclasses.replace(plan, planned_home=client.state.home)
            viewer.log_mission(client.target_system, shown)
        if not client.state.armed:
            client.arm()
            echo("armed")
        client.mission_start(0)
        echo("mission started")
        flight = Flight(client.state, flight_timeout_s, echo, plan.items)

        def follow(msg: Any) -> bool:
            return client.from_vehicle(msg) and flight.feed(client.state, msg.get_type())

        try:
            while True:
                if client.pump(1.0, follow) is not None:
                    break
                client.check_alive(SILENCE_S)
        except KeyboardInterrupt:
            flight.failure = "interrupted (the vehicle goes on with its mission)"
        except LinkLost as exc:
            flight.failure = str(exc)
        flight.legs.finish()
        legs = flight.legs.legs
        if as_json:
            _echo_json({"file": file, "completed": flight.completed and flight.failure is None,
                        "failure": flight.failure, "legs": [leg.to_dict() for leg in legs]})
        else:
            verdict = "mission complete" if flight.completed else "mission NOT complete"
            click.echo(verdict)
            for line in format_legs(legs):
                click.echo(line)
        _linger(opts)
        if not flight.completed:
            raise click.ClickException(flight.failure or "mission not complete")


# --------------------------------------------------------------------------- params


@main.group(cls=_Group)
def param() -> None:
    """List, get, set, save and load the vehicle's parameters."""


@param.command("list")
@click.argument("pattern", required=False)
@click.option("--json", "as_json", is_flag=True, help="print name -> value as JSON")
@click.pass_context
def param_list(ctx: click.Context, pattern: str | None, as_json: bool) -> None:
    """Every parameter (PATTERN: only names containing it, case-insensitive)."""
    with _vehicle(ctx) as client:
        params = client.param_list()
    if pattern:
        params = {k: v for k, v in params.items() if pattern.upper() in k.upper()}
    if as_json:
        _echo_json(_clean(params))
        return
    for name, value in params.items():
        click.echo(f"{name:<16} {value:g}")


@param.command("get")
@click.argument("name")
@click.option("--json", "as_json", is_flag=True, help="print as JSON")
@click.pass_context
def param_get(ctx: click.Context, name: str, as_json: bool) -> None:
    """One parameter's value."""
    name = name.upper()
    with _vehicle(ctx) as client:
        value = client.param_get(name)
    if as_json:
        _echo_json(_clean({name: value}))
    else:
        click.echo(f"{name} {value:g}")


@param.command("set")
@click.argument("name")
@click.argument("value", type=float)
@click.pass_context
def param_set(ctx: click.Context, name: str, value: float) -> None:
    """Set a parameter (takes effect at once)."""
    name = name.upper()
    with _vehicle(ctx) as client:
        actual = client.param_set(name, value)
    click.echo(f"{name} {actual:g}")


def _read_param_file(path: str, lines: dict[str, int] | None = None) -> dict[str, float]:
    """``NAME VALUE`` / ``NAME,VALUE`` lines (MAVProxy) or QGC's tab-separated .params
    (``lines``, when given, gets each name's line number)."""
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParamError(f"{path}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    out: dict[str, float] = {}
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        fields = re.split(r"[\s,]+", s)
        if len(fields) >= 4 and fields[0].isdigit() and fields[1].isdigit():
            fields = fields[2:4]  # QGC: sysid compid name value type
        if len(fields) < 2:
            raise ParamError(f"{path}:{n}: expected NAME VALUE")
        try:
            out[fields[0]] = float(fields[1])
        except ValueError:
            raise ParamError(f"{path}:{n}: {fields[1]!r} is not a number") from None
        if lines is not None:
            lines[fields[0]] = n
    if not out:
        raise ParamError(f"{path}: no parameters in this file")
    return out


@param.command("save")
@click.argument("file", required=False, type=click.Path(dir_okay=False))
@click.pass_context
def param_save(ctx: click.Context, file: str | None) -> None:
    """Write every parameter to FILE (NAME VALUE lines); without FILE, make the vehicle save its own."""
    with _vehicle(ctx) as client:
        if file is None:
            client.param_storage(write=True)
            click.echo("parameters saved by the vehicle")
            return
        params = client.param_list()
    try:
        Path(file).write_text("".join(f"{k} {v!r}\n" for k, v in params.items()), encoding="utf-8")
    except OSError as exc:
        raise ParamError(f"{file}: cannot write: {exc.strerror or exc}") from None
    click.echo(f"saved {len(params)} parameters to {file}")


@param.command("load")
@click.argument("file", required=False, type=click.Path(dir_okay=False))
@click.pass_context
def param_load(ctx: click.Context, file: str | None) -> None:
    """Set every parameter in FILE (all or none); without FILE, make the vehicle reload its own."""
    lines: dict[str, int] = {}
    wanted = _read_param_file(file, lines) if file is not None else None
    if wanted is not None:
        _check_param_values(file, wanted, lines)  # offline: names and ranges amsim knows
    with _vehicle(ctx) as client:
        if wanted is None:
            client.param_storage(write=False)
            click.echo("parameters loaded by the vehicle")
            return
        before = client.param_list()
        for name in wanted:
            if name not in before:
                raise ParamError(f"{file}:{lines[name]}: {name}: the vehicle has no such parameter; "
                                 "nothing set")
        done: list[str] = []
        for name, value in wanted.items():
            try:
                client.param_set(name, value)
            except ParamError as exc:
                for earlier in reversed(done):  # all or none: put back what was set
                    with contextlib.suppress(ParamError):
                        client.param_set(earlier, before[earlier])
                raise ParamError(f"{file}:{lines[name]}: {exc}; nothing changed") from None
            done.append(name)
    click.echo(f"set {len(wanted)} parameters from {file}")


def _check_param_values(file: str, wanted: dict[str, float], lines: dict[str, int]) -> None:
    """Values out of amsim's ranges fail before anything is sent (names it does not know are
    left to the vehicle's list)."""
    from amsim.params import ParamsError, check_value, param_table

    known = {info.name for info in param_table()}
    for name, value in wanted.items():
        if name in known:
            try:
                check_value(name, value)
            except ParamsError as exc:
                raise ParamError(f"{file}:{lines[name]}: {exc}; nothing set") from None


# --------------------------------------------------------------------------- replay


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--save", "save", metavar="FILE.rrd", default=None, type=click.Path(dir_okay=False),
              help="write a Rerun .rrd file")
@click.option("--spawn", is_flag=True, help="start the Rerun viewer")
@click.option("--web", is_flag=True, help="serve the Rerun web viewer (prints its URL; Ctrl-C stops)")
@click.option("--world", metavar="FILE", default=None, expose_value=False, callback=_remember_world,
              help="world file whose lakes the 3D view draws (default: amsim's default world; 'none')")
def replay(file: str, save: str | None, spawn: bool, web: bool) -> None:
    """Feed a recorded FILE.tlog into Rerun."""
    opts = _viewer_options(spawn, web, save, None, default=True)
    count = 0
    with _viewer(opts) as viewer:
        joiner = StatusTextJoiner()  # long STATUSTEXTs shown whole, as in watch
        fleet = Fleet()
        for msg in iter_tlog(file):
            for whole in whole_texts(msg, joiner):
                state = fleet.feed(whole)
                if state is not None:
                    viewer.log_state(state, whole.get_type())
            count += 1
        click.echo(f"replayed {count} messages from {file}" + (f" into {save}" if save else ""))
        _linger(opts, always=True)


if __name__ == "__main__":
    main()
