"""``amgcs plan FROM TO``: a route across air, ground and water (:mod:`amgcs.planner`),
written as an ordinary ``.plan``; DESIGN §12."""

from __future__ import annotations

import click

from amgcs.cli.app import echo_json, main
from amgcs.planner.costs import cost_model
from amgcs.planner.route import Infeasible, Route, alternatives, mission_of, plan_route
from amsim.geo import Home
from amsim.mission_files import save
from amsim.params import Params
from amsim.world import World, WorldError, default_world, load_world

__all__ = ["plan"]

MODES = ("air", "ground", "water")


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
def plan(from_: str, to: str, world_file: str | None, objective: str, modes_text: str,
         reserve_pct: float, output: str, as_json: bool) -> None:
    """Plan a route from FROM to TO (LAT,LON or home) across air, ground and water."""
    home = Home()
    try:
        world = load_world(world_file, home) if world_file else default_world(home)
    except WorldError as exc:
        raise click.ClickException(str(exc).splitlines()[0]) from None
    start, goal = _point(from_, world, "FROM"), _point(to, world, "TO")
    modes = _modes(modes_text)
    model = cost_model(Params(), world)
    alts = alternatives(world, model, start, goal, objective, modes)
    try:
        route = plan_route(world, model, start, goal, objective, modes, reserve_pct, alts=alts)
    except Infeasible as exc:
        raise click.ClickException(f"no route: {exc}") from None
    save(mission_of(route, world), output)
    if as_json:
        echo_json({"legs": [lp.to_dict() for lp in route.legs], "total": route.totals,
                   **{k: (None if r is None else r.totals) for k, r in alts.items()}})
        return
    click.echo("\n".join(_table(route, alts)))
    click.echo(f"wrote {output}")
