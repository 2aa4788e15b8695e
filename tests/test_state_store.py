"""The state store (DESIGN §7, docs/storage.md): mission, fence, rally points and changed
parameters survive a restart, SIGTERM or SIGKILL, of a real ``amsim run``.

The ground station is :class:`tests.helpers.gcs.Gcs` on a raw TCP socket (``Gcs.tcp``); the kill -9 test
during a stream of writes is in ``tests/test_state_store_kill.py``.
"""

from __future__ import annotations

import json
import math
import os
import resource
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.mission_protocol import MissionServer
from amsim.params import Params, flatten
from amsim.state_store import (
    MISSIONS_FILE,
    PARAMS_FILE,
    StateStore,
    StoreError,
    default_root,
    missions_text,
    params_text,
    parse_missions,
    parse_params,
)
from tests.helpers.gcs import Gcs
from tests.helpers.mission_lists import (
    FENCE,
    MISSION,
    RALLY,
    M,
    check_all,
    same,
    sample_lists,
    upload_all,
    wp,
)
from tests.helpers.sitl import ROOT, free_port, start_sitl, stop_sitl

DEFAULTS = flatten(Params())
PLAN = ROOT / "missions" / "fly_sail_drive.plan"


@pytest.fixture
def launch():
    """:func:`start_sitl` whose vehicles are all stopped when the test ends, passed or failed;
    ``launch.track(proc)`` adds a process started otherwise."""
    started: list[subprocess.Popen] = []

    def start(*extra: str, **kw) -> object:
        sitl = start_sitl(*extra, **kw)
        started.append(sitl.proc)
        return sitl

    start.track = started.append  # type: ignore[attr-defined]
    yield start
    for proc in started:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def console(s) -> str:
    """What a vehicle stopped with SIGTERM printed."""
    s.proc.send_signal(signal.SIGTERM)
    out, _ = s.proc.communicate(timeout=20)
    return out


def store_line(s, timeout_s: float = 30.0) -> str:
    """The console line a running vehicle printed about its state store (before its first
    telemetry, so it is there once start_sitl returned); read on a thread, with a deadline."""
    assert s.proc.stdout is not None
    found: list[str] = []

    def read() -> None:
        for line in s.proc.stdout:
            if "state store" in line:
                found.append(line)
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout_s)
    assert found, "no state store line on the console"
    return found[0]


# ------------------------------------------------------------------ the files themselves

def test_files_round_trip_every_item_field_and_nan():
    lists = {t: tuple(v) for t, v in sample_lists().items()}
    lists[MISSION] = (*lists[MISSION],
                      MissionItem(5, M.MAV_FRAME_MISSION, M.MAV_CMD_NAV_DELAY, 1, 0, 2.0, math.inf,
                                  -math.inf, 0.0, 0, 0, 0.0, MISSION))
    text = missions_text(lists)
    data = json.loads(text)  # strict JSON: NaN written as null
    assert data["format"] == "amsim-state-missions" and data["version"] == 1
    assert data["mission"][0]["param4"] is None and data["mission"][5]["param2"] == "inf"
    assert set(data["mission"][0]) == {"seq", "frame", "command", "current", "autocontinue", "param1",
                                       "param2", "param3", "param4", "x", "y", "z", "mission_type"}
    back = parse_missions(text)
    for t in (MISSION, FENCE, RALLY):
        assert same(list(back[t]), list(lists[t]))
    assert back[MISSION][5].current == 1 and back[MISSION][5].param3 == -math.inf
    values = {"AIR_MASS": 4.1, "FLY_KP_Z": 1e-05, "NAV_TKO_ALT": 3.5}
    assert parse_params(params_text(values)) == values


