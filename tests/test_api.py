"""The Python API (amsim.api, docs/api.md): every python block of docs/api.md runs (the first
one prints what the page shows), and the API's promises: determinism bit for bit, reset,
parameters checked as PARAM_SET, one error type, disturbances, legs from the truth, the
outcomes of a mission run. In process, on sim time."""

from __future__ import annotations

import contextlib
import io
import itertools
import math
import re

import numpy as np
import pytest

from amsim import mission_files
from amsim.api import (
    CONTROL_PERIOD_S,
    Environment,
    Home,
    MissionPlan,
    MissionResult,
    Mode,
    Params,
    Result,
    Simulation,
    SimulationError,
    Stop,
    World,
)
from amsim.geofence import FenceCircle
from amsim.legs import Leg
from amsim.mavlink.dialect import mavlink
from amsim.mission_files import MissionItem
from tests.helpers.sitl import ROOT

DOC = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
BLOCKS = re.findall(r"```python\n(.*?)```", DOC, re.S)
HEADLINE = ROOT / "missions" / "fly_sail_drive.plan"
HOP = ROOT / "missions" / "ground_hop.plan"


# --- docs/api.md ------------------------------------------------------------------------------


def _exec_block(code: str, name: str) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, name, "exec"), {"__name__": "docs_api"})
    return out.getvalue()


def test_the_page_has_its_example_first_and_blocks_to_run():
    assert len(BLOCKS) >= 6
    assert "missions/fly_sail_drive.plan" in BLOCKS[0] and "format_legs" in BLOCKS[0]


@pytest.mark.parametrize("index", range(len(BLOCKS)), ids=lambda i: f"block{i}")
def test_every_python_block_of_docs_api_runs(index, monkeypatch):
    monkeypatch.chdir(ROOT)  # the page's paths are from the repository's root
    printed = _exec_block(BLOCKS[index], f"docs/api.md python block {index}")
    if index == 0:  # the example prints what the page shows, digit for digit
        shown = re.search(r"prints.*?```text\n(.*?)```", DOC, re.S)
        assert shown is not None
        assert printed == shown.group(1)


def test_the_readme_shows_the_pages_example():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"## Python API.*?```python\n(.*?)```", readme, re.S)
    assert block is not None and "docs/api.md" in readme
    example = BLOCKS[0].splitlines()
    for line in filter(None, block.group(1).splitlines()):
        assert any(line in shown for shown in example), line


# --- determinism and reset --------------------------------------------------------------------


def _trace(sim: Simulation, seconds: float) -> list[bytes]:
    """Truth and estimate after every period, as raw bytes (bit-for-bit comparison)."""
    out = []
    for _ in range(round(seconds / CONTROL_PERIOD_S)):
        sim.step()
        out.append(sim.vehicle.x.tobytes() + np.asarray(sim.vehicle.xe).tobytes())
    return out


def _headline_run(sim: Simulation) -> list[bytes]:
    sim.arm()
    sim.start_mission()
    trace = _trace(sim, 6.0)
    sim.gust((1.0, -2.0, 0.5), duration_s=4.0)  # the same disturbance at the same sim time
    return trace + _trace(sim, 36.0)  # into the lake: water since ~28 s


def test_same_inputs_same_trajectory_bit_for_bit_and_a_reset_run_too():
    a = Simulation(seed=4, plan=HEADLINE)
    b = Simulation(seed=4, plan=HEADLINE)
    first = _headline_run(a)
    assert a.environment is Environment.WATER  # the run crossed air and water
    assert _headline_run(b) == first
    assert a.events == b.events and a.legs == b.legs
    a.reset()
    assert _headline_run(a) == first
    other = Simulation(seed=5, plan=HEADLINE)  # the noise differs: so does the flight
    assert _headline_run(other) != first


def test_reset_comes_back_to_the_start():
    sim = Simulation({"NAV_FLY_SPD": 1.5}, seed=2, plan=HOP)
    start_truth, start_events = sim.truth, sim.events
    sim.set_param("NAV_FLY_SPD", 3.0)
    sim.arm()
    sim.start_mission()
    sim.gust((0.0, 3.0, 0.0), duration_s=100.0)
    sim.run_for(5)
    assert sim.legs and sim.time_s > 4.9
    sim.reset()
    assert sim.time_s == 0.0 and sim.seed == 2 and not sim.armed and sim.mode is Mode.DRIVE
    assert sim.get_param("NAV_FLY_SPD") == 1.5  # the creation's parameters
    assert sim.truth == start_truth and sim.events == start_events
    assert sim.legs == () and sim.wind_ned_m_s == (0.0, 0.0, 0.0)
    assert len(sim.mission) == 5  # the plan loaded last stays
    sim.reset(seed=9)
    assert sim.seed == 9 and sim.vehicle.world.seed == 9


