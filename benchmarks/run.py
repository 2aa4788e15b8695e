"""``make bench``: how fast the simulation runs, printed as figures.

Simulated seconds per wall-clock second, single process, for each environment's model with
its controller at the vehicle's physics rate (400 Hz), stepped in the chunks the vehicle
loop uses (one call per 20 ms of sim time, i.e. per 50 Hz telemetry tick) and in one long
call. Goals (issue 2): flying >= 200x, ground and water >= 500x.
"""

from __future__ import annotations

import math
import platform
import time

import numpy as np

from amsim import closed_loop
from amsim.control import drive as drive_ctl
from amsim.control import fly as fly_ctl
from amsim.control import sail as sail_ctl
from amsim.params import Params, kernel
from amsim.physics import air

RATE_HZ = 400.0
SIM_S = 200.0


def _bench(step_chunk, chunk_steps: int) -> float:
    """Sim seconds per wall second of ``step_chunk(n)`` called until SIM_S is simulated."""
    step_chunk(chunk_steps)  # compile / warm up
    total = round(SIM_S * RATE_HZ)
    t0 = time.perf_counter()
    done = 0
    while done < total:
        step_chunk(chunk_steps)
        done += chunk_steps
    return done / RATE_HZ / (time.perf_counter() - t0)


def main() -> None:
    p = Params()
    ap, gp, wp = kernel(p.air), kernel(p.ground), kernel(p.water)
    fk, dk, sk, lk = kernel(p.fly), kernel(p.drive), kernel(p.sail), kernel(p.limits)
    dt = 1.0 / RATE_HZ
    m, Iz = p.air.mass_kg, p.air.Izz_kg_m2

    state = {}

    def fly(n):
        x = state.get("fly")
        if x is None:
            x = np.zeros(16)
            x[12:16] = air.hover_rotor_speed(ap)
        x, _, _, _ = closed_loop.run_fly(x, fly_ctl.make_target(2, 2, -2), np.zeros(fly_ctl.N_CTRL),
                                      np.zeros(3), fk, lk, ap, dt, n, False)
        state["fly"] = x

    def drive(n):
        x = state.get("drive", np.array([0.0, 0.0, math.pi]))
        x, _, _ = closed_loop.run_drive(x, drive_ctl.make_target(8, 8), np.zeros(1), dk, lk, gp,
                                        dt, n, False)
        state["drive"] = x

    def sail(n):
        x = state.get("sail", np.zeros(6))
        x, _, _ = closed_loop.run_sail(x, sail_ctl.make_target(5, 5), np.zeros(1), np.zeros(5),
                                       sk, lk, wp, m, Iz, dt, n, False)
        state["sail"] = x

    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}")
    print(f"physics {RATE_HZ:.0f} Hz, {SIM_S:.0f} s simulated per figure")
    goals = {"fly": 200.0, "drive": 500.0, "sail": 500.0}
    for name, fn in (("fly", fly), ("drive", drive), ("sail", sail)):
        chunked = _bench(fn, 8)
        state.clear()
        bulk = _bench(fn, 4000)
        state.clear()
        ok = "ok" if chunked >= goals[name] else "BELOW GOAL"
        print(f"{name:6} {chunked:10.0f}x real time (8-step chunks, 50 Hz telemetry)  "
              f"{bulk:10.0f}x (10 s chunks)   goal {goals[name]:.0f}x: {ok}")
    bench_sitl()
    bench_pacing()
    bench_mavlink()
    bench_issue7()
    bench_fleet()
    bench_fleet_mission()
    bench_gcs()
    bench_campaign()


def bench_campaign() -> None:
    """Headless runs and ``amsim campaign`` throughput, local pool and a Dask cluster
    (benchmarks/campaign.py; figures kept in benchmarks/RESULTS.md)."""
    import campaign  # benchmarks/ is on sys.path: this file runs as a script

    campaign.main()


def bench_issue7() -> None:
    """Accuracy, RotorPy side by side, ``--speedup`` (benchmarks/{accuracy,rotorpy_compare,
    speedup}.py; figures kept in benchmarks/RESULTS.md)."""
    import accuracy  # benchmarks/ is on sys.path: this file runs as a script
    import rotorpy_compare
    import speedup

    print(f"machine: {speedup.machine()}")
    accuracy.main()
    rotorpy_compare.main()
    speedup.main()


def bench_gcs() -> None:
    """Mission transfers with amgcs and MAVProxy, and the cost of the live Rerun view
    (benchmarks/gcs.py; figures kept in benchmarks/RESULTS.md)."""
    import gcs  # benchmarks/ is on sys.path: this file runs as a script

    gcs.main()


def bench_fleet() -> None:
    """The largest fleet (``amsim run --count N``) one core keeps at 1x (benchmarks/fleet.py;
    figures kept in benchmarks/RESULTS.md)."""
    import fleet  # benchmarks/ is on sys.path: this file runs as a script

    fleet.main()


def bench_fleet_mission() -> None:
    """The headline mission flown by 100 vehicles at once at 1x in two processes
    (benchmarks/fleet_mission.py; figures kept in benchmarks/RESULTS.md)."""
    import fleet_mission  # benchmarks/ is on sys.path: this file runs as a script

    fleet_mission.report()