@pytest.mark.parametrize(("text", "says"), [
    ('{"format": "amsim-state-missions", "version": 1, "mission": [{"seq": 0, "fr', "not valid JSON"),
    ('{"format": "qgc-plan", "version": 1}', "not an amsim state file"),
    ('{"format": "amsim-state-missions", "version": 7, "mission": []}', "format version 7"),
    ('{"format": "amsim-state-missions", "version": 1, "mission": [{"seq": 0}]}', "missing frame"),
])
def test_a_torn_foreign_or_newer_missions_file_is_moved_aside_with_one_line(tmp_path, text, says):
    store = StateStore(tmp_path, 1)
    store.open()
    try:
        (store.folder / PARAMS_FILE).write_text(params_text({"FLY_KP_Z": 3.0}))
        (store.folder / MISSIONS_FILE).write_text(text)
        state = store.load()
    finally:
        store.close()
    assert state.lists == {MISSION: (), FENCE: (), RALLY: ()} and state.params == {"FLY_KP_Z": 3.0}
    (problem,) = state.problems
    assert says in problem and "moved aside to missions.json.corrupt-" in problem
    assert "mission, fence and rally start empty" in problem and "\n" not in problem
    (aside,) = store.folder.glob("missions.json.corrupt-*")
    assert aside.read_text() == text  # nothing lost
    assert not (store.folder / MISSIONS_FILE).exists()


def test_a_bad_params_file_is_moved_aside_and_the_missions_still_load(tmp_path):
    store = StateStore(tmp_path, 3)
    store.open()
    lists = {t: tuple(v) for t, v in sample_lists().items()}
    assert store.save_missions(lists) is None
    bad = 'format = "amsim-state-params"\nversion = 1\n[params]\nAIR_MASS = 1000.0\n'
    (store.folder / PARAMS_FILE).write_text(bad)
    state = store.load()
    store.close()
    assert state.params == {} and len(state.lists[FENCE]) == 4
    (problem,) = state.problems
    assert "AIR_MASS" in problem and "outside" in problem and "parameters start from the defaults" in problem
    assert next(store.folder.glob("params.toml.corrupt-*")).read_text() == bad


def test_default_root_follows_xdg_state_home():
    assert default_root({"XDG_STATE_HOME": "/srv/state"}) == Path("/srv/state/amsim")
    home = Path.home() / ".local" / "state" / "amsim"
    assert default_root({}) == home
    assert default_root({"XDG_STATE_HOME": "relative/dir"}) == home  # the XDG spec: ignore relative


def test_one_store_one_process(tmp_path):
    a = StateStore(tmp_path, 1)
    a.open()
    try:
        with pytest.raises(StoreError, match="in use by another amsim process"):
            StateStore(tmp_path, 1).open()
        other = StateStore(tmp_path, 2)  # another sysid: its own folder and lock
        other.open()
        other.close()
    finally:
        a.close()
    b = StateStore(tmp_path, 1)
    b.open()
    b.close()


def test_an_upload_that_cannot_be_stored_is_answered_error_and_changes_nothing():
    durable = {"ok": True}
    seen = []

    def persist(lists):
        seen.append({t: len(v) for t, v in lists.items()})
        return durable["ok"]

    server = MissionServer(persist=persist)
    items = sample_lists()[MISSION]

    def upload(n: int) -> int:
        out = server.handle(M.MAVLink_mission_count_message(1, 1, n, MISSION), 0.0, "gcs")
        for i in range(n):
            out = server.handle(items[i].to_mission_item_int(1, 1), 0.0, "gcs")
        return out[-1].type

    assert upload(3) == M.MAV_MISSION_ACCEPTED and len(server.items(MISSION)) == 3
    durable["ok"] = False
    assert upload(5) == M.MAV_MISSION_ERROR
    assert len(server.items(MISSION)) == 3  # the old list stays
    ack = server.handle(M.MAVLink_mission_clear_all_message(1, 1, M.MAV_MISSION_TYPE_ALL), 0.0, "gcs")
    assert ack[0].type == M.MAV_MISSION_ERROR and len(server.items(MISSION)) == 3
    assert seen[-1] == {MISSION: 0, FENCE: 0, RALLY: 0}  # a clear of all asks for all three at once


def test_a_vehicle_is_built_with_its_stored_parameters(tmp_path):
    """What reads a parameter once at start (the default stream rates) sees the stored value."""
    from amsim.sitl import Sitl, SitlConfig

    store = StateStore(tmp_path, 1)
    store.open()
    assert store.save_params(replace_params({"SR_GPS": 1.0, "FLY_KP_Z": 3.0})) is None
    store.close()
    sitl = Sitl(SitlConfig(urls=["udpout:127.0.0.1:9"], state_dir=tmp_path))
    try:
        assert sitl.vehicle.params.streams.gps_hz == 1.0 and sitl.vehicle.params.fly.K_pz == 3.0
        assert sitl.mav.streams.interval_of(M.MAVLINK_MSG_ID_GPS_RAW_INT) == 1_000_000
        assert sitl.state_lines == [f"state store {tmp_path / 'sysid-1'}: loaded mission none, fence none, "
                                    "rally none, 2 parameters (FLY_KP_Z=3, SR_GPS=1)"]
    finally:
        sitl.close()


