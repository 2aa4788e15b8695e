"""A link to one vehicle with its protocols: :class:`Client`."""

from __future__ import annotations

from amgcs.link.commands import CommandsMixin
from amgcs.link.connection import Link
from amgcs.link.missions import MissionsMixin
from amgcs.link.params import ParamsMixin

__all__ = ["Client"]


class Client(CommandsMixin, MissionsMixin, ParamsMixin, Link):
    """A :class:`~amgcs.link.connection.Link` that also speaks commands
    (:class:`~amgcs.link.commands.CommandsMixin`), the mission protocol
    (:class:`~amgcs.link.missions.MissionsMixin`) and the parameter protocol
    (:class:`~amgcs.link.params.ParamsMixin`); its parameters are the link's."""