# --- parameters -------------------------------------------------------------------------------


def test_parameters_from_params_a_toml_file_or_names(tmp_path):
    assert Simulation().params == Params()
    assert Simulation({"NAV_FLY_SPD": 1.25}).params.nav.fly_speed_m_s == 1.25
    path = tmp_path / "p.toml"
    path.write_text("[params]\nAIR_MASS = 4.1\n[nav]\nfly_speed_m_s = 1.75\n")
    sim = Simulation(path)
    assert (sim.get_param("AIR_MASS"), sim.get_param("NAV_FLY_SPD")) == (4.1, 1.75)
    path.write_text("[params]\nAIR_MASS = true\n")
    with pytest.raises(SimulationError, match=r"p.toml: \[params\] AIR_MASS: True is not a number"):
        Simulation(str(path))
    with pytest.raises(SimulationError, match="unknown parameter 'NOPE'"):
        Simulation({"NOPE": 1.0})
    with pytest.raises(SimulationError, match="expected Params"):
        Simulation(42)


def test_set_param_is_checked_as_param_set_and_takes_effect():
    sim = Simulation(perfect_sensors=True)
    sim.set_param("NAV_TKO_ALT", 1.5)
    assert sim.params.nav.takeoff_alt_m == 1.5 and sim.vehicle.params.nav.takeoff_alt_m == 1.5
    for values, message in (({"NAV_NOPE": 1.0}, "unknown parameter"),
                            ({"NAV_TKO_ALT": 1000.0}, r"outside 0.2 .. 100 m"),
                            ({"NAV_TKO_ALT": math.nan}, "not finite"),
                            ({"WTR_CA_MODEL": 1.5}, "not a whole number"),
                            ({"NAV_TKO_ALT": 2.0, "WTR_CA_MODEL": 0.5}, "not a whole number")):
        with pytest.raises(SimulationError, match=message) as err:
            sim.set_params(values)
        assert err.value.result is None
    assert sim.get_param("NAV_TKO_ALT") == 1.5  # all or nothing
    with pytest.raises(SimulationError, match="unknown parameter"):
        sim.get_param("NAV_NOPE")
    sim.arm()
    sim.takeoff()  # the default altitude is the new NAV_TKO_ALT
    assert sim.run_until(lambda s: s.mode is Mode.FLY, timeout_s=20).ok
    assert sim.truth.height_above_surface_m == pytest.approx(1.5, abs=0.3)


# --- one error type ---------------------------------------------------------------------------


def test_refused_commands_raise_with_the_vehicles_result_and_reason():
    sim = Simulation(perfect_sensors=True)
    with pytest.raises(SimulationError, match="takeoff refused: disarmed") as err:
        sim.takeoff()
    assert err.value.result is Result.DENIED and err.value.reason == "disarmed: arm first"
    with pytest.raises(SimulationError, match="mission start refused: no mission") as err:
        sim.start_mission()
    assert err.value.result is Result.DENIED
    with pytest.raises(SimulationError, match="not on water") as err:
        sim.set_mode("SAIL")
    assert err.value.result is Result.DENIED and sim.mode is Mode.DRIVE
    with pytest.raises(SimulationError, match="unknown mode 'WARP'") as err:
        sim.set_mode("WARP")
    assert err.value.result is None
    with pytest.raises(SimulationError, match="no mission running"):
        sim.run_mission()
    with pytest.raises(SimulationError, match="north: nan is not finite"):
        sim.goto(math.nan, 0.0)
    with pytest.raises(SimulationError, match="out of range"):
        sim.goto_location(91.0, 0.0)
    with pytest.raises(SimulationError, match="non-negative integer"):
        sim.step(-1)
    with pytest.raises(SimulationError, match="negative"):
        sim.run_for(-1.0)
    sim.set_mode(Mode.HOLD)  # accepted: nothing raised
    assert sim.mode is Mode.HOLD


def test_bad_set_up_raises_simulation_error(tmp_path):
    for kwargs, message in (
            ({"seed": -1}, "seed must be a non-negative integer"),
            ({"seed": True}, "seed must be"),
            ({"home": (47.0, 8.0)}, "got 2 values"),
            ({"home": (95.0, 8.0, 400.0)}, "latitude/longitude out of range"),
            ({"home": "here"}, "could not|expected"),
            ({"world": tmp_path / "none.toml"}, "world: "),
            ({"world": World(Home(47.0, 8.0, 400.0)), "home": Home()}, "is not home"),
            ({"plan": tmp_path / "none.plan"}, "plan: "),
            ({"plan": MissionPlan(items=(MissionItem.from_params(
                mavlink.MAV_CMD_NAV_WAYPOINT, 3, (0, 0, 0, 0, 0, 0, math.inf)),))}, "mission: "),
    ):
        with pytest.raises(SimulationError, match=message):
            Simulation(**kwargs)


