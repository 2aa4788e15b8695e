"""Table 5 reproduced: every row against the paper, deviations asserted as our values."""

from __future__ import annotations

import csv
import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from amsim import paper
from amsim.metrics import step_metrics
from amsim.params import Params
from amsim.physics.water import CaModel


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


@pytest.mark.parametrize(("run", "axis"), _held("steady_state_time_s"))
def test_steady_state_time_within_30pct(runs, run, axis):
    """Table 5's steady-state time against our 5 % settling time (amsim.metrics)."""
    row = _row(runs, run, axis)
    ours, theirs = row.ours.steady_state_time_s, row.paper[5]
    assert abs(ours - theirs) <= 0.3 * theirs, f"{run} {axis}: {ours:.2f} vs {theirs}"


@pytest.mark.parametrize(("run", "axis"), _held("overshoot_pct"))
def test_overshoot_within_3pp(runs, run, axis):
    row = _row(runs, run, axis)
    assert abs(row.ours.overshoot_pct - row.paper[6]) <= 3.0


def test_steady_state_time_is_the_5pct_settling_time():
    """First order, s = 1 - exp(-t/tau): inside 5 % from tau ln 20, inside 2 % from
    tau ln 50; a response that leaves the band again has none."""
    tau, t = 2.0, np.arange(0, 30, 0.001)
    m = step_metrics(t, 4.0 * (1 - np.exp(-t / tau)), 4.0)
    assert m.steady_state_time_s == pytest.approx(tau * math.log(20), abs=2e-3)
    assert m.settling_time_s == pytest.approx(tau * math.log(50), abs=2e-3)
    # second order, zeta = 0.72 (3.8 % overshoot): inside the 5 % band from the first
    # 95 % crossing on, while the 2 % band is entered after the overshoot
    zeta, wd = 0.72, math.sqrt(1 - 0.72**2)
    y = 1 - np.exp(-zeta * t) * (np.cos(wd * t) + zeta / wd * np.sin(wd * t))
    m = step_metrics(t, y, 1.0)
    assert 3.0 < m.overshoot_pct < 5.0
    assert m.steady_state_time_s == t[np.nonzero(y >= 0.95)[0][0]]
    assert m.settling_time_s > t[np.argmax(y)]
    # leaving the band before the end of the run: no steady state
    m = step_metrics(t, np.where(t < 29.0, 1 - np.exp(-t), 1.2), 1.0)
    assert math.isnan(m.steady_state_time_s)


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
        assert math.isnan(s.steady_state_time_s) or s.steady_state_time_s > 30.0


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


def _sail_with(model: CaModel) -> paper.PaperRun:
    p = Params()
    return paper.with_rows(paper.run_sail(
        dataclasses.replace(p, water=dataclasses.replace(p.water, ca_model=float(model)))))


@pytest.fixture(scope="module")
def sail_models() -> dict[CaModel, paper.PaperRun]:
    return {m: _sail_with(m) for m in CaModel}


def test_sail_without_c_a_gives_table5(sail_models):
    """No C_A (WTR_CA_MODEL 2): every sail row within the tolerances the other rows are
    held to, and overshoot and final value much closer: final within 1 %, overshoot < 1 %
    (paper 0), rise within 10 %, delay within 15 %, steady-state time within 30 %."""
    run = sail_models[CaModel.NONE]
    assert run.deviations == {}
    for row in run.rows:
        o, p = row.ours, row.paper
        assert abs(o.final - p[2]) <= 0.01 * p[2]
        assert o.overshoot_pct < 1.0
        assert abs(o.rise_time_s - p[3]) <= 0.10 * p[3]
        assert abs(o.delay_time_s - p[4]) <= 0.15 * p[4]
        assert abs(o.steady_state_time_s - p[5]) <= 0.30 * p[5]


def test_sail_with_c_a_as_printed_misses_table5(sail_models):
    """The hypothesis that eq. 31 as printed (no Munk moment with Table 2) gives the
    paper's sail rows fails: it overshoots more than Fossen's and circles the goal."""
    printed, fossen = sail_models[CaModel.AS_PRINTED], sail_models[CaModel.FOSSEN]
    for axis in ("X", "Y"):
        a, f = _row({"s": printed}, "s", axis).ours, _row({"s": fossen}, "s", axis).ours
        assert a.overshoot_pct > f.overshoot_pct > 3.0
        assert math.isnan(a.steady_state_time_s)
        assert ("sail", axis, "overshoot_pct") in printed.deviations
    assert _row({"s": printed}, "s", "Y").ours.final < 4.0


def test_sail_default_is_fossen(runs, sail_models):
    """`amsim paper`'s main sail run uses the parameters' C_A: Fossen by default."""
    main, fossen = runs["sail"], sail_models[CaModel.FOSSEN]
    for name, col in main.columns.items():
        np.testing.assert_array_equal(col, fossen.columns[name], err_msg=name)
    assert main.label == paper.CA_MODEL_LABELS[CaModel.FOSSEN]
    assert main.deviations == paper.SAIL_DEVIATIONS[CaModel.FOSSEN]


def test_as_printed_heading_has_a_slow_mode():
    """The eigenvalue arithmetic behind the as-printed deviation: the yaw moment
    -X_udot u v with the turn's sway is extra yaw damping, the heading creeps."""
    p = Params()
    w, m, Iz = p.water, p.air.mass_kg, p.air.Izz_kg_m2
    u0 = p.limits.sail_force_max_N / -w.X_u_kg_s
    m22, m33 = m - w.Y_vdot_kg, Iz - w.N_rdot_kg_m2
    k_r, k_psi = p.sail.K_ppsidot, p.sail.K_ppsidot * p.sail.K_ppsi
    A = np.array([
        [w.Y_v_kg_s / m22, -(m - w.X_udot_kg) * u0 / m22, 0.0],
        [-w.X_udot_kg * u0 / m33, (w.N_r_kg_m2_s - k_r) / m33, -k_psi / m33],
        [0.0, 1.0, 0.0],
    ])
    ev = np.linalg.eigvals(A)
    slow = ev[np.abs(ev.imag) < 1e-9].real
    assert slow.size == 1 and -0.17 < slow[0] < -0.16  # time constant 6 s
    osc = ev[np.abs(ev.imag) > 1e-9][0]
    assert osc.real == pytest.approx(-1.133, abs=1e-3)
    assert abs(osc.imag) == pytest.approx(0.844, abs=1e-3)


def test_cli_prints_table_and_writes_csv(tmp_path):
    out = subprocess.run([sys.executable, "-m", "amsim.cli", "paper", "--csv", str(tmp_path)],
                         capture_output=True, text=True, check=True).stdout
    lines = out.splitlines()
    for run, axis in ROWS:
        assert any(line.startswith(f"{run:6} {axis:4}") for line in lines)
    # the sail rows under all three C_A models, each block captioned
    for model in CaModel:
        assert f"  sail with {paper.CA_MODEL_LABELS[model]}:" in lines
    assert sum(line.startswith("sail   X ") for line in lines) == 3
    assert "steady s (5%)" in lines[0]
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
