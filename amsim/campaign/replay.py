"""The commands that replay one campaign run in the SITL (``amsim run`` + ``amgcs``), for the
report's worst runs: the run's parameters written as ``DIR/replay/run-NNNNNN.params.toml`` (a
world file beside it when world values were swept), its first failure as the SITL's schedule
(``SIM_FAIL_*``: by time, ``SIM_FAIL_T_S``, or by mission item, ``SIM_FAIL_ITEM``;
docs/failures.md), and the ground station's part: ``amgcs fly`` of the mission, or for a step
campaign the arm / takeoff / go-to that ``amsim.campaign.step`` commands on the API and the
failures after it (``amgcs failure``, a step's failures are by time from its command).

A replay is a live run over MAVLink with the same parameters, world and seed: close to the
headless run, not bit for bit (the commands come on the wall clock)."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from amsim.campaign.spec import SENSORS_KEY, is_param_key, is_world_key
from amsim.campaign.worlds import world_path
from amsim.geo import Home
from amsim.params import Params, dump_toml, with_values

__all__ = ["replay_commands", "replay_html", "scheduled_failure"]

#: the SITL's speed-up in a mission's replay
REPLAY_SPEEDUP = 10
#: and in a step's: real time, so that the shell's sleeps are the step's sim times
STEP_SPEEDUP = 1


def replay_commands(camp: Any, row: dict[str, Any], folder: Path) -> str:
    """Write the run's parameters (and world) into ``folder``; the shell commands, run from
    the report's folder, that replay it in the SITL and record it for Rerun."""
    folder.mkdir(exist_ok=True)
    spec = camp.spec
    run = next(r for r in camp.runs if r.run == row["run"])
    values = run.value_map()
    step = spec.test is not None
    # a mission's first failure is the SITL's schedule; a step's go by amgcs after the go-to
    schedule, skipped = ({}, []) if step else scheduled_failure(spec.failures, values)
    params = with_values(Params(), {**{k: v for k, v in values.items() if is_param_key(k)}, **schedule})
    stem = f"run-{run.run:06d}"
    (folder / f"{stem}.params.toml").write_text(dump_toml(params), encoding="utf-8")
    world = (camp.worlds.write(run.world, values, folder / f"{stem}.world.json")
             if any(is_world_key(k) for k in values) else world_path(run.world))
    options = " --perfect-sensors" if values.get(SENSORS_KEY) else ""
    if spec.home is not None:
        options += f" --home {spec.home}"
    lines = [f"# not replayed (the SITL schedules one failure): {text}" for text in skipped]
    lines.append(f"amsim run --speedup {STEP_SPEEDUP if step else REPLAY_SPEEDUP} --state off --seed "
                 f"{run.seed} --params {folder.name}/{stem}.params.toml --world {world}{options} &")
    if step:
        lines += _step_commands(spec, params, values, stem, _step_start_s(spec, row))
    else:
        lines.append(f"amgcs fly {spec.mission} --save {stem}.rrd")
    return "\n".join(lines)


def replay_html(camp: Any, rows: list[dict[str, Any]], folder: Path) -> str:
    """The report's replay blocks of ``rows`` (a heading and the commands of each)."""
    return "".join(f"<h3>run {r['run']} ({html.escape(str(r['outcome']))}: {html.escape(str(r['reason']))})"
                   f"</h3><pre>{html.escape(replay_commands(camp, r, folder))}</pre>" for r in rows)


def scheduled_failure(failures: tuple, values: dict[str, float]) -> tuple[dict[str, float], list[str]]:
    """A mission's first failure as the SITL's schedule (``SIM_FAIL_*`` parameter values) and
    the failures left out, in words."""
    schedule: dict[str, float] = {}
    skipped = []
    for fail in failures:
        if schedule:
            skipped.append(fail.describe(values))
            continue
        schedule = {"SIM_FAIL_UNIT": float(fail.unit), "SIM_FAIL_TYPE": float(fail.kind),
                    "SIM_FAIL_INST": values.get(fail.key("instance"), 0.0)}
        if fail.trigger == "at_s":
            schedule["SIM_FAIL_T_S"] = values[fail.key("at_s")]
        else:
            schedule["SIM_FAIL_ITEM"] = values[fail.key("at_item")]
    return schedule, skipped


def _step_start_s(spec: Any, row: dict[str, Any]) -> float:
    """The sim time the campaign commanded the step at: the record ends ``time_limit_s`` after."""
    end = row.get("sim_time_s")
    if end is None or end != end:  # a refused run: nan
        return 0.0
    return round(max(0.0, float(end) - spec.time_limit_s), 3)


def _step_commands(spec: Any, params: Params, values: dict[str, float], stem: str,
                   start_s: float) -> list[str]:
    """Arm (a flying step: take off and hover), the go-to of Table 5's step from home, then
    the failures at their times after it (``amgcs failure``), on a SITL at 1x so that the
    shell's sleeps are sim time."""
    from amsim.campaign.step import HOVER_S, STEP_OFFSETS_M

    home = Home.parse(spec.home)
    dn, de, dd = STEP_OFFSETS_M[spec.test]
    lat, lon, _ = home.lla_from_ned(dn, de, 0.0)
    wall_s = spec.time_limit_s + (HOVER_S if spec.test == "fly" else 0.0) + 5.0
    goto = f"amgcs goto {lat:.7f} {lon:.7f}"
    lines = [f"# the campaign commanded the step at {start_s:.2f} s of sim time",
             f"amgcs watch --save {stem}.rrd --duration {wall_s:g} &", "amgcs arm"]
    if spec.test == "fly":
        alt = params.nav.takeoff_alt_m
        lines += [f"amgcs takeoff {alt:g}", f"sleep {HOVER_S:g}   # the hover", f"{goto} {alt - dd:g}"]
    else:
        lines.append(goto)
    waited = 0.0
    for at_s, fail in sorted((values[f.key("at_s")], f) for f in spec.failures):
        lines += [f"sleep {at_s - waited:g}",
                  f"amgcs failure {_unit_name(fail.unit)} {fail.kind.name} --instance "
                  f"{int(values.get(fail.key('instance'), 0.0))}"]
        waited = at_s
    return lines


def _unit_name(unit: Any) -> str:
    """``amgcs failure``'s name of a unit (MAVLink's: the link is MAVLINK_SIGNAL)."""
    return "MAVLINK_SIGNAL" if unit.name == "LINK" else unit.name
