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

``FLEET_SIZES=10,50`` replaces the list of N. ``FLEET_PROCESSES`` (default ``1,2``): each
N also split over two processes, as ``amsim run --count N --processes 2`` does (two
children with ``--instance-offset``, each pinned to its own core): the speed is the slower
child's, the CPU the sum of both.

``python benchmarks/fleet.py --split [idle|hover]`` times one vehicle's control period part by
part without a profiler (the vehicle step, the onboard log, telemetry built, encoding, sending,
reading), robust to a loaded machine (the periods above the 90th percentile left out).

``python benchmarks/fleet.py --profile [N]`` (default 50) profiles a hovering fleet with
cProfile over 10 s of sim time at ``--speedup 0`` and says where the time goes: the vehicle
step (physics, sensors, estimator, autopilot), telemetry (choosing and building the due
messages, encoding them), the sockets (sendto, polling), the rest of the loop.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import time

SIZES = (10, 25, 50, 75, 100)
HOLD = 0.95


def _child(n: int, scenario: str, window_s: float, offset: int = 0, core: int | None = None) -> dict:
    cores = sorted(os.sched_getaffinity(0))
    if core is None or core not in cores:
        core = 1 if 1 in cores else cores[-1]
    os.sched_setaffinity(0, {core})
    from amsim.sitl import Fleet, SitlConfig

    fleet = Fleet(SitlConfig(urls=["udpout:127.0.0.1:14550"], speedup=0.0, duration_s=1.0), n,
                  offset=offset)
    if scenario == "hover":
        for u in fleet.units:
            u.vehicle.arm()
            u.vehicle.takeoff(2.0)
    fleet.run()  # speedup 0: compiled code loaded, caches warm (the loop closes the links)
    # the same fleet again, opened afresh, now paced at 1x
    fleet2 = Fleet(SitlConfig(urls=["udpout:127.0.0.1:14550"], speedup=1.0,
                              duration_s=window_s + 3.0), n, offset=offset)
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


def run_one(n: int, scenario: str, window_s: float, processes: int = 1) -> dict:
    """N vehicles in ``processes`` children (contiguous shares, one core each, started
    together as the supervisor of ``--processes`` starts them)."""
    from amsim.supervisor import shares

    parts = shares(n, processes)
    procs = [subprocess.Popen([sys.executable, __file__, "--child", str(p.count), scenario, str(window_s),
                               str(p.offset), str(k % (os.cpu_count() or 1))],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for k, p in enumerate(parts)]
    results = []
    for proc in procs:
        out, err = proc.communicate(timeout=900)
        if proc.returncode != 0:
            raise RuntimeError(err)
        results.append(json.loads(out.strip().splitlines()[-1]))
    if len(results) == 1:
        return results[0]
    cpu, sim = sum(r["cpu_s"] for r in results), min(r["sim_s"] for r in results)
    return {"n": n, "scenario": scenario, "processes": len(results), "sim_s": sim,
            "speed": min(r["speed"] for r in results), "cpu_share": sum(r["cpu_share"] for r in results),
            "cpu_ms_per_sim_s_per_vehicle": 1000.0 * cpu / (sim * n),
            "msgs_per_s": sum(r["msgs_per_s"] for r in results),
            "airborne": sum(r["airborne"] for r in results)}


def profile(n: int, sim_s: float = 10.0) -> None:
    """Where a hovering fleet's time goes (cProfile, ``--speedup 0``, one core)."""
    import cProfile
    import pstats

    cores = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {1 if 1 in cores else cores[-1]})
    from amsim.sitl import Fleet, SitlConfig

    def fleet_of(duration_s: float) -> Fleet:
        f = Fleet(SitlConfig(urls=["udpout:127.0.0.1:14550"], speedup=0.0, duration_s=duration_s), n)
        for u in f.units:
            u.vehicle.arm()
            u.vehicle.takeoff(2.0)
        return f

    fleet_of(1.0).run()  # compiled code loaded
    fleet = fleet_of(3.0 + sim_s)
    while fleet.time_s < 3.0:
        fleet.step()
    prof = cProfile.Profile()
    c0 = time.process_time()
    prof.enable()
    fleet.run()
    prof.disable()
    cpu = time.process_time() - c0
    stats = pstats.Stats(prof)
    total = sum(tt for (_, _, tt, _, _) in stats.stats.values())

    def cum(*names: str) -> float:
        """Cumulative time of the functions ``file:name`` (the first match of each)."""
        out = 0.0
        for want in names:
            path, _, func = want.rpartition(":")
            for (file, _, fn), (_, _, _, ct, _) in stats.stats.items():
                if fn == func and file.endswith(path):
                    out += ct
                    break
        return out

    parts = {
        "vehicle step (Simulation.step)": cum("amsim/simulation.py:step"),
        "onboard log (LogServices.update)": cum("amsim/mavlink/log_services.py:update"),
        "telemetry due + built (MavlinkVehicle.tick_outgoing)": cum("amsim/mavlink/vehicle.py:tick_outgoing"),
        "encoding (Codec.encode_all)": cum("amsim/mavlink/dialect.py:encode_all"),
        "sending (LinkSet.broadcast)": cum("amsim/mavlink/links.py:broadcast"),
        "reading the links (Sitl.serve_pending)": cum("amsim/sitl.py:serve_pending"),
        "watcher sync (SocketWatcher.sync)": cum("amsim/mavlink/sockets.py:sync"),
        "one wait over every socket (SocketWatcher.wait)": cum("amsim/mavlink/sockets.py:wait"),
    }
    print(f"profile  {n} vehicles hovering, {sim_s:g} s of sim time at --speedup 0, one core: "
          f"{cpu:.2f} s CPU = {1000 * cpu / (sim_s * n):.2f} ms CPU per sim s per vehicle "
          f"(under cProfile; load {os.getloadavg()[0]:.1f})")
    for name, t in parts.items():
        print(f"profile    {name:45} {t:7.2f} s  {100 * t / total:5.1f} %")
    print(f"profile    (profiled total {total:.2f} s; the top 15 by own time:)")
    stats.sort_stats("tottime").print_stats(15)


