"""``amgcs`` itself through a lossy link: ``amsim run`` behind :class:`LossyProxy`.

The same rig as ``tests/test_lossy_links.py`` (the vehicle's only ground link goes through
the proxy, a second lossless ``udpout`` link goes to a monitor socket), but the ground
station is the ``amgcs`` command line, run as a user runs it (a subprocess connected with
``--connect udpout:127.0.0.1:<proxy gcs port>``).  ``amgcs`` re-sends as the MAVLink
mission and command microservices say; its timer is shortened with ``--retry-s`` (loopback
answers in about 1 ms) and it is allowed more re-sends (``--retries``) since at 20 % loss
each way a round trip fails 36 % of the time.  Nothing here asserts on wall-clock durations.
Figures: docs/robustness.md ("amgcs through loss").
"""

from __future__ import annotations

import json
import random
import struct
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from amsim import mission_files as mf
from amsim.mavlink.dialect import mavlink
from amsim.mission_files import MissionItem
from amsim.params import Params, flatten
from tests.helpers.amgcs_cli import amgcs as run_amgcs
from tests.helpers.amgcs_cli import ok
from tests.helpers.lossy_rig import LOSS, Rig, start_rig, stop_rig

M = mavlink
TRIALS = 8  # in the suite; make soak runs 20 (test_amgcs_mission_transfers_soak_20_trials)
ITEMS = 200
RIGS = 4  # vehicles side by side (trials mostly wait on the link)
RETRY_S = "0.01"  # as the test GCS of test_lossy_links.py
RETRIES = "200"  # 2 s of silence before giving up
HOME_LAT, HOME_LON = 47.397742, 8.545594
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT
MISSION = M.MAV_FRAME_MISSION


def amgcs(rig: Rig, *args: str, timeout_s: float = 180.0) -> subprocess.CompletedProcess[str]:
    """``amgcs`` through the proxy, with the short re-send timer."""
    return run_amgcs("--retry-s", RETRY_S, "--retries", RETRIES, *args,
                     url=f"udpout:127.0.0.1:{rig.proxy.gcs_port}", timeout_s=timeout_s)


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def degE7(x: float) -> float:
    return round(x * 1e7) / 1e7


_item = MissionItem.from_params


def make_plan(seed: int, n: int = ITEMS) -> mf.MissionPlan:
    """``n`` mixed items around the default home, every value exact through MISSION_ITEM_INT."""
    rng = random.Random(seed)
    z = (0.0, 0.0, 0.0, 0.0)

    def near(spread: float) -> tuple[float, float]:
        return (degE7(HOME_LAT + rng.uniform(-spread, spread)),
                degE7(HOME_LON + rng.uniform(-spread, spread)))

    items = [_item(M.MAV_CMD_NAV_TAKEOFF, REL, (*z, *near(0), 3.0))]
    while len(items) < n - 1:
        i, kind = len(items), rng.random()
        if kind < 0.55:
            lat, lon = near(5e-4)
            hold, alt = f32(rng.uniform(0, 5)), f32(rng.uniform(1, 5))
            items.append(_item(M.MAV_CMD_NAV_WAYPOINT, REL, (hold, 0.0, 0.0, 0.0, lat, lon, alt)))
        elif kind < 0.65:
            items.append(_item(M.MAV_CMD_DO_CHANGE_SPEED, MISSION,
                               (1.0, f32(rng.uniform(0.5, 3)), -1.0, 0.0, 0.0, 0.0, 0.0)))
        elif kind < 0.75:
            lat, lon = near(1e-4)
            items.append(_item(M.MAV_CMD_NAV_LOITER_TIME, REL,
                               (f32(rng.uniform(0, 3)), 0.0, 0.0, 0.0, lat, lon, 3.0)))
        elif kind < 0.85:
            items.append(_item(M.MAV_CMD_NAV_DELAY, MISSION,
                               (float(rng.randint(0, 3)), -1.0, -1.0, -1.0, 0.0, 0.0, 0.0)))
        elif kind < 0.92 and i > 1:
            items.append(_item(M.MAV_CMD_DO_JUMP, MISSION,
                               (float(rng.randrange(1, i)), float(rng.randint(0, 2)), 0, 0, 0, 0, 0)))
        else:
            items.append(mf.set_mode_item(rng.choice(["HOLD", "DRIVE", "FLY"])))
    lat, lon = near(1e-4)
    items.append(_item(M.MAV_CMD_NAV_LAND, REL, (*z, lat, lon, 0.0)))
    return mf.MissionPlan(items=tuple(items))