def test_a_world_given_is_copied_reseeded_and_sets_home():
    base = World(Home(46.0, 7.0, 500.0), seed=1)
    sim = Simulation(world=base, seed=3)
    assert sim.home == base.origin and sim.vehicle.world is not base and sim.vehicle.world.seed == 3
    sim.gust((1.0, 0.0, 0.0), 10.0)
    assert not base.extra  # the caller's world is untouched


# --- running ----------------------------------------------------------------------------------


def test_run_until_stops_at_the_condition_or_the_timeout_on_sim_time():
    sim = Simulation(perfect_sensors=True)
    now = sim.run_until(lambda s: True, timeout_s=5)
    assert now.ok and now.elapsed_s == 0.0 and sim.time_s == 0.0
    late = sim.run_until(lambda s: False, timeout_s=1.0)
    assert late.stop is Stop.TIMEOUT and not late.ok
    assert late.elapsed_s == pytest.approx(1.0) and round(sim.time_s / CONTROL_PERIOD_S) == 50
    sim.run_for(0.03)  # rounded up to whole periods
    assert round(sim.time_s / CONTROL_PERIOD_S) == 52


def _plan(*items: MissionItem) -> MissionPlan:
    return MissionPlan(items=items)


def _item(command: int, lat: float, lon: float, alt: float) -> MissionItem:
    return MissionItem.from_params(command, 3, (0, 0, 0, math.nan, lat, lon, alt))


def test_mission_outcomes_complete_interrupted_failsafe_disarmed_timeout():
    home = Home()
    takeoff = _item(mavlink.MAV_CMD_NAV_TAKEOFF, home.lat_deg, home.lon_deg, 2.0)
    land = _item(mavlink.MAV_CMD_NAV_LAND, home.lat_deg, home.lon_deg, 0.0)
    cases = (
        (_plan(takeoff, land), {}, MissionResult.COMPLETE, "mission complete"),
        (_plan(takeoff, mission_files.set_mode_item("HOLD"), land), {}, MissionResult.INTERRUPTED,
         "left AUTO for HOLD"),
        (_plan(takeoff, land), {"FS_BATT_LOW": 99.8}, MissionResult.FAILSAFE, "Failsafe: battery low"),
    )
    for plan, params, result, reason in cases:
        sim = Simulation(params, perfect_sensors=True, plan=plan)
        sim.arm()
        sim.start_mission()
        outcome = sim.run_mission(timeout_s=120)
        assert (outcome.result, outcome.ok) == (result, result is MissionResult.COMPLETE), outcome
        assert outcome.reason.startswith(reason) and outcome.time_s < 120
        assert outcome.events and outcome.events[0].time_s >= 0.0
    sim = Simulation(perfect_sensors=True, plan=_plan(_item(mavlink.MAV_CMD_NAV_WAYPOINT,
                                                             *home.lla_from_ned(0.0, 8.0, 0.0)[:2], 0.0)))
    sim.arm()
    sim.start_mission()
    sim.step()
    sim.disarm()  # on the ground: allowed; AUTO stays
    assert sim.mode is Mode.AUTO
    stopped = sim.run_mission(timeout_s=60)
    assert stopped.result is MissionResult.DISARMED and stopped.elapsed_s == 0.0
    sim = Simulation(plan=HEADLINE)
    sim.arm()
    sim.start_mission()
    slow = sim.run_mission(timeout_s=5.0)
    assert slow.result is MissionResult.TIMEOUT and slow.elapsed_s == pytest.approx(5.0)
    progress = sim.mission_progress
    assert (progress.current, progress.total, progress.finished) == (1, 9, False)
    assert progress.reached == (0,) and slow.legs == sim.legs


def test_a_plans_fence_is_the_vehicles_and_its_breach_ends_the_mission():
    home = Home()
    far = home.lla_from_ned(0.0, 12.0, 0.0)
    plan = MissionPlan(items=(_item(mavlink.MAV_CMD_NAV_WAYPOINT, far[0], far[1], 0.0),),
                       fence=(FenceCircle(True, (home.lat_deg, home.lon_deg), 6.0),))
    sim = Simulation(perfect_sensors=True, plan=plan)
    assert sim.vehicle.fence.breach(0.0, 0.0) == "" and sim.vehicle.fence.breach(0.0, 8.0)
    sim.arm()
    sim.start_mission()
    outcome = sim.run_mission(timeout_s=60)
    assert outcome.result is MissionResult.FAILSAFE
    assert outcome.reason.startswith("Failsafe: geofence breach")
    assert 5.5 < sim.truth.position.east_m < 7.0


