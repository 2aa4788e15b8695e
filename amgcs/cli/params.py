"""``amgcs param``: list, get, set, save and load the vehicle's parameters."""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

import click

from amgcs.cli.app import Group, clean, echo_json, main, vehicle
from amgcs.link import ParamError

__all__ = ["param"]


@main.group(cls=Group)
def param() -> None:
    """List, get, set, save and load the vehicle's parameters."""


@param.command("list")
@click.argument("pattern", required=False)
@click.option("--json", "as_json", is_flag=True, help="print name -> value as JSON")
@click.pass_context
def param_list(ctx: click.Context, pattern: str | None, as_json: bool) -> None:
    """Every parameter (PATTERN: only names containing it, case-insensitive)."""
    with vehicle(ctx) as client:
        params = client.param_list()
    if pattern:
        params = {k: v for k, v in params.items() if pattern.upper() in k.upper()}
    if as_json:
        echo_json(clean(params))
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
    with vehicle(ctx) as client:
        value = client.param_get(name)
    if as_json:
        echo_json(clean({name: value}))
    else:
        click.echo(f"{name} {value:g}")


@param.command("set")
@click.argument("name")
@click.argument("value", type=float)
@click.pass_context
def param_set(ctx: click.Context, name: str, value: float) -> None:
    """Set a parameter (takes effect at once)."""
    name = name.upper()
    with vehicle(ctx) as client:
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
    with vehicle(ctx) as client:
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
    with vehicle(ctx) as client:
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
