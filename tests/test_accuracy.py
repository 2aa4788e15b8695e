"""Issue 7: our flying integrator (RK4 at 400 Hz) against solve_ivp (DOP853, rtol 1e-9) over
10 s of hover, step and spin, in the same closed loop (controller at 400 Hz, zero-order hold):
position within 1 cm, attitude within 0.1 deg. The loops live in ``tests/helpers/accuracy.py``;
``benchmarks/accuracy.py`` prints them as a ``make bench`` row."""

import pytest

from tests.helpers import accuracy

pytest.importorskip("scipy")


@pytest.mark.parametrize("name", list(accuracy.MANOEUVRES))
def test_rk4_matches_tight_reference(name):
    target_at, disturbed = accuracy.MANOEUVRES[name]
    r = accuracy.compare(name, target_at, duration_s=accuracy.DURATION_S, disturbed=disturbed)
    assert r.pos_err_m <= accuracy.POS_GOAL_M, r
    assert r.att_err_deg <= accuracy.ATT_GOAL_DEG, r


def test_the_manoeuvres_move_the_robot():
    """The comparison is not vacuous: the step goes 2 m, the spin turns, the hover recovers."""
    from amsim.params import Params

    p = Params()
    step = accuracy.run_ours(accuracy.MANOEUVRES["step 2 m"][0], p)
    assert step[-1, 0] == pytest.approx(2.0, abs=0.05)
    spin = accuracy.run_ours(accuracy.MANOEUVRES["spin 1 rad/s"][0], p)
    assert spin[-1, 5] > 8.0
    hover = accuracy.run_ours(accuracy.MANOEUVRES["hover"][0], p, disturbed=True)
    assert abs(hover[0, 3]) > 0.08 > abs(hover[-1, 3])
