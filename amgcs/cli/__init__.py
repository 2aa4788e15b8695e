"""``amgcs``: the ground station command line (DESIGN §5, docs/amgcs.md), one module per
command group: :mod:`~amgcs.cli.app` (the group, global options, errors as one line),
:mod:`~amgcs.cli.status` (``status``, ``watch``), :mod:`~amgcs.cli.control` (``mode``, ``arm``,
...), :mod:`~amgcs.cli.mission`, :mod:`~amgcs.cli.fly`, :mod:`~amgcs.cli.params`,
:mod:`~amgcs.cli.replay`; :mod:`~amgcs.cli.viewing` has the Rerun options they share.
"""

from __future__ import annotations

from amgcs.cli import control, fly, mission, params, plan, replay, status  # noqa: F401 (they add their commands)
from amgcs.cli.app import main

__all__ = ["main"]
