"""kill -9 of a real ``amsim run`` at random moments during a stream of PARAM_SETs and
mission uploads: each stored file parses and holds the old or the new content, never a torn
one, and every write acknowledged before the kill is there (docs/storage.md).

``make soak`` runs 200 kills (``AMSIM_SOAK_KILLS``); the test suite runs 12.
"""

from __future__ import annotations

import os
import random
import threading
from pathlib import Path

import pytest

from amsim.mavlink.mission_items import MissionItem
from amsim.params import Params, flatten
from amsim.state_store import MISSIONS_FILE, PARAMS_FILE, parse_missions, parse_params
from tests.helpers.gcs import Gcs, VehicleGoneError
from tests.helpers.mission_lists import MISSION, M, check_all, same, wp
from tests.helpers.sitl import start_sitl, stop_sitl

DEFAULTS = flatten(Params())

TORTURE_PARAMS = ("FLY_KP_Z", "DRV_KP_R", "SAIL_KP_T", "FLY_KP_PSI")  # each 0 .. 1000


class Ledger:
    """What the GCS knows: the last acknowledged value of each parameter and mission, and the
    one write in flight (sent, no answer yet)."""

    def __init__(self) -> None:
        self.params: dict[str, float] = {}
        self.mission: list[MissionItem] = []
        self.in_flight: tuple[str, object] | None = None

    def check(self, folder: Path) -> None:
        """Every stored file parses; each part holds the acknowledged content or the one in flight."""
        stored_params = {}
        if (folder / PARAMS_FILE).exists():
            stored_params = parse_params((folder / PARAMS_FILE).read_text())
        mission: list[MissionItem] = []
        if (folder / MISSIONS_FILE).exists():
            mission = list(parse_missions((folder / MISSIONS_FILE).read_text())[MISSION])
        for name in TORTURE_PARAMS:
            got = stored_params.get(name, DEFAULTS[name])
            allowed = [self.params.get(name, DEFAULTS[name])]
            if self.in_flight is not None and self.in_flight[0] == name:
                allowed.append(self.in_flight[1])
            assert any(got == pytest.approx(v) for v in allowed), (name, got, allowed)
        allowed_missions = [self.mission]
        if self.in_flight is not None and self.in_flight[0] == "mission":
            allowed_missions.append(self.in_flight[1])
        assert any(same(mission, m) for m in allowed_missions), \
            (len(mission), [len(m) for m in allowed_missions])


def _stream_until_killed(port: int, ledger: Ledger, rng: random.Random, counter: list[int]) -> None:
    gcs = Gcs.tcp(port, timeout_s=20)
    try:
        while True:
            counter[0] += 1
            k = counter[0]
            if k % 4 == 0:  # an upload of 1..40 items, its first item's latitude telling it apart
                items = [wp(i, 1000 * k + 10 * i, 7 * i) for i in range(rng.randint(1, 40))]
                ledger.in_flight = ("mission", items)
                assert gcs.upload(items, MISSION) == M.MAV_MISSION_ACCEPTED
                ledger.mission = items
            else:
                name = rng.choice(TORTURE_PARAMS)
                value = 10.0 + (k % 3960) * 0.25  # exact in float32, in range, never a default
                ledger.in_flight = (name, value)
                assert gcs.param_set(name, value) == value
                ledger.params[name] = value
            ledger.in_flight = None
    except VehicleGoneError:
        pass
    finally:
        gcs.close()


def kill_9_torture(tmp_path: Path, kills: int, seed: int = 11) -> dict[str, int]:
    """``kills`` times: start the vehicle on the same store, stream PARAM_SETs and uploads,
    SIGKILL it at a random moment, check the files. Returns counts: writes answered, kills
    with a write in flight, kills that left a temporary file (killed inside a write)."""
    rng = random.Random(seed)
    state = tmp_path / "state"
    folder = state / "sysid-1"
    ledger = Ledger()
    counter = [0]
    stats = {"writes": 0, "in_flight": 0, "inside_write": 0}
    for _ in range(kills):
        s = start_sitl(state=state, speedup=5.0)
        killer = threading.Timer(rng.uniform(0.02, 0.4), s.proc.kill)
        try:
            ledger.check(folder)  # after the restart too (it cleaned what the last kill left)
            assert not list(folder.glob(".*.tmp"))
            killer.start()
            _stream_until_killed(s.tcp_port, ledger, rng, counter)
        finally:
            killer.cancel()
            s.proc.kill()  # at once if the stream failed; else it is dead already
            s.proc.wait()
        ledger.check(folder)
        stats["inside_write"] += bool(list(folder.glob(".*.tmp")))
        stats["in_flight"] += ledger.in_flight is not None
        if ledger.in_flight is not None:  # whichever it was, the next round starts from what is stored
            # a file never written yet (killed inside the first upload or PARAM_SET) keeps nothing
            name, value = ledger.in_flight
            if name == "mission":
                path = folder / MISSIONS_FILE
                stored = parse_missions(path.read_text())[MISSION] if path.exists() else ()
                if same(list(stored), value):
                    ledger.mission = value
            elif ((folder / PARAMS_FILE).exists()
                  and parse_params((folder / PARAMS_FILE).read_text()).get(name) == value):
                ledger.params[name] = value
            ledger.in_flight = None
    s = start_sitl(state=state)  # the vehicle loads what the files say
    try:
        gcs = Gcs.tcp(s.tcp_port)
        check_all(gcs, {MISSION: ledger.mission},
                  {n: ledger.params.get(n, DEFAULTS[n]) for n in TORTURE_PARAMS})
        gcs.close()
    finally:
        stop_sitl(s)
    stats["writes"] = counter[0]
    return stats


def test_kill_9_during_writes_leaves_the_old_or_the_new_content(tmp_path):
    stats = kill_9_torture(tmp_path, kills=12)  # make soak: 200 (test_kill_9_soak)
    assert stats["writes"] > 40 and stats["in_flight"] > 0


@pytest.mark.soak
def test_kill_9_soak(tmp_path):
    kills = int(os.environ.get("AMSIM_SOAK_KILLS", "200"))
    stats = kill_9_torture(tmp_path, kills=kills, seed=int(os.environ.get("AMSIM_SOAK_SEED", "5")))
    print(f"kill -9 soak: {kills} kills, {stats['writes']} writes, {stats['in_flight']} kills with a "
          f"write in flight, {stats['inside_write']} inside a file write; every file old or new")
    assert stats["inside_write"] > 0  # some kills did land inside a write