def replace_params(values: dict[str, float]) -> Params:
    from amsim.params import with_values

    return with_values(Params(), values)


# ------------------------------------------------------------------ real amsim processes

def test_mission_fence_rally_and_params_survive_sigterm_and_sigkill(tmp_path, launch):
    state = tmp_path / "state"
    lists = sample_lists()
    params = {"FLY_KP_Z": 3.25, "NAV_TKO_ALT": 4.0}
    s = launch(state=state)
    gcs = Gcs.tcp(s.tcp_port)
    upload_all(gcs, lists)
    for name, value in params.items():
        assert gcs.param_set(name, value) == value
    gcs.close()
    out = console(s)
    assert "stopped" in out

    # SIGTERM: everything back, and the console says what was loaded from where
    s = launch(state=state)
    line = store_line(s)
    assert f"state store {state / 'sysid-1'}: loaded mission 5 items, fence 4 items, rally 2 items, " \
           "2 parameters (FLY_KP_Z=3.25, NAV_TKO_ALT=4)" in line
    gcs = Gcs.tcp(s.tcp_port)
    check_all(gcs, lists, params)
    # a change, then SIGKILL right after its answer: still there
    lists[MISSION] = [wp(i, 100 * i) for i in range(7)]
    assert gcs.upload(lists[MISSION], MISSION) == M.MAV_MISSION_ACCEPTED
    assert gcs.clear(RALLY) == M.MAV_MISSION_ACCEPTED
    lists[RALLY] = []
    params["DRV_KP_R"] = 1.5
    assert gcs.param_set("DRV_KP_R", 1.5) == 1.5
    params["FLY_KP_Z"] = DEFAULTS["FLY_KP_Z"]  # back to the default: no longer stored
    assert gcs.param_set("FLY_KP_Z", DEFAULTS["FLY_KP_Z"]) == pytest.approx(DEFAULTS["FLY_KP_Z"])
    s.proc.kill()
    s.proc.wait()
    gcs.close()

    s = launch(state=state)
    try:
        line = store_line(s)
        assert "loaded mission 7 items, fence 4 items, rally none, 2 parameters " \
               "(DRV_KP_R=1.5, NAV_TKO_ALT=4)" in line
        gcs = Gcs.tcp(s.tcp_port)
        check_all(gcs, lists, params)
        gcs.close()
    finally:
        stop_sitl(s)
    stored = parse_params((state / "sysid-1" / PARAMS_FILE).read_text())
    assert stored == {"DRV_KP_R": 1.5, "NAV_TKO_ALT": 4.0}
    assert not list((state / "sysid-1").glob(".*.tmp"))


def _amgcs(sitl, *args: str) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run([sys.executable, "-m", "amgcs.cli", "--connect", sitl.tcp_url, *args],
                         capture_output=True, text=True, cwd=ROOT, timeout=120, env=env)
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stdout + res.stderr
    return res.stdout


def test_the_headline_mission_uploaded_by_amgcs_is_there_after_a_kill(tmp_path, launch):
    from amsim import mission_files as mf

    state = tmp_path / "state"
    s = launch(state=state)
    _amgcs(s, "mission", "upload", str(PLAN))
    s.proc.kill()
    s.proc.wait()
    assert sorted(p.name for p in (state / "sysid-1").iterdir()) == [MISSIONS_FILE]
    s = launch(state=state)
    try:
        assert "loaded mission 9 items, fence none, rally none, no parameters" in store_line(s)
        _amgcs(s, "mission", "download", "-o", str(tmp_path / "back.plan"))
    finally:
        stop_sitl(s)
    sent, back = mf.load(PLAN).items, mf.load(tmp_path / "back.plan").items
    assert [(i.command, i.frame) for i in back] == [(i.command, i.frame) for i in sent]
    for got, want in zip(back, sent, strict=True):
        assert got.params[4:] == pytest.approx(want.params[4:], abs=1e-7)  # lat, lon, alt


