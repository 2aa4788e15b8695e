"""``amsim campaign`` with ``[[failures]]`` (a pump dead at a time, a rotor slow at a mission
item: the rows change, the same on 1 and 2 workers) and step campaigns (Table 5's
point-to-point tests commanded to the vehicle: with perfect sensors the rows are
``amsim.paper``'s runs; with the data-sheet sensors a distribution; the report against the
paper's figures)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from amsim.campaign.execute import Campaign
from amsim.campaign.run import run_one
from amsim.campaign.spec import load_spec
from amsim.cli import main

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ROOT / "missions"

# the paper's sailing step as a mission (5 m north, 5 m east) from the default lake's centre,
# a pump (G: actuator 7) off at 5 s or at 500 s (after the end: never)
PUMP = f"""
[campaign]
name = "pump"
mission = "{MISSIONS / 'campaigns' / 'sail_step.plan'}"
home = [47.397742, 8.5463888, 488.0]
seeds = [0, 2]
time_limit_s = 60.0

[[failures]]
unit = "MOTOR"
kind = "OFF"
instance = 7

[grid]
"failures.1.at_s" = [5.0, 500.0]
"""

# the ground hop (take off, two waypoints, land, drive home) with every rotor slow when item 2
# (the second waypoint) starts
HOP = f"""
[campaign]
mission = "{MISSIONS / 'ground_hop.plan'}"
seeds = [1, 2]
time_limit_s = 60.0
perfect_sensors = true