def _trials(worker: int, tmp: Path, trials: int) -> list[tuple]:
    """This worker's share of the trials, on its own vehicle and proxy."""
    rig = start_rig(seed=worker)
    out: list[tuple] = []
    try:
        for trial in range(worker, trials, RIGS):
            rig.proxy.reseed(2000 + trial)
            plan = make_plan(trial)
            src = tmp / f"trial{trial}.plan"
            back = tmp / f"trial{trial}.back.{'plan' if trial % 2 else 'waypoints'}"
            mf.save(plan, src)
            before = rig.proxy.stats["to_vehicle"].received
            assert f"uploaded {ITEMS} items" in ok(amgcs(rig, "mission", "upload", str(src))), trial
            ok(amgcs(rig, "mission", "download", "-o", str(back)))
            got = mf.load(back).items
            assert len(got) == ITEMS, (trial, len(got))
            for seq, (a, b) in enumerate(zip(mf.load(src).items, got, strict=True)):
                assert a == b, f"trial {trial}, item {seq}: {a} != {b}"
            out.append((trial, rig.proxy.stats["to_vehicle"].received - before))
        assert rig.proc.poll() is None
        st = rig.proxy.stats
        out.append((-1, st["to_vehicle"].dropped, st["to_vehicle"].received))
        out.append((-2, st["to_gcs"].dropped, st["to_gcs"].received))
    finally:
        stop_rig(rig)
    return out


def _upload_download_trials(tmp_path: Path, trials: int) -> None:
    with ThreadPoolExecutor(RIGS) as pool:
        results = [r for part in pool.map(lambda w: _trials(w, tmp_path, trials), range(RIGS))
                   for r in part]
    done = sorted(r for r in results if r[0] >= 0)
    assert [t for t, _ in done] == list(range(trials))
    for direction in (-1, -2):
        dropped = sum(r[1] for r in results if r[0] == direction)
        received = sum(r[2] for r in results if r[0] == direction)
        assert LOSS - 0.05 < dropped / received < LOSS + 0.05, (direction, dropped, received)
    print(f"\n{trials} trials x {ITEMS} items at {LOSS:.0%} loss: amgcs datagrams per trial "
          f"{[n for _, n in done]}; (dropped, received) {[r for r in results if r[0] < 0]}")


def test_amgcs_mission_upload_and_download_200_items_through_20_percent_loss(tmp_path):
    """Seeded trials: ``amgcs mission upload`` of 200 items, ``mission download -o``,
    the two files' items identical, through 20 % loss each way (plus duplicates, delays and
    reordering)."""
    _upload_download_trials(tmp_path, TRIALS)


@pytest.mark.soak
def test_amgcs_mission_transfers_soak_20_trials(tmp_path):
    _upload_download_trials(tmp_path, 20)


@pytest.fixture(scope="module")
def rig():
    r = start_rig(seed=77)
    yield r
    assert r.proc.poll() is None, r.proc.stderr.read()
    stop_rig(r)


def test_amgcs_param_list_through_20_percent_loss(rig):
    got = json.loads(ok(amgcs(rig, "param", "list", "--json")))
    expected = {k: v for k, v in flatten(Params()).items() if len(k) <= 16}
    assert set(got) == set(expected)
    for name, value in expected.items():
        assert got[name] == pytest.approx(value, rel=1e-6, abs=1e-30), name


def _texts(rig: Rig) -> list[str]:
    return [m.text for m in rig.monitor.messages() if m.get_type() == "STATUSTEXT"]


def _commands(rig: Rig) -> list[str]:
    """mode HOLD, mode DRIVE, arm, disarm; then twice arm, goto, disarm: the vehicle's texts."""
    _texts(rig)
    for step in [("mode", "HOLD"), ("mode", "DRIVE"), ("arm",), ("disarm",)]:
        ok(amgcs(rig, *step))
    for i in range(2):
        ok(amgcs(rig, "arm"))
        ok(amgcs(rig, "goto", f"{HOME_LAT + (i + 1) * 1e-5:.7f}", f"{HOME_LON:.7f}"))
        ok(amgcs(rig, "disarm"))
    return _texts(rig)


def test_amgcs_commands_have_exactly_one_effect_through_loss(rig):
    """Each command, re-sent until acknowledged (COMMAND_LONG with confirmation + 1, or
    COMMAND_INT unchanged), runs once on the vehicle: counted by the vehicle's STATUSTEXTs
    on the lossless monitor link.  Two vehicles side by side, 10 commands each."""
    other = start_rig(seed=78)
    try:
        with ThreadPoolExecutor(2) as pool:
            runs = list(pool.map(_commands, [rig, other]))
        assert other.proc.poll() is None
    finally:
        stop_rig(other)
    for texts in runs:
        going = [t for t in texts if t.startswith("Going to")]
        assert going == ["Going to 1.1 N 0.0 E", "Going to 2.2 N 0.0 E"], texts
        assert [t for t in texts if t in ("Armed", "Disarmed")] == ["Armed", "Disarmed"] * 3, texts
        assert [t for t in texts if t.startswith("Mode ")] == ["Mode HOLD", "Mode DRIVE"], texts