def test_wipe_starts_from_defaults_and_clears_the_store(tmp_path, launch):
    state = tmp_path / "state"
    s = launch(state=state)
    gcs = Gcs.tcp(s.tcp_port)
    upload_all(gcs, sample_lists())
    gcs.param_set("FLY_KP_Z", 7.0)
    gcs.close()
    stop_sitl(s)
    assert {p.name for p in (state / "sysid-1").iterdir()} == {MISSIONS_FILE, PARAMS_FILE}

    s = launch("--wipe", state=state)
    try:
        assert "wiped (--wipe), starting from the defaults" in store_line(s)
        gcs = Gcs.tcp(s.tcp_port)
        for t in (MISSION, FENCE, RALLY):
            assert gcs.download(t) == []
        assert gcs.param_get("FLY_KP_Z") == pytest.approx(DEFAULTS["FLY_KP_Z"])
        assert list((state / "sysid-1").iterdir()) == []
        gcs.close()
    finally:
        stop_sitl(s)
    s = launch(state=state)  # and it stays wiped
    try:
        assert "nothing stored yet" in store_line(s)
    finally:
        stop_sitl(s)


def _run(*args: str, env: dict[str, str]) -> subprocess.Popen:
    tcp = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "amsim.cli", "run", "--tcp", f"127.0.0.1:{tcp}",
                             "--out", f"udpout:127.0.0.1:{free_port(socket.SOCK_DGRAM)}",
                             "--speedup", "10", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=ROOT, env=env)
    proc.tcp_port = tcp  # type: ignore[attr-defined]
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", tcp), timeout=0.2) as c:
                c.settimeout(30)
                if c.recv(1):
                    return proc
        except OSError:
            if proc.poll() is not None:
                raise AssertionError(proc.stderr.read()) from None
            time.sleep(0.1)
    proc.kill()
    raise AssertionError("no telemetry")


def test_the_default_store_is_under_xdg_state_home_and_state_off_keeps_nothing(tmp_path, launch):
    env = dict(os.environ, XDG_STATE_HOME=str(tmp_path / "xdg"))
    proc = _run(env=env)  # no --state: the default folder
    launch.track(proc)
    gcs = Gcs.tcp(proc.tcp_port)
    assert gcs.param_set("SAIL_KP_T", 2.75) == 2.75
    gcs.close()
    proc.terminate()
    out, _ = proc.communicate(timeout=20)
    folder = tmp_path / "xdg" / "amsim" / "sysid-1"
    assert f"state store {folder}: nothing stored yet" in out
    assert parse_params((folder / PARAMS_FILE).read_text()) == {"SAIL_KP_T": 2.75}

    env_off = dict(env, XDG_STATE_HOME=str(tmp_path / "xdg-off"))
    for _ in range(2):  # set, restart: the default again, and no folder was ever made
        proc = _run("--state", "off", env=env_off)
        launch.track(proc)
        gcs = Gcs.tcp(proc.tcp_port)
        assert gcs.param_get("SAIL_KP_T") == pytest.approx(DEFAULTS["SAIL_KP_T"])
        assert gcs.param_set("SAIL_KP_T", 3.0) == 3.0
        assert gcs.upload(sample_lists()[MISSION], MISSION) == M.MAV_MISSION_ACCEPTED
        gcs.close()
        proc.kill()
        out, _ = proc.communicate(timeout=20)
        assert "state store off (--state off): nothing is kept across restarts" in out
    assert not (tmp_path / "xdg-off").exists()


