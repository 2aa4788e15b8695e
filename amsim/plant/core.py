"""What goes into the plant (a :class:`Setpoint`) and what comes out of a step besides the
truth (:class:`PlantStep`: the plant -> autopilot events, docs/architecture.md). Named
tuples: immutable and cheap to make, one of each per control period."""

from __future__ import annotations

import math
from typing import NamedTuple

from amsim.actuators import Environment
from amsim.world import SurfaceKind


def environment_on(kind: SurfaceKind) -> Environment:
    """The environment of a robot resting on a surface of ``kind``."""
    return Environment.WATER if kind is SurfaceKind.WATER else Environment.GROUND


class Setpoint(NamedTuple):
    """The autopilot's command for the next ticks, in the estimator's frame.

    Flying: go to ``(n, e, d)`` facing ``psi`` at most ``speed_m_s`` horizontally and
    ``climb_m_s`` vertically. Driving and sailing: steer to ``(n, e)`` at most ``speed_m_s``
    (0: stand still); ``cross_shore`` is NAV_SHORE (cross a shoreline, or stop at it).
    """

    n_m: float
    e_m: float
    d_m: float = 0.0
    psi_rad: float = 0.0
    speed_m_s: float = math.inf
    climb_m_s: float = math.inf
    cross_shore: bool = True


class Contact(NamedTuple):
    """A flying step's contact with the surface below (a plant -> autopilot signal, as an
    autopilot's land detector gets it from its sensors).

    ``on_surface``: resting on it; ``kind``: what it is; ``agl_m``: height above it (m);
    ``climb_m_s``: vertical speed up while on it (0 off it)."""

    on_surface: bool
    kind: SurfaceKind
    agl_m: float
    climb_m_s: float


class Shoreline(NamedTuple):
    """A driving or sailing step reached a surface of another kind: ``crossed`` (the
    locomotion switched to ``new_env``) or stopped at it (``first``: the first step that
    did)."""

    crossed: bool
    new_env: Environment
    first: bool = True


class PlantStep(NamedTuple):
    """What :meth:`amsim.plant.Plant.advance` reports besides the new truth.

    ``stopped``: the step was undone at a shoreline (nothing else happened)."""

    contact: Contact | None = None
    shoreline: Shoreline | None = None
    stopped: bool = False
