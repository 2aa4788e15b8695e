"""``amgcs fly FILE``: upload, arm, start, follow the mission to its end (:mod:`amgcs.flight`)."""

from __future__ import annotations

import dataclasses
from typing import Any

import click

from amgcs.cli.app import SILENCE_S, echo_json, main, settle, vehicle
from amgcs.cli.mission import load_checked, upload
from amgcs.cli.viewing import feed_viewer, linger, opened_viewer, rerun_options, viewer_options
from amgcs.flight import Flight, format_legs
from amgcs.link import LinkLost
from amgcs.planner.plan_file import read_legs

__all__ = ["FLY_TIMEOUT_S", "fly"]

FLY_TIMEOUT_S = 3600.0


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--timeout", "flight_timeout_s", type=click.FloatRange(min=0.0), default=FLY_TIMEOUT_S,
              show_default=True, help="give up after this many seconds of vehicle time")
@click.option("--tlog", metavar="FILE", type=click.Path(dir_okay=False), default=None,
              help="record every received frame to a .tlog")
@rerun_options
@click.option("--json", "as_json", is_flag=True, help="print the summary as JSON")
@click.pass_context
def fly(ctx: click.Context, file: str, flight_timeout_s: float, tlog: str | None, spawn: bool, web: bool,
        save: str | None, connect_rerun: str | None, as_json: bool) -> None:
    """Upload FILE, arm, start the mission and follow it to the end; print a per-leg summary.

    Exit status 0 only when the mission completed.
    """
    plan = load_checked(file)
    opts = viewer_options(spawn, web, save, connect_rerun, default=False)
    echo = (lambda text: click.echo(text, err=True)) if as_json else click.echo
    with opened_viewer(opts) as viewer, vehicle(ctx, tlog) as client:
        feed_viewer(client, viewer)
        settle(client, {"GLOBAL_POSITION_INT", "BATTERY_STATUS", "HOME_POSITION"}, 3.0)
        upload(client, plan, file)
        echo(f"uploaded {len(plan.items)} items from {file}")
        if viewer is not None:
            shown = plan if plan.planned_home else dataclasses.replace(plan, planned_home=client.state.home)
            viewer.log_mission(client.target_system, shown)
            viewer.log_plan_legs(read_legs(file))  # a planner's .plan: its legs by environment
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
            echo_json({"file": file, "completed": flight.completed and flight.failure is None,
                        "failure": flight.failure, "legs": [leg.to_dict() for leg in legs]})
        else:
            verdict = "mission complete" if flight.completed else "mission NOT complete"
            click.echo(verdict)
            for line in format_legs(legs):
                click.echo(line)
        linger(opts)
        if not flight.completed:
            raise click.ClickException(flight.failure or "mission not complete")