def split(scenario: str, periods: int = 500, runs: int = 5) -> None:
    """Where one vehicle's control period goes, part by part, without a profiler: the loop's
    own steps timed with ``time.perf_counter`` (one vehicle, one core; each part the mean of
    the periods below its 90th percentile — a preempted period is left out —, the best of
    ``runs`` runs). The reading is timed as a lone vehicle reads (every period); in a fleet a
    vehicle without input is not read at all (one wait over every socket per pass)."""
    cores = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {1 if 1 in cores else cores[-1]})
    from amsim.sitl import Sitl, SitlConfig

    clock, keep = time.perf_counter, int(periods * 0.9)
    best: dict[str, float] = {}
    for _ in range(runs):
        u = Sitl(SitlConfig(urls=["udpout:127.0.0.1:14550"], speedup=0.0))
        if scenario == "hover":
            u.vehicle.arm()
            u.vehicle.takeoff(2.0)
        for _ in range(150):
            u.step()
        tick = getattr(u.mav, "tick_outgoing", u.mav.tick)  # (main before 2026-12-18: tick)
        times: dict[str, list[float]] = {k: [] for k in ("vehicle", "log", "telemetry", "encoding",
                                                         "sending", "reading")}
        for _ in range(periods):
            t0 = clock()
            u.simulation.step()
            t1 = clock()
            u.logs.update()
            t2 = clock()
            msgs = tick()
            t3 = clock()
            data = u.codec.encode_all(msgs) if msgs else b""
            t4 = clock()
            if msgs:
                u.links.broadcast(data)
            t5 = clock()
            u.serve_links()
            t6 = clock()
            for k, d in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5), strict=True):
                times[k].append(d)
        u.close()
        for k, ds in times.items():
            best[k] = min(best.get(k, math.inf), 1e6 * sum(sorted(ds)[:keep]) / keep)
    print(f"split  {scenario}, one vehicle, us per 20 ms period: "
          + ", ".join(f"{k} {v:.1f}" for k, v in best.items())
          + f"; all but the vehicle {sum(best.values()) - best['vehicle']:.1f} "
          f"(load {os.getloadavg()[0]:.1f})")


def main() -> None:
    window_s = float(os.environ.get("FLEET_WINDOW_S", "20"))
    most = int(os.environ.get("FLEET_MAX", "250"))
    scenarios = os.environ.get("FLEET_SCENARIOS", "idle,hover").split(",")
    splits = [int(p) for p in os.environ.get("FLEET_PROCESSES", "1,2").split(",")]
    print(f"fleet  {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, python "
          f"{platform.python_version()}; one core; 1x for {window_s:g} s of sim time per N; "
          f"full default telemetry per vehicle to its own UDP port")
    for processes in splits:
        for scenario in scenarios:
            _scan(scenario, processes, window_s, most)


def _scan(scenario: str, processes: int, window_s: float, most: int) -> None:
    """N = 10, 25, ..., then +25 while it holds 1x: one line each, then the largest."""
    largest = 0
    sizes = [int(n) for n in os.environ["FLEET_SIZES"].split(",")] if "FLEET_SIZES" in os.environ \
        else list(SIZES)
    where = "one core" if processes == 1 else f"{processes} processes"
    i = 0
    while i < len(sizes):
        n = sizes[i]
        r = run_one(n, scenario, window_s, processes)
        ok = r["speed"] >= HOLD
        largest = n if ok else largest
        load = os.getloadavg()[0]
        print(f"fleet  {scenario:5} {where:11} N={n:3}: {r['speed']:.3f}x  CPU {100 * r['cpu_share']:5.1f} % "
              f"of a core, {r['cpu_ms_per_sim_s_per_vehicle']:.2f} ms CPU per sim s per vehicle, "
              f"{r['msgs_per_s']:.0f} msgs/s, airborne {r['airborne']}  (load {load:.1f})"
              f"{'' if ok else '  < 0.95x'}", flush=True)
        if i == len(sizes) - 1 and ok and n + 25 <= most:
            sizes.append(n + 25)
        i += 1
    print(f"fleet  {scenario} on {where}: largest N holding >= {HOLD}x: {largest}", flush=True)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        extra = [int(a) for a in sys.argv[5:7]]
        print(json.dumps(_child(int(sys.argv[2]), sys.argv[3], float(sys.argv[4]), *extra)))
    elif len(sys.argv) > 1 and sys.argv[1] == "--split":
        for name in sys.argv[2:] or ["idle", "hover"]:
            split(name)
    elif len(sys.argv) > 1 and sys.argv[1] == "--profile":
        profile(int(sys.argv[2]) if len(sys.argv) > 2 else 50)
    else:
        main()