def bench_sitl() -> None:
    """Sim speed of the whole SITL (vehicle + default telemetry to one UDP GCS), speedup 0."""
    import socket

    from amsim.sitl import Sitl, SitlConfig

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
        gcs.bind(("127.0.0.1", 0))
        gcs.setblocking(False)
        port = gcs.getsockname()[1]
        for duration_s in (2.0, 100.0):  # the first run loads the compiled flying code
            sitl = Sitl(SitlConfig(urls=[f"udpout:127.0.0.1:{port}"], speedup=0.0,
                                   duration_s=duration_s))
            sitl.vehicle.arm()
            sitl.vehicle.takeoff(2.0)
            t0 = time.perf_counter()
            sitl.run()
            wall = time.perf_counter() - t0
    rate = sitl.vehicle.time_s / wall
    ok = "ok" if rate >= 100 else "BELOW GOAL"
    print(f"sitl   {rate:10.0f}x real time flying, default telemetry to one UDP GCS "
          f"({sitl.messages_out / wall:.0f} msgs/s)   goal 100x: {ok}")


def bench_pacing(speedup: float = 10.0, duration_s: float = 30.0) -> None:
    """How closely ``Sitl.run`` keeps ``--speedup``: the ground-hop mission of tests/test_fleet.py
    (whose lockstep test runs it at 10x and, since issue 12, no longer asserts the wall time)."""
    import socket
    from pathlib import Path

    from amsim import mission_files as missions
    from amsim.sitl import Sitl, SitlConfig

    plan = Path(__file__).resolve().parent.parent / "missions" / "ground_hop.plan"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
        gcs.bind(("127.0.0.1", 0))
        port = gcs.getsockname()[1]
        sitl = Sitl(SitlConfig(urls=[f"udpout:127.0.0.1:{port}"], speedup=speedup, seed=4,
                               duration_s=duration_s))
        sitl.vehicle.set_mission(missions.load(plan).items)
        sitl.vehicle.arm()
        sitl.vehicle.start_mission()
        t0 = time.perf_counter()
        sitl.run()
        wall = time.perf_counter() - t0
    want = duration_s / speedup
    ok = "ok" if wall >= 0.9 * want else "NOT PACED"
    print(f"pacing {duration_s:.0f} s sim at --speedup {speedup:g}: {wall:.2f} s wall "
          f"(paced: {want:.2f} s; {duration_s / wall:.1f}x)   goal >= 90 % of paced: {ok}")


def bench_mavlink() -> None:
    """COMMAND_LONG -> COMMAND_ACK round trip and a 1000-item mission upload/download, over
    TCP on loopback against a real ``amsim run`` at 1x (pymavlink as the GCS)."""
    import os
    import socket
    import statistics
    import subprocess
    import sys

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "amsim.cli", "run", "--tcp", f"127.0.0.1:{port}",
                             "--out", "udpout:127.0.0.1:9", "--speedup", "1", "--state", "off"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(200):
            try:
                conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=250,
                                                  source_component=190, retries=0)
                break
            except OSError:
                time.sleep(0.1)
        conn.wait_heartbeat(timeout=30)
        M = conn.mav
        lat_ms = []
        for _ in range(300):
            t0 = time.perf_counter()
            M.command_long_send(1, 1, 512, 0, 1, 0, 0, 0, 0, 0, 0)  # REQUEST_MESSAGE SYS_STATUS
            while True:
                m = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=2)
                if m is None or m.command == 512:
                    break
            lat_ms.append((time.perf_counter() - t0) * 1000)
        lat_ms.sort()
        p50, p99 = statistics.median(lat_ms), lat_ms[int(0.99 * len(lat_ms)) - 1]
        ok = "ok" if p99 < 5.0 else "BELOW GOAL"
        print(f"ack    COMMAND_LONG->COMMAND_ACK p50 {p50:.2f} ms, p99 {p99:.2f} ms at 1x "
              f"(300 commands, TCP)   goal p99 < 5 ms: {ok}")
        n = 1000
        t0 = time.perf_counter()
        M.mission_count_send(1, 1, n, 0)
        while True:
            m = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True,
                                timeout=5)
            if m is None or m.get_type() == "MISSION_ACK":
                break
            M.mission_item_int_send(1, 1, m.seq, 3, 16, int(m.seq == 0), 1, 0, 0.5, 0, 0,
                                    473977420 + m.seq, 85455940, 2.0, 0)
        up = n / (time.perf_counter() - t0)
        result = "accepted" if m is not None and m.type == 0 else "FAILED"
        t0 = time.perf_counter()
        M.mission_request_list_send(1, 1, 0)
        conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=5)
        for seq in range(n):
            M.mission_request_int_send(1, 1, seq, 0)
            conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=5)
        down = n / (time.perf_counter() - t0)
        ok = "ok" if up > 1000 else "BELOW GOAL"
        print(f"mission upload {up:.0f} items/s ({result}), download {down:.0f} items/s, "
              f"1000 items, TCP, one item in flight   goal upload > 1000/s: {ok}")
        t0 = time.perf_counter()
        count = 0
        while time.perf_counter() - t0 < 5.0:
            if conn.recv_match(blocking=True, timeout=1) is not None:
                count += 1
        print(f"telemetry {count / 5.0:.0f} messages/s received at 1x with the default rates")
    finally:
        proc.terminate()
        proc.wait(timeout=5)


if __name__ == "__main__":
    main()
