"""Accuracy beside speed (a ``make bench`` row): our flying integrator against a tight
adaptive reference, the loops of ``tests/helpers/accuracy.py`` (which
``tests/test_accuracy.py`` asserts), here with their CPU times."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the checkout: tests.helpers

from amsim.params import Params
from tests.helpers.accuracy import (
    ATOL,
    ATT_GOAL_DEG,
    DURATION_S,
    MANOEUVRES,
    POS_GOAL_M,
    RATE_HZ,
    RTOL,
    Result,
    _hover_target,
    compare,
    run_ours,
    run_reference,
)


def run_all(duration_s: float = DURATION_S) -> list[Result]:
    p = Params()
    # compile / load the numba code outside the timed runs
    run_ours(_hover_target, p, 0.01)
    run_reference(_hover_target, p, 0.01)
    return [compare(name, fn, p, duration_s, dist) for name, (fn, dist) in MANOEUVRES.items()]


def main() -> list[Result]:
    print(f"accuracy: RK4 at {RATE_HZ:.0f} Hz vs solve_ivp DOP853 rtol {RTOL:g} atol {ATOL:g}, "
          f"same closed loop (controller {RATE_HZ:.0f} Hz, zero-order hold), {DURATION_S:.0f} s each")
    results = run_all()
    for r in results:
        ok = "ok" if r.pos_err_m <= POS_GOAL_M and r.att_err_deg <= ATT_GOAL_DEG else "ABOVE GOAL"
        print(f"  {r.name:13} max |dpos| {r.pos_err_m:.2e} m, max attitude {r.att_err_deg:.2e} deg   "
              f"(CPU: RK4 {r.ours_s:.2f} s, solve_ivp {r.ref_s:.1f} s, {r.ref_nfev} evaluations)   "
              f"goal 1 cm / 0.1 deg: {ok}")
    return results


if __name__ == "__main__":
    main()
