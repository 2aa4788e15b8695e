"""Campaign throughput (issue 14, "Speed"): headless runs of the headline mission.

1. One headless run in this process (``amsim.api.Simulation``: ``missions/fly_sail_drive.plan``
   in ``missions/worlds/breezy_lake.toml``, data-sheet sensors, seed 1), after a warm-up run:
   sim seconds per CPU second (``time.process_time``), goal >= 500x.
2. ``amsim campaign`` on ``CAMPAIGN_RUNS`` (default 12) seeds of the same mission, as a user runs
   it (a fresh process, cluster start-up included): on a local pool of 1 and of 2 workers, and
   on a real Dask cluster (``dask scheduler`` + two ``dask worker`` processes on loopback).
   Reported: wall time, runs per wall minute, and runs per CPU minute (the CPU time of every
   process of the run, from ``getrusage(RUSAGE_CHILDREN)``: the command, its workers, the
   cluster's processes). Goal: 1000 runs in <= 10 min on this machine (>= 100 runs/min).
   ``CAMPAIGN_POOLS`` (default ``one,two,dask``) picks among the three: the 1000-run figure is
   ``CAMPAIGN_RUNS=1000 CAMPAIGN_POOLS=two`` (about 9 minutes on two free cores).
3. Memory per worker: ``CAMPAIGN_RSS_RUNS`` (default 200) short runs (the ground hop, 30 s of
   sim, data-sheet sensors, one seed each) through the worker's own function
   (``amsim.campaign.run.run_one``) in this process: its resident set size after the first,
   after the last and the largest (``/proc/self/statm``); goal: flat.
4. Full size (in ``make bench``; ``CAMPAIGN_FULL=0`` leaves it out): both shipped specs,
   ``missions/campaigns/headline.toml`` (200 runs) and ``sail_gains.toml`` (45), on a local pool of
   2 workers: success rate with its Wilson interval, the slowest run, runs per CPU minute. About
   4 CPU minutes in all (~2 min on two free cores; RESULTS §17).
The machine is shared: the load average is printed with the figures.
"""

from __future__ import annotations

import os
import resource
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "fly_sail_drive.plan"
WORLD = ROOT / "missions" / "worlds" / "breezy_lake.toml"


def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def headless() -> None:
    from amsim.api import Simulation

    for seed in (0, 1):  # the first loads the compiled code
        sim = Simulation(world=str(WORLD), seed=seed, plan=str(MISSION))
        sim.arm()
        sim.start_mission()
        cpu0, wall0 = time.process_time(), time.perf_counter()
        outcome = sim.run_mission(timeout_s=900)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    rate = outcome.elapsed_s / cpu
    ok = "ok" if rate >= 500 else "BELOW GOAL"
    print(f"headless  {outcome.result.name} {outcome.elapsed_s:.1f} s of sim in {cpu:.2f} CPU s "
          f"({wall:.2f} s wall): {rate:.0f}x real time per CPU second   goal 500x: {ok}")


def _spec(folder: Path, runs: int) -> Path:
    path = folder / "bench.toml"
    path.write_text(f"""[campaign]
name = "bench"
mission = "{MISSION}"
world = "{WORLD}"
seeds = [0, {runs}]
time_limit_s = 600.0
""", encoding="utf-8")
    return path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _campaign(spec: Path, out: Path, *how: str) -> tuple[float, float]:
    cpu0, wall0 = _children_cpu_s(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "amsim.cli", "campaign", str(spec), "--out", str(out),
                    "--no-report", *how], check=True, cwd=ROOT, stderr=subprocess.DEVNULL)
    return time.perf_counter() - wall0, _children_cpu_s() - cpu0