def test_the_store_wins_over_the_params_file_and_wipe_returns_to_it(tmp_path, launch):
    state, params = tmp_path / "state", tmp_path / "vehicle.toml"
    params.write_text("[params]\nFLY_KP_Z = 3.5\nDRV_KP_R = 1.25\n")
    s = launch("--params", str(params), state=state)
    gcs = Gcs.tcp(s.tcp_port)
    assert gcs.param_get("FLY_KP_Z") == 3.5
    assert gcs.param_set("FLY_KP_Z", 4.5) == 4.5
    assert gcs.param_set("DRV_KP_R", 1.25) == 1.25  # the file's value: nothing to store
    gcs.close()
    stop_sitl(s)
    assert parse_params((state / "sysid-1" / PARAMS_FILE).read_text()) == {"FLY_KP_Z": 4.5}

    s = launch("--params", str(params), state=state)
    gcs = Gcs.tcp(s.tcp_port)
    assert gcs.param_get("FLY_KP_Z") == 4.5 and gcs.param_get("DRV_KP_R") == 1.25
    gcs.close()
    stop_sitl(s)
    s = launch("--params", str(params), "--wipe", state=state)
    try:
        gcs = Gcs.tcp(s.tcp_port)
        assert gcs.param_get("FLY_KP_Z") == 3.5
        # PREFLIGHT_STORAGE write: the file holds every live value, the store nothing more
        assert gcs.param_set("NAV_TKO_ALT", 3.75) == 3.75
        gcs.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_PREFLIGHT_STORAGE, 0, 1, 0, 0, 0, 0, 0, 0))
        assert gcs.recv("COMMAND_ACK").result == M.MAV_RESULT_ACCEPTED
        gcs.close()
    finally:
        stop_sitl(s)
    assert parse_params((state / "sysid-1" / PARAMS_FILE).read_text()) == {}
    assert "NAV_TKO_ALT = 3.75" in params.read_text()

    # PREFLIGHT_STORAGE read: the file's new value in force, and after a restart too
    s = launch("--params", str(params), state=state)
    try:
        gcs = Gcs.tcp(s.tcp_port)
        assert gcs.param_set("FLY_KP_Z", 4.5) == 4.5  # stored: differs from the file's 3.5
        params.write_text(params.read_text().replace("FLY_KP_Z = 3.5", "FLY_KP_Z = 5.0"))
        gcs.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_PREFLIGHT_STORAGE, 0, 0, 0, 0, 0, 0, 0, 0))
        assert gcs.recv("COMMAND_ACK").result == M.MAV_RESULT_ACCEPTED
        assert gcs.param_get("FLY_KP_Z") == 5.0
        gcs.close()
    finally:
        stop_sitl(s)
    assert parse_params((state / "sysid-1" / PARAMS_FILE).read_text()) == {}
    s = launch("--params", str(params), state=state)
    try:
        gcs = Gcs.tcp(s.tcp_port)
        assert gcs.param_get("FLY_KP_Z") == 5.0
        gcs.close()
    finally:
        stop_sitl(s)


def _limited_fsize(limit_bytes: int):
    def limit() -> None:  # in the child, before exec: files it writes stop at limit_bytes (EFBIG)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return limit


def test_a_write_that_fails_is_not_acknowledged_and_the_old_content_stays(tmp_path, launch):
    """A full disk, as a file-size limit on the vehicle's process (it works as root, where a
    read-only folder would not): the upload or PARAM_SET that does not fit is refused."""
    state = tmp_path / "state"
    small = sample_lists()[MISSION][:3]
    limit = len(missions_text({MISSION: small})) + 40
    tcp = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "amsim.cli", "run", "--tcp", f"127.0.0.1:{tcp}",
                             "--out", f"udpout:127.0.0.1:{free_port(socket.SOCK_DGRAM)}", "--speedup", "5",
                             "--state", str(state)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=ROOT, preexec_fn=_limited_fsize(limit))
    launch.track(proc)
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                gcs = Gcs.tcp(tcp)
                break
            except OSError:
                assert time.monotonic() < deadline and proc.poll() is None
                time.sleep(0.1)
        assert gcs.upload(small, MISSION) == M.MAV_MISSION_ACCEPTED
        big = [wp(i, 50 * i) for i in range(30)]
        assert gcs.upload(big, MISSION) == M.MAV_MISSION_ERROR
        assert same(gcs.download(MISSION), small)
        assert gcs.clear(M.MAV_MISSION_TYPE_ALL) in (M.MAV_MISSION_ACCEPTED,)  # a clear fits
        assert gcs.upload(small, MISSION) == M.MAV_MISSION_ACCEPTED
        # parameters, one after another, until the file would outgrow the limit
        acked: dict[str, float] = {}
        refused = None
        for name in list(DEFAULTS)[:80]:
            value = DEFAULTS[name] * 0.5 if DEFAULTS[name] else 0.25
            got = gcs.param_set(name, value)
            if got != pytest.approx(value):
                refused = name
                assert got == pytest.approx(DEFAULTS[name])  # PARAM_VALUE with the old value
                break
            acked[name] = value
        assert refused is not None and acked
        assert gcs.param_get(refused) == pytest.approx(DEFAULTS[refused])
        deadline = time.monotonic() + 10
        while not any("not stored" in t for t in gcs.texts) and time.monotonic() < deadline:
            gcs.pump()
        assert any(t.startswith("Not stored: missions.json") for t in gcs.texts), gcs.texts
        assert any(t.startswith(f"{refused} not stored: File too large") for t in gcs.texts), gcs.texts
        gcs.close()
    finally:
        proc.terminate()
        out, _ = proc.communicate(timeout=20)
    assert "state store: 2 writes failed (not acknowledged)" in out
    s = launch(state=state)  # no limit now: what was acknowledged is there, nothing else
    try:
        gcs = Gcs.tcp(s.tcp_port)
        assert same(gcs.download(MISSION), small)
        check_all(gcs, {}, {**acked, refused: DEFAULTS[refused]})
        gcs.close()
    finally:
        stop_sitl(s)


