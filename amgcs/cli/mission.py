"""``amgcs mission``: upload, download, clear, validate and show mission files."""

from __future__ import annotations

import sys
from typing import Any

import click

from amgcs.cli.app import Group, clean, echo_json, main, settle, vehicle
from amgcs.link import Client, MissionRejected
from amsim import mission_files as mf
from amsim.mavlink.mission_items import MissionItem

__all__ = ["load_checked", "mission", "upload"]


@main.group(cls=Group)
def mission() -> None:
    """Upload, download, clear, validate and show missions (.plan, QGC WPL 110)."""


def _progress(label: str, total: int) -> Any:
    return click.progressbar(length=max(total, 1), label=label, file=sys.stderr, show_pos=True)


def load_checked(file: str) -> mf.MissionPlan:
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
    return clean({"seq": seq, "command": it.command, "frame": it.frame, "params": list(it.params),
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


def upload(client: Client, plan: mf.MissionPlan, name: str = "") -> None:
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
    with vehicle(ctx) as client:
        upload(client, plan, file)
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
    with vehicle(ctx) as client:
        settle(client, {"HOME_POSITION"}, 2.5)
        plan = client.download_mission()
    if output is not None:
        mf.save(plan, output)
        click.echo(f"downloaded {len(plan.items)} items to {output}")
    elif as_json:
        echo_json(_plan_dict(plan))
    else:
        _show_plan(plan)


@mission.command("clear")
@click.pass_context
def mission_clear(ctx: click.Context) -> None:
    """Clear the vehicle's mission, fence and rally points."""
    with vehicle(ctx) as client:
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
            echo_json({"file": file, "ok": False, "problems": [str(exc)]})
            sys.exit(1)
        raise
    problems = mf.check_plan(plan, file)
    if as_json:
        echo_json({"file": file, "ok": not problems, "items": len(plan.items), "problems": problems})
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
        echo_json(_plan_dict(plan))
    else:
        _show_plan(plan)