def _dask_cluster(spec: Path, out: Path, folder: Path) -> tuple[float, float]:
    dask = str(Path(sys.executable).parent / "dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    cpu0, wall0 = _children_cpu_s(), time.perf_counter()
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    procs += [subprocess.Popen([dask, "worker", address, "--host", "127.0.0.1", "--nworkers", "1",
                                "--nthreads", "1", "--no-dashboard", "--local-directory",
                                str(folder / f"w{i}")], cwd=ROOT, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL) for i in range(2)]
    try:
        subprocess.run([sys.executable, "-m", "amsim.cli", "campaign", str(spec), "--out", str(out),
                        "--no-report", "--scheduler", address], check=True, cwd=ROOT,
                       stderr=subprocess.DEVNULL)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    return time.perf_counter() - wall0, _children_cpu_s() - cpu0


def _rss_mib() -> float:
    with open("/proc/self/statm", encoding="ascii") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def memory(runs: int) -> None:
    """RSS of this process (a worker's code path) over ``runs`` short runs."""
    from amsim.campaign.execute import Campaign
    from amsim.campaign.run import run_one
    from amsim.campaign.spec import load_spec

    with tempfile.TemporaryDirectory(prefix="amsim-bench-rss-") as tmp:
        spec = Path(tmp) / "rss.toml"
        spec.write_text(f"""[campaign]
mission = "{ROOT / 'missions' / 'ground_hop.plan'}"
world = "{WORLD}"
seeds = [0, {runs}]
time_limit_s = 30.0
""", encoding="utf-8")
        camp = Campaign(load_spec(spec), Path(tmp) / "out")
        rss, cpu0 = [], time.process_time()
        for task in camp.tasks(camp.runs):
            run_one(task)
            rss.append(_rss_mib())
        cpu = time.process_time() - cpu0
    grow = rss[-1] - rss[0]
    print(f"memory    {runs} ground-hop runs in one worker process ({cpu:.0f} CPU s): RSS after the first "
          f"{rss[0]:.1f} MiB, after the last {rss[-1]:.1f} MiB, max {max(rss):.1f} MiB, at run 10 "
          f"{rss[min(9, runs - 1)]:.1f} MiB   goal flat: {'ok' if grow < 0.05 * rss[0] + 5 else 'GROWS'}")


def full_size() -> None:
    """Both shipped specs at full size on a local pool of 2 workers."""
    from amsim.campaign.report import success_interval

    with tempfile.TemporaryDirectory(prefix="amsim-bench-full-") as tmp:
        for name in ("headline", "sail_gains"):
            spec = ROOT / "missions" / "campaigns" / f"{name}.toml"
            out = Path(tmp) / name
            wall, cpu = _campaign(spec, out, "--workers", "2")
            rows = _rows(out)
            ok = sum(r["outcome"] == "completed" for r in rows)
            rate, low, high = success_interval(ok, len(rows))
            slow = max(rows, key=lambda r: r["sim_time_s"])
            print(f"full      {name}: {len(rows)} runs, {100 * rate:.1f} % completed (Wilson 95 % "
                  f"{100 * low:.1f}-{100 * high:.1f} %), slowest run {slow['run']} (seed {slow['seed']}) "
                  f"{slow['sim_time_s']:.1f} s of sim ({slow['outcome']}); {wall:.0f} s wall, "
                  f"{60 * len(rows) / cpu:.1f} runs per CPU minute; load average {os.getloadavg()[0]:.1f}")


def _rows(out: Path) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(out / "results.parquet").to_pylist()


def main() -> None:
    runs = int(os.environ.get("CAMPAIGN_RUNS", "12"))
    print(f"campaign: load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    headless()
    memory(int(os.environ.get("CAMPAIGN_RSS_RUNS", "200")))
    if os.environ.get("CAMPAIGN_FULL", "1") == "1":
        full_size()
    with tempfile.TemporaryDirectory(prefix="amsim-bench-campaign-") as tmp:
        folder = Path(tmp)
        spec = _spec(folder, runs)
        pools = {
            "one": ("local, 1 worker", lambda: _campaign(spec, folder / "one", "--workers", "1")),
            "two": ("local, 2 workers", lambda: _campaign(spec, folder / "two", "--workers", "2")),
            "dask": ("dask scheduler + 2 workers", lambda: _dask_cluster(spec, folder / "dask", folder)),
        }
        chosen = os.environ.get("CAMPAIGN_POOLS", "one,two,dask").split(",")
        results = {pools[k][0]: pools[k][1]() for k in chosen}
        csvs = {(folder / k / "results.csv").read_text() for k in chosen}
        same = len(csvs) == 1
    for name, (wall, cpu) in results.items():
        print(f"campaign  {runs} headline runs, {name:27} {wall:6.1f} s wall, "
              f"{60 * runs / wall:6.1f} runs/min, {60 * runs / cpu:6.1f} runs per CPU minute")
    best = max(60 * runs / wall for wall, _ in results.values())
    print(f"campaign  rows equal on all {len(chosen)}: {same}; 1000 runs at the best rate: "
          f"{1000 / best:.1f} min"
          f"   goal <= 10 min: {'ok' if 1000 / best <= 10 else 'BELOW GOAL'}")


if __name__ == "__main__":
    main()
