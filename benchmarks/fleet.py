"""Many vehicles at 1x (issue 7): the largest fleet one core keeps at real time.

For each N a fresh child process (``python benchmarks/fleet.py --child N SCENARIO``) pins
itself to one core (``os.sched_setaffinity``, core 1 when there are two), builds the fleet
``amsim run --count N`` builds (``amsim.sitl.Fleet``: sysids 1..N, each vehicle streaming its
full default telemetry to its own UDP port, 14550 + 10 i on loopback, nobody listening; no
TCP), loads the compiled code with 1 s of sim time at ``--speedup 0``, then runs the real
loop (``Fleet.run``, paced against the wall clock, waiting on every socket) at ``--speedup 1``
for ``FLEET_WINDOW_S`` (default 20) seconds of sim time. Reported: achieved speed (sim / wall
time of the loop), the CPU time of the process over the window (``time.process_time``),
its share of the window, and the CPU time per sim second per vehicle.

Scenarios: ``idle`` (as started: on the ground, disarmed, DRIVE) and ``hover`` (every
vehicle armed and hovering at 2 m, the most expensive environment). N = 10, 25, 50, 75, 100,
then in steps of 25 while the last one held >= 0.95x (up to ``FLEET_MAX``, default 250).
The machine is shared: the load average is printed with the figures.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time

SIZES = (10, 25, 50, 75, 100)
HOLD = 0.95


def _child(n: int, scenario: str, window_s: float) -> dict:
    cores = sorted(os.sched_getaffinity(0))
    core = 1 if 1 in cores else cores[-1]
    os.sched_setaffinity(0, {core})
    from amsim.sitl import Fleet, SitlConfig

    fleet = Fleet(SitlConfig(urls=["udpout:127.0.0.1:14550"], speedup=0.0, duration_s=1.0), n)
    if scenario == "hover":
        for u in fleet.units:
            u.vehicle.arm()
            u.vehicle.takeoff(2.0)
    fleet.run()  # speedup 0: compiled code loaded, caches warm (the loop closes the links)
    # the same fleet again, opened afresh, now paced at 1x
    fleet2 = Fleet(SitlConfig(urls=["udpout:127.0.0.1:14550"], speedup=1.0,
                              duration_s=window_s + 3.0), n)
    if scenario == "hover":
        for u in fleet2.units:
            u.vehicle.arm()
            u.vehicle.takeoff(2.0)
    while fleet2.time_s < 3.0:  # (hover: climb to 2 m) before the window
        fleet2.step()
    t_sim0 = fleet2.time_s
    msgs0 = sum(u.messages_out for u in fleet2.units)
    t0, c0 = time.monotonic(), time.process_time()
    fleet2.run()
    wall, cpu = time.monotonic() - t0, time.process_time() - c0
    sim = fleet2.time_s - t_sim0
    msgs = sum(u.messages_out for u in fleet2.units) - msgs0
    return {"n": n, "scenario": scenario, "core": core, "sim_s": sim, "wall_s": wall, "cpu_s": cpu,
            "speed": sim / wall, "cpu_share": cpu / wall, "cpu_ms_per_sim_s_per_vehicle":
            1000.0 * cpu / (sim * n), "msgs_per_s": msgs / wall,
            "airborne": sum(u.vehicle.airborne for u in fleet2.units)}


def run_one(n: int, scenario: str, window_s: float) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", str(n), scenario, str(window_s)],
                         capture_output=True, text=True, timeout=600)
    if out.returncode != 0:
        raise RuntimeError(out.stderr)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    window_s = float(os.environ.get("FLEET_WINDOW_S", "20"))
    most = int(os.environ.get("FLEET_MAX", "250"))
    scenarios = os.environ.get("FLEET_SCENARIOS", "idle,hover").split(",")
    print(f"fleet  {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, python "
          f"{platform.python_version()}; one core; 1x for {window_s:g} s of sim time per N; "
          f"full default telemetry per vehicle to its own UDP port")
    for scenario in scenarios:
        largest = 0
        sizes = list(SIZES)
        i = 0
        while i < len(sizes):
            n = sizes[i]
            r = run_one(n, scenario, window_s)
            ok = r["speed"] >= HOLD
            largest = n if ok else largest
            load = os.getloadavg()[0]
            print(f"fleet  {scenario:5} N={n:3}: {r['speed']:.3f}x  CPU {100 * r['cpu_share']:5.1f} % of "
                  f"the core, {r['cpu_ms_per_sim_s_per_vehicle']:.2f} ms CPU per sim s per vehicle, "
                  f"{r['msgs_per_s']:.0f} msgs/s, airborne {r['airborne']}  (load {load:.1f})"
                  f"{'' if ok else '  < 0.95x'}", flush=True)
            if i == len(sizes) - 1 and ok and n + 25 <= most:
                sizes.append(n + 25)
            i += 1
        print(f"fleet  {scenario}: largest N holding >= {HOLD}x: {largest}   goal 50: "
              f"{'ok' if largest >= 50 else 'BELOW GOAL'}", flush=True)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        print(json.dumps(_child(int(sys.argv[2]), sys.argv[3], float(sys.argv[4]))))
    else:
        main()