[[failures]]
unit = "MOTOR"
kind = "SLOW"
at_item = 2
"""


def _spec(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _campaign(*args: str) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "amsim.cli", "campaign", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc


def _rows(out: Path) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(out / "results.parquet").to_pylist()


def _runs(spec_path: Path, out: Path) -> list[dict]:
    """Every run of a spec in this process (the worker's function), in order."""
    camp = Campaign(load_spec(spec_path), out)
    return [run_one(task) for task in camp.tasks(camp.runs)]


# ------------------------------------------------------------------ bad specs
@pytest.mark.parametrize(("body", "key"), [
    (PUMP.replace('unit = "MOTOR"\n', ""), "failures.1.unit: missing"),
    (PUMP.replace('unit = "MOTOR"', 'unit = "PUMP"'), "failures.1.unit: unknown unit 'PUMP'"),
    (PUMP.replace('kind = "OFF"', 'kind = "SLOWLY"'), "failures.1.kind: unknown kind"),
    (PUMP.replace('kind = "OFF"', 'kind = "GARBAGE"'), "failures.1.kind: MOTOR does not simulate GARBAGE"),
    (PUMP.replace("instance = 7", "instance = 9"), "failures.1.instance: expected a whole instance 0..8"),
    (PUMP.replace("instance = 7", "instanse = 7"), "failures.1.instanse: unknown key"),
    (PUMP.replace('"failures.1.at_s"', '"failures.2.at_s"'), "failures.1.at_s: give at_s"),
    (PUMP.replace("instance = 7", "instance = 7\nat_s = 3.0"),
     "failures.1.at_s: set in the failure and swept"),
    (PUMP.replace("instance = 7", "instance = 7\nat_item = 1"), "failures.1.at_s: give at_s"),
    (PUMP.replace("[5.0, 500.0]", "[-5.0]"), "grid.failures.1.at_s: expected 0 <= at_s"),
    (HOP + '\n[grid]\n"failures.1.at_item" = [1.0]\n', "failures.1.at_item: set in the failure and swept"),
    (HOP.replace("at_item = 2\n", "") + '\n[grid]\n"failures.1.at_item" = [1.5]\n',
     "grid.failures.1.at_item: expected a whole mission item"),
    (PUMP + '\n[params]\n"failures.1.kind" = 1\n', "params.failures.1.kind: 'kind' is not a failure's value"),
    ("failures = 3\n" + PUMP.split("[[failures]]")[0], "failures: expected [[failures]] tables"),
    ("[campaign]\nkind = \"step\"\ntest = \"swim\"\n", "campaign.test: expected one of fly, drive, sail"),
    ("[campaign]\nkind = \"steps\"\n", "campaign.kind: expected one of mission, step"),
    (f"[campaign]\nkind = \"step\"\ntest = \"sail\"\nmission = \"{MISSIONS / 'ground_hop.plan'}\"\n",
     "campaign.mission: a step campaign runs Table 5's step"),
    ("[campaign]\nkind = \"step\"\ntest = \"fly\"\n[[failures]]\nunit = \"GPS\"\nat_item = 1\n",
     "failures: a step has no mission items"),
])
def test_bad_failure_or_step_spec_is_one_line_naming_the_key(tmp_path: Path, body: str, key: str) -> None:
    spec = _spec(tmp_path, body)
    result = CliRunner().invoke(main, ["campaign", str(spec), "--out", str(tmp_path / "out")])
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Error: {spec}: "), result.output
    assert key in lines[0], lines[0]


# ------------------------------------------------------------------ failures
def test_pump_failure_at_a_time_changes_the_row_the_same_on_any_workers(tmp_path: Path) -> None:
    spec = _spec(tmp_path, PUMP)
    _campaign(str(spec), "--out", str(tmp_path / "two"), "--workers", "2")
    rows = _rows(tmp_path / "two")
    assert [(r["seed"], r["failures.1.at_s"]) for r in rows] == [(0, 5.0), (1, 5.0), (0, 500.0), (1, 500.0)]
    for dead in rows[:2]:  # the pump off at 5 s: HOLD, the boat drifts to a stop short of the goal
        assert dead["outcome"] == "interrupted" and dead["failures_injected"] == 1, dead
        assert "left AUTO for HOLD; failure MOTOR 7 OFF at 5 s (injected at 5.00 s)" in dead["reason"]
        assert dead["sim_time_s"] == pytest.approx(5.02, abs=0.025) and dead["items_reached"] == 0
    for healthy in rows[2:]:
        assert healthy["outcome"] == "completed" and healthy["failures_injected"] == 0, healthy
        assert healthy["items_reached"] == 1 and healthy["distance_water_m"] > 5.0
    assert rows[0]["distance_water_m"] < 2.0
    assert rows[0] != rows[1]  # another seed, other sensor noise
    page = (tmp_path / "two" / "report.html").read_text()
    assert "Success rate: 50.0 % (2 of 4)" in page and "failures.1.at_s" in page
    from amsim.params import load_toml

    replay = load_toml(tmp_path / "two" / "replay" / "run-000000.params.toml").sim  # the SITL's schedule
    assert (replay.fail_unit, replay.fail_type, replay.fail_instance, replay.fail_time_s) == (101, 1, 7, 5.0)
    _campaign(str(spec), "--out", str(tmp_path / "one"), "--workers", "1", "--no-report")
    assert (tmp_path / "one" / "results.csv").read_text() == (tmp_path / "two" / "results.csv").read_text()


def test_failure_at_a_mission_item(tmp_path: Path) -> None:
    """Every rotor slow when item 2 starts: the vehicle lands there (LAND) instead of going on."""
    slow, = _runs(_spec(tmp_path, HOP), tmp_path / "a")
    healthy, = _runs(_spec(tmp_path, HOP.split("[[failures]]")[0], "b.toml"), tmp_path / "b")
    assert healthy["outcome"] == "completed" and healthy["failures_injected"] == 0
    assert slow["outcome"] == "interrupted" and "left AUTO for LAND" in slow["reason"], slow
    assert "failure MOTOR 0 SLOW at item 2" in slow["reason"] and slow["failures_injected"] == 1
    assert slow["items_reached"] == 2 < healthy["items_reached"]  # items 0 and 1 reached


def test_failure_at_a_mission_item_is_replayed_by_the_sitl_schedule(tmp_path: Path) -> None:
    """The report's replay schedules the failure by item (SIM_FAIL_ITEM) in the parameters
    file ``amsim run --params`` reads: the vehicle flown with that file alone (no campaign
    schedule) breaks at the same item, within the campaign's 0.1 s slice, and lands."""
    from amsim.api import MissionResult, Simulation
    from amsim.campaign.report import write_report
    from amsim.params import load_toml

    (tmp_path / "out").mkdir()
    camp = Campaign(load_spec(_spec(tmp_path, HOP)), tmp_path / "out")
    rows = [run_one(task) for task in camp.tasks(camp.runs)]
    page = write_report(camp, rows).read_text()
    slow = rows[0]
    params_file = tmp_path / "out" / "replay" / f"run-{slow['run']:06d}.params.toml"
    assert f"--seed {slow['seed']} --params replay/{params_file.name}" in page
    params = load_toml(params_file)
    assert (params.sim.fail_unit, params.sim.fail_type, params.sim.fail_item, params.sim.fail_time_s) \
        == (101, 5, 2, -1)
    sim = Simulation(params, seed=slow["seed"], perfect_sensors=True, plan=MISSIONS / "ground_hop.plan")
    sim.arm()
    sim.start_mission()
    outcome = sim.run_mission(timeout_s=60.0)
    assert outcome.result is MissionResult.INTERRUPTED and "LAND" in outcome.reason, outcome
    assert sim.mission_progress.current == 2 and sim.vehicle.failures.active
    injected_s = float(slow["reason"].split("injected at ")[1].split(" s")[0])
    said = [e for e in sim.events if e.text.startswith("Failure: every motor failed (slow)")]
    assert said and abs(said[0].time_s - injected_s) <= 0.12, (said, injected_s)


# ------------------------------------------------------------------ steps
@pytest.mark.parametrize("test", ["fly", "drive", "sail"])
def test_step_with_perfect_sensors_is_the_paper_run(tmp_path: Path, test: str) -> None:
    """The vehicle in the calm default world with perfect sensors steps as ``amsim paper``'s
    controller-and-model run (Table 5's rows) to within a control period."""
    from amsim.paper import run_all

    row, = _runs(_spec(tmp_path, f'[campaign]\nkind = "step"\ntest = "{test}"\nperfect_sensors = true\n'),
                 tmp_path / "out")
    assert row["outcome"] == "completed", row
    paper, = run_all(names=[test])
    assert len(paper.rows) == {"fly": 3, "drive": 2, "sail": 2}[test]
    for r in paper.rows:
        a, m = r.axis.lower(), r.ours
        assert row[f"{a}_final_m"] == pytest.approx(m.final, abs=0.01)
        for metric in ("rise_time_s", "delay_time_s", "steady_state_time_s"):
            assert row[f"{a}_{metric}"] == pytest.approx(getattr(m, metric), abs=0.045), (a, metric)
        assert row[f"{a}_overshoot_pct"] == pytest.approx(m.overshoot_pct, abs=0.5)
        assert row[f"{a}_error_m"] == pytest.approx(abs(m.final - m.target), abs=0.01)
    assert 0.0 < row["max_track_error_m"] < 2.0 and row["energy_wh"] > 0.0  # drive: the turn from 180°


def test_sail_step_refused_on_land(tmp_path: Path) -> None:
    row, = _runs(_spec(tmp_path, '[campaign]\nkind = "step"\ntest = "sail"\n'
                                 'home = [47.397742, 8.545594, 488.0]\n'), tmp_path / "out")
    assert row["outcome"] == "refused" and "starts in water, the vehicle is in ground" in row["reason"]
    assert math.isnan(row["x_rise_time_s"])


def test_shipped_sail_gain_sweep_is_a_step_campaign_with_its_report(tmp_path: Path) -> None:
    """The first runs of missions/campaigns/sail_gains.toml: Table 5's metrics per seed (the
    data-sheet sensors: a distribution), the report against the paper's figures."""
    spec = load_spec(MISSIONS / "campaigns" / "sail_gains.toml")
    assert (spec.kind, spec.test, spec.run_count) == ("step", "sail", 45)
    out = tmp_path / "out"
    _campaign(str(spec.source), "--out", str(out), "--runs", "3", "--workers", "2")
    rows = _rows(out)
    assert [(r["seed"], r["SAIL_KP_PSI"], r["SAIL_KP_PSID"]) for r in rows] == [(0, 0.5, 0.1), (1, 0.5, 0.1),
                                                                              (2, 0.5, 0.1)]
    assert all(r["outcome"] == "completed" and 5.0 < r["y_delay_time_s"] < 40.0 for r in rows), rows
    assert len({r["x_final_m"] for r in rows}) == 3  # the seeds' sensor noise: three responses
    header = (out / "results.csv").read_text().splitlines()[0]
    assert header.startswith("run,seed,world,NAV_WP_RADIUS,SAIL_KP_PSI,SAIL_KP_PSID,outcome,reason")
    assert "x_steady_state_time_s" in header and "y_overshoot_pct" in header
    page = (out / "report.html").read_text()
    assert "Table 5's sail step" in page and "<td>rise time (s)</td><td>17.6</td>" in page
    from amsim.campaign.report_step import STEP_FIGURES

    for figure in STEP_FIGURES:
        assert f'src="{figure}"' in page and (out / figure).stat().st_size > 1000


def test_shipped_headline_campaign_at_a_small_size(tmp_path: Path) -> None:
    """The first run of missions/campaigns/headline.toml (seed 0, calm): the whole mission."""
    spec = MISSIONS / "campaigns" / "headline.toml"
    assert load_spec(spec).run_count == 200
    out = tmp_path / "out"
    _campaign(str(spec), "--out", str(out), "--runs", "1", "--workers", "1")
    row, = _rows(out)
    assert (row["seed"], row["wind.speed_m_s"], row["outcome"]) == (0, 0.0, "completed"), row
    assert row["items_reached"] == row["items_total"] == 9 and row["legs"] >= 5
    assert all(row[f"distance_{env}_m"] > 5.0 for env in ("air", "ground", "water"))
    assert "Success rate: 100.0 % (1 of 1)" in (out / "report.html").read_text()


def test_step_with_a_failure_after_the_command(tmp_path: Path) -> None:
    """A pump off 5 s after the sail step's command: HOLD, the boat stops short."""
    text = ('[campaign]\nkind = "step"\ntest = "sail"\nperfect_sensors = true\n'
            '[[failures]]\nunit = "MOTOR"\ninstance = 8\nat_s = 5.0\n')
    (tmp_path / "out").mkdir()
    camp = Campaign(load_spec(_spec(tmp_path, text)), tmp_path / "out")
    row, = [run_one(task) for task in camp.tasks(camp.runs)]
    assert row["outcome"] == "interrupted" and row["failures_injected"] == 1, row
    assert row["reason"].startswith("MOTOR 8 OFF at 5 s (injected at ")
    assert row["x_final_m"] < 2.5 and math.isnan(row["x_steady_state_time_s"])
    # the report's replay: the SITL at 1x, arm, the go-to of the step from home, the pump 5 s later
    import html

    from amsim.campaign.report import write_report
    from amsim.campaign.spec import STEP_HOMES
    from amsim.geo import Home

    page = html.unescape(write_report(camp, [row]).read_text())
    replay = page[page.index("Replay in the SITL"):]
    lat, lon, _ = Home.parse(STEP_HOMES["sail"]).lla_from_ned(5.0, 5.0, 0.0)
    lines = replay[replay.index("<pre>") + 5:replay.index("</pre>")].splitlines()
    assert lines[0].startswith(f"amsim run --speedup 1 --state off --seed {row['seed']} --params replay/")
    assert "--perfect-sensors" in lines[0] and f"--home {STEP_HOMES['sail']}" in lines[0]
    assert lines[2].startswith("amgcs watch --save run-000000.rrd --duration 45")
    assert lines[3:] == ["amgcs arm", f"amgcs goto {lat:.7f} {lon:.7f}", "sleep 5",
                         "amgcs failure MOTOR OFF --instance 8"], lines
    from amsim.params import load_toml

    assert load_toml(tmp_path / "out" / "replay" / "run-000000.params.toml").sim.fail_unit == -1
