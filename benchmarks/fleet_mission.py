"""The headline mission flown by a swarm at once (issue 16): N vehicles of ``amsim run --count N``
in AUTO at 1x, staggered homes, every one flying, landing on water, sailing, beaching, driving and
flying home; how many complete and whether the swarm held real time.

``python benchmarks/fleet_mission.py [N] [PROCESSES]`` (default 100 vehicles in 2 processes, each
pinned to its own core, as ``amsim run --count N --processes 2`` splits them). Vehicle i's home is
``--count``'s: 5 i m east of the default home. Each flies ``missions/fly_sail_drive.plan`` turned
to run north instead of east (north and east swapped: the same legs and distances) and moved 5 i m
east with its home, in a world whose lake is a strip 20-100 m north of the homes across the whole
line (the default world's lake runs 20-100 m east of its one home; a line of homes cannot share it).
The vehicles are the SITL's (``amsim.sitl.Fleet``: full default telemetry to their own UDP ports,
nobody listening) and get their mission, arming and AUTO in-process, as benchmarks/fleet.py's
hover does; the loop is the real one, paced at ``--speedup 1`` for ``FLEET_MISSION_S`` (default
340) s of sim time, after compiled code was loaded at ``--speedup 0`` (``FLEET_MISSION_SPEEDUP``
paces it faster, to try the script).

Reported: vehicles completed, the slowest completion (sim s), the achieved speed (sim / wall of the
slower process), CPU per sim s per vehicle, the load average (the machine is shared).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PLAN = ROOT / "missions" / "fly_sail_drive.plan"
SPACING_M = 5.0  # amsim run --count: vehicle i's home is 5 i m east of --home


def strip_world(count: int, path: Path) -> Path:
    """A calm world, flat ground at 488 m, a lake 20-100 m north of the default home from 30 m
    west of the first home to 30 m east of the last."""
    from amsim.geo import Home

    home = Home()
    east_m = SPACING_M * (count - 1) + 30.0
    corners = [(20.0, -30.0), (20.0, east_m), (100.0, east_m), (100.0, -30.0), (20.0, -30.0)]
    ring = []
    for n, e in corners:
        lat, lon, _ = home.lla_from_ned(n, e, 0.0)
        ring.append(f"[{lon:.7f}, {lat:.7f}]")
    path.write_text(f"""description = "a lake strip north of a line of {count} homes (fleet_mission.py)"
[ground]
altitude_m = 488.0
[[water]]
name = "strip"
level_alt_m = 488.0
[water.geometry]
type = "Polygon"
coordinates = [[{", ".join(ring)}]]
""", encoding="utf-8")
    return path


def mission_of(instance: int) -> tuple:
    """The headline mission turned north and moved with vehicle ``instance``'s home."""
    from amsim.geo import Home
    from amsim.mission_files.files import load

    home = Home()
    items = []
    for item in load(PLAN).items:
        if item.x == 0 and item.y == 0:
            items.append(item)
            continue
        n, e, _ = home.ned_from_lla(item.x / 1e7, item.y / 1e7, home.alt_m)
        lat, lon, _ = home.lla_from_ned(e, n + SPACING_M * instance, 0.0)  # north <-> east, then east
        items.append(replace(item, x=round(lat * 1e7), y=round(lon * 1e7)))
    return tuple(items)


def _child(count: int, offset: int, total: int, world: str, sim_s: float, core: int) -> dict:
    if core in os.sched_getaffinity(0):
        os.sched_setaffinity(0, {core})
    from amsim.sitl import Fleet, SitlConfig

    def fleet_of(speedup: float, duration_s: float, n: int) -> Fleet:
        f = Fleet(SitlConfig(urls=["udpout:127.0.0.1:14550"], speedup=speedup, duration_s=duration_s,
                             world_path=Path(world)), n, offset=offset)
        for k, u in enumerate(f.units):
            u.vehicle.set_mission(mission_of(offset + k))
            u.vehicle.arm()
            u.vehicle.start_mission()
        return f

    fleet_of(0.0, 2.0, 1).run()  # compiled code loaded
    fleet = fleet_of(float(os.environ.get("FLEET_MISSION_SPEEDUP", "1")), sim_s, count)
    ends: dict[int, float] = {}
    passes = [0]

    def stopped() -> bool:
        """Note each vehicle's sim time of completion (every 25th pass); stop when all are done."""
        passes[0] += 1
        if passes[0] % 25 == 0:
            for k, u in enumerate(fleet.units):
                if k not in ends and u.vehicle.mission_done:
                    ends[k] = fleet.time_s
        return fleet.stop_requested or len(ends) == count

    t0, c0 = time.monotonic(), time.process_time()
    fleet.run(stopped=stopped)
    wall, cpu = time.monotonic() - t0, time.process_time() - c0
    return {"count": count, "completed": len(ends), "sim_s": fleet.time_s, "wall_s": wall, "cpu_s": cpu,
            "slowest_s": max(ends.values(), default=float("nan"))}


def main(total: int, processes: int) -> dict:
    from amsim.supervisor import shares

    sim_s = float(os.environ.get("FLEET_MISSION_S", "340"))
    with tempfile.TemporaryDirectory() as tmp:
        world = strip_world(total, Path(tmp) / "strip.toml")
        parts = shares(total, processes)
        procs = [subprocess.Popen([sys.executable, __file__, "--child", str(p.count), str(p.offset),
                                   str(total),
                                   str(world), str(sim_s), str(k % (os.cpu_count() or 1))],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for k, p in enumerate(parts)]
        results = []
        for proc in procs:
            out, err = proc.communicate(timeout=3 * sim_s + 600)
            if proc.returncode != 0:
                raise RuntimeError(err)
            results.append(json.loads(out.strip().splitlines()[-1]))
    sim = min(r["sim_s"] for r in results)
    cpu = sum(r["cpu_s"] for r in results)
    return {"vehicles": total, "processes": processes, "completed": sum(r["completed"] for r in results),
            "slowest_completion_s": max(r["slowest_s"] for r in results), "sim_s": sim,
            "speed": min(r["sim_s"] / r["wall_s"] for r in results),
            "cpu_ms_per_sim_s_per_vehicle": 1000.0 * cpu / (sim * total),
            "load_average": os.getloadavg()}


def report(total: int = 100, processes: int = 2) -> dict:
    """Run :func:`main` and print its line (``make bench``)."""
    r = main(total, processes)
    print(f"fleet mission: {r['completed']} of {r['vehicles']} vehicles completed the headline mission "
          f"(slowest {r['slowest_completion_s']:.1f} s of sim) in {r['processes']} processes at "
          f"{r['speed']:.2f}x real time (goal >= 0.95x); {r['cpu_ms_per_sim_s_per_vehicle']:.1f} ms CPU "
          f"per sim s per vehicle; load average {r['load_average'][0]:.1f}")
    return r


if __name__ == "__main__":
    if sys.argv[1:2] == ["--child"]:
        c, o, t, w, s, core = sys.argv[2:8]
        print(json.dumps(_child(int(c), int(o), int(t), w, float(s), int(core))))
    else:
        print(json.dumps(report(*(int(a) for a in sys.argv[1:3]))))
