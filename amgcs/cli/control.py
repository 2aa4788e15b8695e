"""The one-shot commands: ``mode``, ``arm``, ``disarm``, ``takeoff``, ``land``, ``rtl``, ``hold``,
``goto``."""

from __future__ import annotations

import click

from amgcs.cli.app import main, vehicle
from amgcs.link import mode_by_name
from amgcs.link.commands import FAILURE_KINDS, FAILURE_UNITS

__all__ = ["arm", "disarm", "goto", "hold", "land", "mode", "rtl", "takeoff"]


@main.command()
@click.argument("name")
@click.pass_context
def mode(ctx: click.Context, name: str) -> None:
    """Change mode: FLY TAKEOFF HOLD AUTO RTL LAND DRIVE SAIL (any case)."""
    wanted = mode_by_name(name)  # an unknown name fails before connecting
    with vehicle(ctx) as client:
        client.set_mode(wanted)
        click.echo(f"mode {wanted.name}: accepted")


@main.command()
@click.option("--force", is_flag=True, help="skip the pre-arm checks")
@click.pass_context
def arm(ctx: click.Context, force: bool) -> None:
    """Arm the vehicle."""
    with vehicle(ctx) as client:
        client.arm(force)
        click.echo("armed")


@main.command()
@click.option("--force", is_flag=True, help="disarm even in the air (the vehicle falls)")
@click.pass_context
def disarm(ctx: click.Context, force: bool) -> None:
    """Disarm the vehicle."""
    with vehicle(ctx) as client:
        client.disarm(force)
        click.echo("disarmed")


@main.command()
@click.argument("alt_m", type=float, metavar="ALT_M")
@click.pass_context
def takeoff(ctx: click.Context, alt_m: float) -> None:
    """Take off to ALT_M metres above the surface (the vehicle must be armed)."""
    with vehicle(ctx) as client:
        client.takeoff(alt_m)
        click.echo(f"takeoff to {alt_m:g} m: accepted")


@main.command()
@click.pass_context
def land(ctx: click.Context) -> None:
    """Land on whatever is below (then DRIVE on ground, SAIL on water)."""
    with vehicle(ctx) as client:
        client.land()
        click.echo("land: accepted")


@main.command()
@click.pass_context
def rtl(ctx: click.Context) -> None:
    """Return to launch."""
    with vehicle(ctx) as client:
        client.rtl()
        click.echo("return to launch: accepted")


@main.command()
@click.pass_context
def hold(ctx: click.Context) -> None:
    """Stop and keep position (mode HOLD)."""
    with vehicle(ctx) as client:
        client.hold()
        click.echo("mode HOLD: accepted")


@main.command()
@click.argument("lat", type=click.FloatRange(-90, 90))
@click.argument("lon", type=click.FloatRange(-180, 180))
@click.argument("alt_m", type=float, required=False, metavar="[ALT_M]")
@click.pass_context
def goto(ctx: click.Context, lat: float, lon: float, alt_m: float | None) -> None:
    """Go to LAT LON (degrees), at ALT_M metres above home if given (else keep altitude)."""
    with vehicle(ctx) as client:
        client.goto(lat, lon, alt_m)
        click.echo(f"go to {lat:.7f}, {lon:.7f}" + (f" at {alt_m:g} m" if alt_m is not None else "")
                   + ": accepted")


@main.command()
@click.argument("unit", type=click.Choice(list(FAILURE_UNITS), case_sensitive=False))
@click.argument("kind", type=click.Choice(list(FAILURE_KINDS), case_sensitive=False), default="OFF")
@click.option("--instance", type=click.IntRange(0, 255), default=0, show_default=True,
              help="which one (0: all; motors 1-8 are the actuators A-H)")
@click.pass_context
def failure(ctx: click.Context, unit: str, kind: str, instance: int) -> None:
    """Break a part of the vehicle as KIND (default OFF; OK repairs it): MAV_CMD_INJECT_FAILURE,
    as PX4's `failure gps off`. The SITL simulates GYRO, ACCEL, MAG, BARO, GPS, BATTERY, MOTOR
    and MAVLINK_SIGNAL (docs/failures.md); it refuses the rest, and all while SIM_FAIL_EN is 0."""
    u, k = unit.upper(), kind.upper()
    with vehicle(ctx) as client:
        client.inject_failure(FAILURE_UNITS[u], FAILURE_KINDS[k], instance)
        click.echo(f"failure {u} {k} (instance {instance}): accepted")
