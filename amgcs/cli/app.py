"""The ``amgcs`` group: global options, the link to the vehicle, and errors as one line.

Every error a user can cause (no heartbeat, a refused command, a bad file, an unknown
mode) ends with a one-line ``Error: ...`` and exit status 1, never a traceback.
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
from collections.abc import Iterator
from typing import Any

import click

from amgcs.link import (
    COMMAND_RETRIES,
    COMMAND_RETRY_S,
    DEFAULT_URL,
    PARAM_RETRIES,
    PARAM_RETRY_S,
    Client,
    GcsError,
)
from amgcs.link import mission_transfer as mt
from amsim.mavlink.signing import SigningKeyError, read_key
from amsim.mission_files import MissionFileError

__all__ = ["SILENCE_S", "Group", "clean", "echo_json", "main", "settle", "signing_key", "vehicle"]

SILENCE_S = 5.0
_USER_ERRORS: tuple[type[BaseException], ...] = (GcsError, MissionFileError)


def _is_user_error(exc: BaseException) -> bool:
    if isinstance(exc, _USER_ERRORS):
        return True
    live = sys.modules.get("amgcs.view.server")  # loaded only when a viewer was asked for
    viewer_error = getattr(live, "ViewerError", None) if live is not None else None
    return viewer_error is not None and isinstance(exc, viewer_error)


class Group(click.Group):
    """Turns the errors users cause into one-line click errors (exit 1)."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except Exception as exc:
            if not _is_user_error(exc):
                raise
            raise click.ClickException(str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None


def echo_json(data: Any) -> None:
    click.echo(json.dumps(data, indent=2, allow_nan=False, default=_json_default))


def _json_default(value: Any) -> Any:
    raise TypeError(f"not JSON: {value!r}")


def clean(value: Any) -> Any:
    """NaN -> None, recursively (JSON has no NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean(v) for v in value]
    return value


@click.group(cls=Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--connect", "urls", default=(DEFAULT_URL,), show_default=True, metavar="URL",
              envvar="AMGCS_CONNECT", multiple=True,
              help="udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or a serial device "
                   "(/dev/ttyUSB0,57600); "
                   "repeatable for watch and status (a fleet: one link per vehicle or network)")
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
def main(ctx: click.Context, urls: tuple[str, ...], sysid: int | None, timeout_s: float,
         retry_s: float | None, retries: int | None, signing_key_path: str | None) -> None:
    """Ground station for the amsim multi-environment robot."""
    ctx.obj = {"url": urls[0], "urls": list(urls), "sysid": sysid, "timeout_s": timeout_s,
               "retry_s": retry_s, "retries": retries,
               "signing_key_path": signing_key_path}


@contextlib.contextmanager
def vehicle(ctx: click.Context, tlog: str | None = None) -> Iterator[Client]:
    o = ctx.find_root().obj
    if len(o.get("urls", ())) > 1:
        raise click.ClickException(f"{len(o['urls'])} links (--connect given several times): only watch "
                                   "and status follow several; this command talks to one vehicle")
    key = signing_key(ctx)
    client = Client(o["url"], o["sysid"], o["timeout_s"], tlog=tlog, signing_key=key)
    client.on_note = lambda text: click.echo(text, err=True)
    client.retry_s, client.retries = o.get("retry_s"), o.get("retries")
    try:
        client.open()
        yield client
    finally:
        client.close()


def signing_key(ctx: click.Context) -> bytes | None:
    """The key of ``--signing-key`` (None: no signing); a bad file is a one-line error."""
    key_path = ctx.find_root().obj.get("signing_key_path")
    try:
        return None if key_path is None else read_key(key_path)
    except SigningKeyError as exc:
        raise click.ClickException(str(exc)) from None


def settle(client: Client, kinds: set[str], max_s: float = 3.0) -> None:
    """Pump until each message kind in ``kinds`` has come from the vehicle (or ``max_s``)."""
    seen: set[str] = set()

    def done(msg: Any) -> bool:
        if client.from_vehicle(msg):
            seen.add(msg.get_type())
        return kinds <= seen

    client.pump(max_s, done)