def test_second_vehicle_on_one_store_is_one_line_and_exit_1(tmp_path, launch):
    s = launch(state=tmp_path)
    try:
        res = subprocess.run([sys.executable, "-m", "amsim.cli", "run", "--tcp", "off", "--out",
                              f"udpout:127.0.0.1:{free_port(socket.SOCK_DGRAM)}", "--state", str(tmp_path),
                              "--duration", "1"], capture_output=True, text=True, cwd=ROOT, timeout=60)
    finally:
        stop_sitl(s)
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines() == [
        f"Error: state store {tmp_path / 'sysid-1'} is in use by another amsim process "
        "(give each vehicle its own --sysid or --state DIR)"]


def test_each_vehicle_of_a_fleet_keeps_its_own_store(tmp_path, launch):
    state = tmp_path / "state"

    def fleet():
        tcp = free_port()
        while True:  # two free TCP ports 10 apart (vehicle 2 is +10)
            try:
                with socket.socket() as a, socket.socket() as b:
                    a.bind(("127.0.0.1", tcp))
                    b.bind(("127.0.0.1", tcp + 10))
                break
            except OSError:
                tcp = free_port()
        proc = subprocess.Popen([sys.executable, "-m", "amsim.cli", "run", "--count", "2", "--tcp",
                                 f"127.0.0.1:{tcp}", "--out", "udpout:127.0.0.1:9", "--speedup", "5",
                                 "--state", str(state)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, cwd=ROOT)
        launch.track(proc)
        deadline = time.monotonic() + 60
        while True:
            try:
                return proc, Gcs.tcp(tcp), Gcs.tcp(tcp + 10)
            except OSError:
                assert time.monotonic() < deadline and proc.poll() is None
                time.sleep(0.1)

    proc, one, two = fleet()
    two.mav.srcSystem = 250
    two.send(M.MAVLink_param_set_message(2, 1, b"FLY_KP_Z", 6.0, M.MAV_PARAM_TYPE_REAL32))
    assert two.recv("PARAM_VALUE", lambda m: m.param_id == "FLY_KP_Z").param_value == 6.0
    assert one.upload(sample_lists()[RALLY], RALLY) == M.MAV_MISSION_ACCEPTED
    proc.kill()
    proc.wait()
    proc, one, two = fleet()
    try:
        one.send(M.MAVLink_param_request_read_message(1, 1, b"FLY_KP_Z", -1))
        two.send(M.MAVLink_param_request_read_message(2, 1, b"FLY_KP_Z", -1))
        assert one.recv("PARAM_VALUE").param_value == pytest.approx(DEFAULTS["FLY_KP_Z"])
        assert two.recv("PARAM_VALUE").param_value == 6.0
        assert len(one.download(RALLY)) == 2
    finally:
        proc.terminate()
        out, _ = proc.communicate(timeout=20)
    assert f"vehicle 1 (sysid 1): state store {state / 'sysid-1'}: loaded mission none, fence none, " \
           "rally 2 items, no parameters" in out
    assert f"vehicle 2 (sysid 2): state store {state / 'sysid-2'}: loaded mission none, fence none, " \
           "rally none, 1 parameter (FLY_KP_Z=6)" in out
