"""The live Rerun view (``amgcs watch --rerun``, ``amgcs fly --save``, ``amgcs replay``).

- :mod:`~amgcs.view.scene`: :class:`LiveViewer`, vehicles' :class:`~amgcs.telemetry.VehicleState`
  in, Rerun entities out (one entity tree per system id; ``docs/viewer.md``);
- :mod:`~amgcs.view.track`: one vehicle's buffered samples, trail and log, sent as columns;
- :mod:`~amgcs.view.geometry`: a mission's points and planned path, a lake's triangles;
- :mod:`~amgcs.view.server`: the sinks (native viewer, web viewer on 127.0.0.1, ``.rrd``,
  a running viewer) and :func:`open_viewer`.

Feeding it::

    fleet = Fleet()                       # amgcs.telemetry: one VehicleState per sysid
    for msg in messages:                  # decoded pymavlink messages
        state = fleet.feed(msg)
        if state is not None:
            viewer.log_state(state, msg.get_type())
"""

from __future__ import annotations

from amgcs.view.geometry import MissionGeometry, mission_geometry, triangulate_polygon
from amgcs.view.scene import APPLICATION_ID, MESSAGE_TYPES, PLOT_WINDOW_S, LiveViewer, vehicle_prefix
from amgcs.view.server import ViewerError, ViewerOptions, has_display, normalize_connect_url, open_viewer
from amgcs.view.track import FLUSH_S, TRAIL_DT_S

__all__ = [
    "APPLICATION_ID",
    "FLUSH_S",
    "MESSAGE_TYPES",
    "PLOT_WINDOW_S",
    "TRAIL_DT_S",
    "LiveViewer",
    "MissionGeometry",
    "ViewerError",
    "ViewerOptions",
    "has_display",
    "mission_geometry",
    "normalize_connect_url",
    "open_viewer",
    "triangulate_polygon",
    "vehicle_prefix",
]
