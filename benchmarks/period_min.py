"""The headline mission's CPU cost robust to a shared machine's neighbours (RESULTS §15).

Runs ``missions/fly_sail_drive.plan`` in ``missions/worlds/breezy_lake.toml`` (seed 1) 1 + K
times in this process (the first loads the compiled code), each control period timed with
``time.thread_time_ns`` around ``Simulation._period``, and prints the sum over the periods of
each period's smallest time across the K runs (every run is bit-identical, so period i is the
same work in each) beside the median run's total. Usage: ``python period_min.py [K]``.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from campaign import MISSION, WORLD

from amsim.api import Simulation


def main(k: int) -> None:
    runs = []
    clock = time.thread_time_ns
    for r in range(k + 1):
        sim = Simulation(world=str(WORLD), seed=1, plan=str(MISSION))
        sim.arm()
        sim.start_mission()
        first, times = len(sim._events), []
        while sim._mission_verdict(first) is None:
            t0 = clock()
            sim._period()
            times.append(clock() - t0)
        if r:
            runs.append(times)
    n = min(len(t) for t in runs)
    a = np.array([t[:n] for t in runs], dtype=float)
    print(f"periods {n}  sum of per-period min {a.min(axis=0).sum() / 1e9:.3f} s  "
          f"(median run {np.median(a.sum(axis=1)) / 1e9:.3f} s)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