def test_take_events_hands_each_text_out_once():
    sim = Simulation(perfect_sensors=True)
    sim.arm()
    assert [e.text for e in sim.take_events()] == ["Armed"]
    assert sim.take_events() == ()
    sim.goto(0.0, 3.0)
    sim.step()
    assert [e.text for e in sim.take_events()] == ["Going to 0.0 N 3.0 E"]
    assert [e.text for e in sim.events] == ["Armed", "Going to 0.0 N 3.0 E"]


# --- reading ----------------------------------------------------------------------------------


def test_truth_and_estimate_are_states_in_units():
    sim = Simulation(seed=1)
    sim.arm()
    sim.takeoff(2.0)
    sim.run_for(6)
    truth, est = sim.truth, sim.estimate
    assert truth.environment is Environment.AIR and truth.mode is Mode.FLY and truth.armed
    assert truth.position.relative_altitude_m == pytest.approx(2.0, abs=0.2)
    assert truth.position.relative_altitude_m == pytest.approx(-truth.position.down_m)
    lat, lon, alt = Home().lla_from_ned(truth.position.north_m, truth.position.east_m,
                                        truth.position.down_m)
    assert (truth.position.latitude_deg, truth.position.longitude_deg) == (lat, lon)
    assert truth.position.absolute_altitude_m == pytest.approx(alt)
    assert truth.height_above_surface_m == pytest.approx(truth.position.relative_altitude_m)
    assert truth != est  # the estimator is not the truth with noisy sensors
    assert abs(est.position.north_m - truth.position.north_m) < 3.0
    assert est.battery == truth.battery and 0 < truth.battery.remaining_percent < 100
    assert abs(truth.attitude.roll_deg) < 5.0 and -180.0 <= truth.attitude.yaw_deg <= 180.0
    perfect = Simulation(perfect_sensors=True)
    perfect.run_for(1)
    assert perfect.truth == perfect.estimate


def test_legs_from_the_truth_distance_and_energy():
    sim = Simulation(perfect_sensors=True)
    sim.arm()
    sim.goto(0.0, 40.0)  # drive east, into the lake at 20 m: a boat from there
    path, crossed_at = [(0.0, 0.0)], None
    for _ in range(2000):  # 40 s
        sim.step()
        path.append((sim.truth.position.north_m, sim.truth.position.east_m))
        if crossed_at is None and sim.environment is Environment.WATER:
            crossed_at = len(path) - 1
    ground, water = sim.legs
    assert isinstance(ground, Leg)
    assert (ground.environment, water.environment) == ("ground", "water")
    assert ground.end_s == water.start_s and water.end_s == pytest.approx(sim.time_s)
    steps = [math.dist(a, b) for a, b in itertools.pairwise(path)]
    assert ground.distance_m == pytest.approx(sum(steps[:crossed_at - 1]), rel=1e-12)
    assert water.distance_m == pytest.approx(sum(steps[crossed_at - 1:]), rel=1e-12)
    assert 20.0 < ground.distance_m < 21.5 and path[-1][1] > 30.0
    used_wh = sim.battery.used_ah * sim.battery.voltage_v
    assert ground.energy_wh + water.energy_wh == pytest.approx(used_wh, rel=0.02)


# --- disturbances -----------------------------------------------------------------------------


def test_a_gust_blows_a_hovering_robot_away_and_ends():
    calm, gusty = (Simulation(perfect_sensors=True) for _ in range(2))
    for sim in (calm, gusty):
        sim.arm()
        sim.takeoff(2.5)
        sim.run_for(8)
    gust = gusty.gust((0.0, 5.0, 0.0), duration_s=2.0)
    assert gust.start_s == pytest.approx(8.0) and gusty.wind_ned_m_s == (0.0, 5.0, 0.0)
    for sim in (calm, gusty):
        sim.run_for(2)
    assert gusty.wind_ned_m_s == calm.wind_ned_m_s == (0.0, 0.0, 0.0)
    assert gusty.truth.position.east_m - calm.truth.position.east_m > 0.2
    assert not gusty.vehicle.world.extra.after(gusty.time_s)
    with pytest.raises(SimulationError, match="positive duration"):
        gusty.gust((1.0, 0.0, 0.0), duration_s=0.0)
    with pytest.raises(SimulationError, match="finite"):
        gusty.push((math.inf, 0.0), duration_s=1.0)


def test_a_push_moves_a_boat_on_the_lake():
    on_lake = Home().lla_from_ned(0.0, 60.0, 0.0)
    still, pushed = (Simulation(perfect_sensors=True, home=on_lake) for _ in range(2))
    assert pushed.environment is Environment.WATER and pushed.mode is Mode.SAIL
    pushed.push((5.0, 0.0), duration_s=3.0, start_s=1.0)
    for sim in (still, pushed):
        sim.run_for(4)
    assert pushed.truth.position.north_m - still.truth.position.north_m > 0.1
    assert pushed.truth.position.east_m == pytest.approx(still.truth.position.east_m, abs=0.05)
