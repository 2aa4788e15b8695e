"""The status screen (``amgcs status``, ``amgcs watch``): a :class:`VehicleState` as lines of text."""

from __future__ import annotations

from amgcs.telemetry.state import VehicleState

__all__ = ["format_status"]


def _fmt(value: float | None, spec: str, unit: str = "") -> str:
    if value is None:
        return "-"
    return f"{value:{spec}}{unit}"


def _mission(state: VehicleState) -> str:
    if state.mission_state is None:
        return "-"
    if state.mission_total:
        return f"item {state.mission_seq} of {state.mission_total} ({state.mission_state})"
    return state.mission_state


def _battery(state: VehicleState) -> str:
    if state.battery_v is None:
        return "-"
    battery = f"{state.battery_v:.2f} V"
    if state.battery_a is not None:
        battery += f", {state.battery_a:.2f} A"
    if state.battery_pct is not None:
        battery += f", {state.battery_pct}%"
    if state.battery_used_mah is not None:
        battery += f", {state.battery_used_mah:.0f} mAh used"
    return battery


def _gps(state: VehicleState) -> str:
    gps = state.gps_fix or "-"
    if state.gps_satellites is not None:
        gps += f", {state.gps_satellites} satellites"
    if state.gps_hdop is not None:
        gps += f", HDOP {state.gps_hdop:.1f}"
    return gps


def format_status(state: VehicleState, texts: int = 5) -> list[str]:
    """One screen of what matters, as lines of text."""
    armed = "-" if state.armed is None else ("ARMED" if state.armed else "disarmed")
    pos = "-" if state.lat_deg is None else f"{state.lat_deg:.7f}, {state.lon_deg:.7f}"
    lines = [
        f"vehicle      system {state.sysid if state.sysid is not None else '-'}"
        f", time {_fmt(state.time_s, '.1f', ' s')}",
        f"mode         {state.mode or '-'}",
        f"environment  {state.environment or '-'}"
        + (f" ({state.landed_state})" if state.landed_state else ""),
        f"armed        {armed}",
        f"position     {pos}",
        f"altitude     {_fmt(state.alt_rel_m, '.1f', ' m')} above home"
        f", {_fmt(state.alt_amsl_m, '.1f', ' m')} AMSL",
        f"speed        {_fmt(state.groundspeed_m_s, '.2f', ' m/s')} ground"
        f", {_fmt(state.climb_m_s, '.2f', ' m/s')} climb"
        f", heading {_fmt(state.heading_deg, '.0f', '°')}",
        f"battery      {_battery(state)}",
        f"GPS          {_gps(state)}",
        f"mission      {_mission(state)}",
    ]
    shown = state.texts[-texts:] if texts else ()
    lines.append("messages     " + ("-" if not shown else ""))
    for t in shown:
        when = _fmt(t.time_s, '.1f', ' s')
        lines.append(f"  {when:>9}  {t.severity_name:<8} {t.text}")
    return lines
