"""Table 5 reproduced: every row against the paper, deviations asserted as our values."""

from __future__ import annotations

import csv
import math
import subprocess
import sys

import pytest

from amsim import paper
from amsim.params import Params


@pytest.fixture(scope="module")
def runs() -> dict[str, paper.PaperRun]:
    return {r.name: r for r in paper.run_all(Params())}


ROWS = sorted(paper.PAPER_TABLE5)


def _row(runs, run, axis):
    return next(r for r in runs[run].rows if r.axis == axis)


@pytest.mark.parametrize(("run", "axis"), ROWS)
def test_final_value_within_2pct(runs, run, axis):
    row = _row(runs, run, axis)
    target = row.paper[1]
    if (run, axis, "final") in paper.DEVIATIONS:
        # the boat circles the goal (see DEVIATIONS): it stays within 0.6 m of it
        assert abs(row.ours.final - target) < 0.6
        return
    assert abs(row.ours.final - target) <= 0.02 * abs(target)


def _held(metric):
    """The rows held to the paper's ``metric``; the others are in DEVIATIONS."""
    return [(r, a) for r, a in ROWS if (r, a, metric) not in paper.DEVIATIONS]


@pytest.mark.parametrize(("run", "axis", "metric"),
                         [(r, a, m) for m in ("rise_time_s", "delay_time_s") for r, a in _held(m)])
def test_rise_and_delay_within_30pct(runs, run, axis, metric):
    row = _row(runs, run, axis)
    ours = getattr(row.ours, metric)
    theirs = row.paper[3 if metric == "rise_time_s" else 4]
    assert abs(ours - theirs) <= 0.3 * theirs, f"{run} {axis} {metric}: {ours:.2f} vs {theirs}"


@pytest.mark.parametrize(("run", "axis"), _held("overshoot_pct"))
def test_overshoot_within_3pp(runs, run, axis):
    row = _row(runs, run, axis)
    assert abs(row.ours.overshoot_pct - row.paper[6]) <= 3.0


def test_documented_deviations(runs):
    """Each deviation is asserted at our value, with the arithmetic of DEVIATIONS."""
    p = Params()
    # fly Z delay: thrust-limited climb; the 50 % point cannot come before full-thrust time
    a_max = (p.limits.thrust_max_N - p.air.mass_kg * p.air.g_m_s2) / p.air.mass_kg
    t_min = math.sqrt(2 * 1.0 / a_max)
    assert t_min > 0.7 * 1.3
    z = _row(runs, "fly", "Z").ours
    assert t_min <= z.delay_time_s <= t_min + 0.1
    # sail: underdamped heading -> the boat weaves and overshoots, then circles the goal
    for axis in ("X", "Y"):
        s = _row(runs, "sail", axis).ours
        assert 3.0 < s.overshoot_pct < 15.0
        assert math.isnan(s.settling_time_s) or s.settling_time_s > 30.0


def test_sail_heading_mode_is_underdamped():
    """The eigenvalue arithmetic behind the sail deviation, from Table 2-3 values."""
    import numpy as np

    p = Params()
    w, m, Iz = p.water, p.air.mass_kg, p.air.Izz_kg_m2
    u0 = p.limits.sail_force_max_N / -w.X_u_kg_s  # 0.35 m/s at full pump thrust
    m22, m33 = m - w.Y_vdot_kg, Iz - w.N_rdot_kg_m2
    k_r, k_psi = p.sail.K_ppsidot, p.sail.K_ppsidot * p.sail.K_ppsi
    A = np.array([
        [w.Y_v_kg_s / m22, -(m - w.X_udot_kg) * u0 / m22, 0.0],
        [-(w.X_udot_kg - w.Y_vdot_kg) * u0 / m33, (w.N_r_kg_m2_s - k_r) / m33, -k_psi / m33],
        [0.0, 1.0, 0.0],
    ])
    ev = np.linalg.eigvals(A)
    osc = ev[np.abs(ev.imag) > 1e-9][0]
    zeta = -osc.real / abs(osc)
    assert 0.15 < zeta < 0.3


def test_cli_prints_table_and_writes_csv(tmp_path):
    out = subprocess.run([sys.executable, "-m", "amsim.cli", "paper", "--csv", str(tmp_path)],
                         capture_output=True, text=True, check=True).stdout
    for run, axis in ROWS:
        assert any(line.startswith(f"{run:6} {axis:4}") for line in out.splitlines())
    for name in paper.RUN_NAMES:
        with (tmp_path / f"{name}.csv").open() as fh:
            rows = list(csv.reader(fh))
        assert tuple(rows[0]) == paper.COLUMNS
        assert len(rows) > 1000
        assert float(rows[1][0]) == 0.0


def test_cli_rejects_bad_params_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[fly]\nK_pz = 'fast'\n")
    res = subprocess.run([sys.executable, "-m", "amsim.cli", "paper", "--params", str(bad)],
                         capture_output=True, text=True)
    assert res.returncode != 0
    assert "bad.toml" in res.stderr and "K_pz" in res.stderr
    assert "Traceback" not in res.stderr


def test_only_own_actuators_move(runs):
    cols = runs["drive"].columns
    for name in ("A_rotor_rad_s", "B_rotor_rad_s", "G_pump_N", "H_pump_N"):
        assert not cols[name].any()
    cols = runs["sail"].columns
    for name in ("A_rotor_rad_s", "E_wheel_rad_s", "F_wheel_rad_s"):
        assert not cols[name].any()
