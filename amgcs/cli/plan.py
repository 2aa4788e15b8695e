"""``amgcs plan FROM TO``: a route across air, ground and water (:mod:`amgcs.planner`),
written as an ordinary ``.plan``; DESIGN §12."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import click

from amgcs.cli.app import echo_json, main
from amgcs.cli.viewing import linger, live_view, viewer_options
from amgcs.planner.plan_file import CRUISE_ALT_M, PlannedLeg, format_planned
from amsim.geo import Home
from amsim.mission_files import MissionFileError, MissionPlan, save
from amsim.params import Params, ParamsError, load_toml
from amsim.world import World, WorldError, default_world, load_world

__all__ = ["plan"]

MODES = ("air", "ground", "water")

if TYPE_CHECKING:
    from amgcs.planner.costs import CostModel
    from amgcs.planner.route import Route


def _point(text: str, world: World, what: str) -> tuple[float, float]:
    if text.strip().lower() == "home":
        return 0.0, 0.0
    try:
        lat, lon = (float(x) for x in text.split(","))
    except ValueError:
        raise click.ClickException(f"{what}: expected LAT,LON or home, got {text!r}") from None
    n, e, _ = world.origin.ned_from_lla(lat, lon, world.origin.alt_m)
    return n, e


def _modes(text: str) -> frozenset[str]:
    modes = frozenset(m.strip().lower() for m in text.split(",") if m.strip())
    bad = sorted(modes - set(MODES))
    if bad or not modes:
        raise click.ClickException(f"--modes: expected some of {','.join(MODES)}, got {text!r}")
    return modes


def _params(path: str | None, cruise_alt_m: float) -> Params:
    try:
        params = Params() if path is None else load_toml(path)
    except (ParamsError, OSError) as exc:
        raise click.ClickException(f"--params: {str(exc).splitlines()[0]}") from None
    if cruise_alt_m > params.limits.altitude_max_m:
        raise click.ClickException(f"--cruise-alt: {cruise_alt_m:g} m is above LIM_ALT_MAX "
                                   f"({params.limits.altitude_max_m:g} m)")
    return params


def _speed_note(model: CostModel) -> str:
    best = model.energy_optimal_fly_speed()
    asked = max(model.speeds("air"))
    per_m = {v: e for v, _, e in model.air_speed_table()}
    note = (f"energy-optimal flying speed {best:g} m/s ({per_m[best]:.3f} Wh/m); "
            f"air legs ask {asked:g} m/s ({per_m[asked]:.3f} Wh/m)")
    if best > asked + 1e-9:
        note += (f": NAV_FLY_SPD_MAX {model.fly_speed_max_m_s:g} bounds them (raise it and plan "
                 "with --params)")
    return note


def _table(route: Route, alts: dict[str, Route | None]) -> list[str]:
    lines = ["leg  environment  distance m  time s  energy Wh  battery %"]
    for k, lp in enumerate(route.legs, 1):
        lines.append(f"{k:3d}  {lp.leg.environment:<11}  {lp.leg.distance_m:10.1f}  {lp.time_s:6.1f}  "
                     f"{lp.energy_wh:9.2f}  {lp.battery_left_pct:9.1f}")
    for name, r in (("total", route), *alts.items()):
        if r is None:
            lines.append(f"{name:<16} impossible")
            continue
        t = r.totals
        lines.append(f"{name:<16} {t['distance_m']:10.1f}  {t['time_s']:6.1f}  {t['energy_wh']:9.2f}")
    return lines


def _write(plan: MissionPlan, legs: tuple[PlannedLeg, ...], objective: str, output: str) -> None:
    """A ``.plan`` with the legs recorded (:mod:`amgcs.planner.plan_file`), atomically; any
    other mission format by :func:`amsim.mission_files.save`."""
    path = Path(output)
    try:
        if path.suffix.lower() != ".plan":
            save(plan, path)
            return
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(format_planned(plan, legs, objective), encoding="utf-8")
        os.replace(tmp, path)
    except (OSError, MissionFileError) as exc:
        raise click.ClickException(f"{output}: {exc}") from None


def _show(opts: object, world: World, legs: tuple[PlannedLeg, ...]) -> None:
    """The plan in the Rerun view (amgcs.view.plan): legs by environment, the lakes, the table."""
    from amgcs.view.plan import plan_blueprint

    viewer = live_view().open_viewer(opts)
    try:
        viewer.log_plan_legs(legs, origin=world.origin)
        viewer.log_world(world)
        viewer.recording.send_blueprint(plan_blueprint())
        viewer.flush()
        if getattr(viewer, "url", None):
            click.echo(f"web viewer: {viewer.url}", err=True)
        linger(opts)
    finally:
        viewer.close()


@main.command()
@click.argument("from_", metavar="FROM")
@click.argument("to", metavar="TO")
@click.option("--world", "world_file", type=click.Path(dir_okay=False), default=None,
              help="world file (docs/world.md); default the shipped one")
@click.option("--objective", type=click.Choice(["energy", "time"]), default="energy", show_default=True)
@click.option("--modes", "modes_text", default="air,ground,water", show_default=True,
              help="environments the route may use")
@click.option("--battery-reserve", "reserve_pct", type=click.FloatRange(0.0, 100.0), default=20.0,
              show_default=True, help="percent of the battery to keep")
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True, help="the .plan to write")
@click.option("--json", "as_json", is_flag=True, help="print DESIGN §12's JSON")
@click.option("--params", "params_path", type=click.Path(dir_okay=False), default=None,
              help="the vehicle's parameters (TOML, as amsim run --params): the costs are measured "
                   "on them and air legs ask at most its NAV_FLY_SPD")
@click.option("--cruise-alt", "cruise_alt_m", type=click.FloatRange(0.5, 100.0), default=CRUISE_ALT_M,
              show_default=True, help="air legs' altitude above home (m): the ceiling the terrain "
                                      "must stay 1 m under")
@click.option("--spawn", is_flag=True, help="show the plan in the Rerun viewer")
@click.option("--web", is_flag=True, help="show the plan in Rerun's web viewer (prints its URL)")
@click.option("--save", "save_rrd", metavar="FILE.rrd", default=None, type=click.Path(dir_okay=False),
              help="record the plan to a Rerun .rrd file")
@click.option("--connect-rerun", metavar="URL", default=None, help="send the plan to a running Rerun viewer")
def plan(from_: str, to: str, world_file: str | None, objective: str, modes_text: str,
         reserve_pct: float, output: str, as_json: bool, params_path: str | None, cruise_alt_m: float,
         spawn: bool, web: bool, save_rrd: str | None, connect_rerun: str | None) -> None:
    """Plan a route from FROM to TO (LAT,LON or home) across air, ground and water."""
    home = Home()
    try:
        world = load_world(world_file, home) if world_file else default_world(home)
    except WorldError as exc:
        raise click.ClickException(str(exc).splitlines()[0]) from None
    start, goal = _point(from_, world, "FROM"), _point(to, world, "TO")
    modes = _modes(modes_text)
    # the planner (the vehicle's API for its cost runs, scipy) only for this command: every other
    # amgcs command starts without it
    from amgcs.planner.costs import cost_model
    from amgcs.planner.route import Infeasible, alternatives, mission_of, plan_route, planned_legs

    model = cost_model(_params(params_path, cruise_alt_m), world, cruise_alt_m)
    alts = alternatives(world, model, start, goal, objective, modes)
    try:
        route = plan_route(world, model, start, goal, objective, modes, reserve_pct, alts=alts)
    except Infeasible as exc:
        raise click.ClickException(f"no route: {exc}") from None
    legs = planned_legs(route, world)
    _write(mission_of(route, world), legs, objective, output)
    if as_json:
        echo_json({"legs": [lp.to_dict() for lp in route.legs], "total": route.totals,
                   **{k: (None if r is None else r.totals) for k, r in alts.items()}})
    else:
        click.echo("\n".join(_table(route, alts)))
        click.echo(_speed_note(model))
        click.echo(f"wrote {output}")
    opts = viewer_options(spawn, web, save_rrd, connect_rerun, default=False)
    if opts is not None:
        _show(opts, world, legs)
