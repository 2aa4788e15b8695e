"""The onboard log (amsim.onboard_log): written by the vehicle's loop, read back by pymavlink's
DFReader and mavlogdump.py, checked against the simulation it recorded."""

from __future__ import annotations

import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from pymavlink import DFReader

from amsim.actuators import pwm_us
from amsim.geo import Home
from amsim.mavlink.modes import Mode
from amsim.onboard_log import RECORD_TYPES, LogFolder, OnboardLog
from amsim.onboard_log.dataflash import DataFlashError, DataFlashWriter, RecordType
from amsim.onboard_log.logger import gps_week_ms
from amsim.params import Params, flatten, with_values
from amsim.sensors import SensorConfig
from amsim.vehicle import Vehicle
from amsim.world import default_world

UTC0 = 1_797_000_000.0  # the UTC clock the tests give the logger (s)


def _vehicle(seed: int = 0) -> Vehicle:
    home = Home()
    return Vehicle(Params(), home, default_world(home, seed), sensors=SensorConfig(seed=seed))


def _messages(path: Path) -> list:
    reader = DFReader.DFReader_binary(str(path))
    out = []
    while (m := reader.recv_msg()) is not None:
        out.append(m)
    return out


def test_every_field_character_round_trips_through_dfreader(tmp_path):
    one = RecordType(50, "TST", "QbBhHiIfnNZ", "TimeUS,b,B,h,H,i,I,f,n,N,Z")
    two = RecordType(51, "TS2", "QdcCeEL", "TimeUS,d,c,C,e,E,L")
    with pytest.raises(DataFlashError):
        RecordType(52, "BAD", "Qf", "TimeUS")  # fewer columns than fields
    with pytest.raises(DataFlashError):
        RecordType(53, "BAD2", "Qx", "TimeUS,X")  # no such field character
    with open(tmp_path / "x.bin", "wb") as f, pytest.raises(DataFlashError):
        DataFlashWriter(f, [one, RecordType(50, "DUP", "Q", "T")])  # a type id used twice
    v1 = (123456789, -5, 200, -30000, 60000, -2_000_000_000, 4_000_000_000, 1.5,
          "abcd", "sixteen-chars-ok", "a longer text of sixty-four characters at most")
    v2 = (7, 2.25, -12.34, 600.5, -123456.78, 4000000.01, 47.3977421)
    path = tmp_path / "t.bin"
    with open(path, "wb") as f:
        w = DataFlashWriter(f, [one, two])
        w.write("TST", *v1)
        w.write("TS2", *v2)
        w.write("TST", 1, 1000, -1, 0, 0, 0, 0, math.nan, "", "", "")  # clamped, NaN kept
        w.write("TST", 1, 0, 0, 0, 0, 0, 0, 1e300, "", "", "")  # beyond float32: inf
    msgs = _messages(path)
    tst = [m for m in msgs if m.get_type() == "TST"]
    ts2 = [m for m in msgs if m.get_type() == "TS2"]
    for rec, values, m in ((one, v1, tst[0]), (two, v2, ts2[0])):
        got = m.to_dict()
        for name, want in zip(rec.columns.split(","), values, strict=True):
            if isinstance(want, float):
                assert got[name] == pytest.approx(want, rel=1e-6, abs=1e-6), name
            else:
                assert got[name] == want, name
    assert tst[1].b == 127 and tst[1].B == 0 and math.isnan(tst[1].f)
    assert tst[2].f == math.inf


def _fly(v: Vehicle, log: OnboardLog, seconds: float, snaps: dict | None = None) -> None:
    for _ in range(round(seconds / 0.02)):
        v.advance(8)
        log.update(v)
        if snaps is not None:
            snaps[round(v.time_s * 1e6)] = (v.x.copy(), v.nav.estimate.copy(),
                                            v.actuators.copy(), v.battery.voltage_v)


def test_a_flight_is_logged_and_reads_back_as_the_simulation(tmp_path):
    v = _vehicle()
    log = OnboardLog(LogFolder(tmp_path), utc_clock=lambda: UTC0)
    snaps: dict[int, tuple] = {}
    _fly(v, log, 0.5)
    assert not list(tmp_path.glob("*.BIN")), "no log before arming"
    assert v.arm().ok
    _fly(v, log, 0.5, snaps)
    assert v.takeoff(5.0).ok
    _fly(v, log, 12.0, snaps)
    assert v.land().ok
    _fly(v, log, 15.0, snaps)
    assert v.mode is Mode.DRIVE
    assert v.disarm().ok
    _fly(v, log, 0.2)
    assert log.number is None and log.logs_written == 1
    path = tmp_path / "00000001.BIN"
    assert (tmp_path / "LASTLOG.TXT").read_text().strip() == "1"
    msgs = _messages(path)
    kinds = {m.get_type() for m in msgs}
    assert {t.name for t in RECORD_TYPES} <= kinds

    by = {k: [m for m in msgs if m.get_type() == k] for k in kinds}
    # every other period of the armed time (25 Hz): truth, estimate, outputs; position, target,
    # PWM, battery at 10 Hz; GPS at 5 Hz
    n = len(by["SIM"])
    assert n == len(by["ATT"]) == len(by["EST"]) == len(by["ACT"])
    assert len(by["POS"]) == len(by["CTUN"]) == len(by["RCOU"]) == len(by["BAT"])
    assert n == pytest.approx(len(snaps) / 2, abs=2)
    assert len(by["BAT"]) == pytest.approx(n / 2.5, abs=2)
    assert len(by["GPS"]) == pytest.approx(n / 5, abs=2)
    checked = 0
    for sim, est, act in zip(by["SIM"], by["EST"], by["ACT"], strict=True):
        snap = snaps.get(sim.TimeUS)
        if snap is None:
            continue
        x, xe, a, _volt = snap
        assert pytest.approx(tuple(x[0:3]), abs=1e-3) == (sim.PN, sim.PE, sim.PD)
        assert (sim.Roll, sim.Pitch) == pytest.approx(tuple(np.degrees(x[3:5])), abs=1e-3)
        lat, lon, alt = v.origin.lla_from_ned(*x[0:3])
        assert (sim.Lat, sim.Lng) == pytest.approx((lat, lon), abs=2e-7)
        assert sim.Alt == pytest.approx(alt, abs=1e-3)
        assert pytest.approx(tuple(xe[0:3]), abs=1e-3) == (est.PN, est.PE, est.PD)
        assert pytest.approx(list(a), abs=1e-6) == \
            [act.A, act.B, act.C, act.D, act.E, act.F, act.G, act.H]
        checked += 1
    assert n - 2 <= checked <= n
    pwm = [(m, snaps[m.TimeUS][2]) for m in by["RCOU"] if m.TimeUS in snaps]
    assert len(pwm) > 100
    for m, a in pwm:
        assert [getattr(m, f"C{i}") for i in range(1, 9)] == pwm_us(a)
    assert min(m.PD for m in by["SIM"]) < by["SIM"][0].PD - 4.5  # it climbed 5 m (NED: down)
    assert max(m.A for m in by["ACT"]) > 0.3  # rotor A spun
    # the controller's target: finite throughout (a renamed vehicle attribute would give NaN),
    # 5 m above the start while climbing
    assert all(math.isfinite(m.TPN) and math.isfinite(m.TPD) for m in by["CTUN"])
    assert min(m.TPD for m in by["CTUN"]) == pytest.approx(by["SIM"][0].PD - 5.0, abs=0.3)

    modes = [m.Mode for m in by["MODE"]]
    assert modes[0] == "DRIVE" and "TAKEOFF" in modes and "FLY" in modes and "LAND" in modes
    assert modes[-1] == "DRIVE"
    texts = [m.Message for m in by["MSG"]]
    assert "Armed" in texts and "Disarmed" in texts and any(t.startswith("amsim ") for t in texts)
    events = [m.Id for m in by["EV"]]
    assert events == [10, 28, 18, 11]  # armed, not landed, landed, disarmed
    envs = [(m.Env, m.Land) for m in by["ENV"]]
    assert envs[0] == (0, 1) and (1, 2) in envs and envs[-1][0] == 0
    params = {m.Name: (m.Value, m.Default) for m in by["PARM"]}
    assert set(params) == set(flatten(Params()))
    for name, value in flatten(Params()).items():
        assert params[name][0] == pytest.approx(value, rel=1e-6)
    bat = by["BAT"]
    assert bat[-1].Volt < bat[0].Volt and bat[-1].CurrTot > bat[0].CurrTot > 0.0

    # the GPS week/ms make DFReader's clock real UTC: the log opened at UTC0
    reader = DFReader.DFReader_binary(str(path))
    first = reader.recv_match(type="SIM")
    assert first._timestamp == pytest.approx(UTC0, abs=0.01)
    reader.rewind()
    gps = reader.recv_match(type="GPS")
    assert (gps.GWk, gps.GMS) == gps_week_ms(UTC0)


def test_each_armed_period_gets_its_own_log_and_numbers_continue(tmp_path):
    v = _vehicle()
    folder = LogFolder(tmp_path / "logs")
    log = OnboardLog(folder, utc_clock=lambda: UTC0)
    _fly(v, log, 0.2)
    assert not folder.path.exists()  # the folder comes with the first log
    for _ in range(2):
        assert v.arm().ok
        _fly(v, log, 1.0)
        assert v.disarm().ok
        _fly(v, log, 0.5)
    log2 = OnboardLog(folder)  # a restart: numbering goes on from LASTLOG.TXT
    assert v.arm().ok
    _fly(v, log2, 0.4)
    assert log2.number == 3
    log2.close()
    assert [f.number for f in folder.logs()] == [1, 2, 3]
    sizes = [f.size for f in folder.logs()]
    assert all(s > 10_000 for s in sizes[:2])
    # a text said while disarmed is not in the next log
    msgs1 = [m.Message for m in _messages(folder.path / "00000002.BIN") if m.get_type() == "MSG"]
    assert msgs1.count("Armed") == 1 and msgs1.count("Disarmed") == 1
    assert folder.erase(keep=3) == 2 and [f.number for f in folder.logs()] == [3]


def test_the_log_does_not_change_the_run(tmp_path, monkeypatch):
    """The logger only reads: the same seed gives the same trajectory with and without it."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    runs = []
    for with_log in (False, True):
        v = _vehicle(seed=3)
        folder = LogFolder.temporary()
        log = OnboardLog(folder)
        v.arm()
        v.takeoff(4.0)
        for _ in range(300):
            v.advance(8)
            if with_log:
                log.update(v)
        runs.append((v.x.copy(), v.nav.estimate.copy(), v.battery.used_ah))
        assert (log.number is not None) is with_log
        assert len(list(tmp_path.glob("amsim-logs-*"))) == int(with_log)
        log.close()
        folder.close()
        assert list(tmp_path.iterdir()) == []  # removed at close
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2]


def test_changed_parameters_are_in_parm_with_their_defaults(tmp_path):
    v = _vehicle()
    v.set_params(with_values(v.params, {"NAV_TKO_ALT": 7.5}))
    log = OnboardLog(LogFolder(tmp_path))
    v.arm()
    _fly(v, log, 0.1)
    log.close()
    parm = {m.Name: m for m in _messages(tmp_path / "00000001.BIN") if m.get_type() == "PARM"}
    assert parm["NAV_TKO_ALT"].Value == 7.5
    assert parm["NAV_TKO_ALT"].Default == flatten(Params())["NAV_TKO_ALT"]


def test_mavlogdump_reads_every_record_type(tmp_path):
    v = _vehicle()
    log = OnboardLog(LogFolder(tmp_path))
    v.arm()
    _fly(v, log, 1.0)
    v.disarm()
    _fly(v, log, 0.1)
    tool = Path(sys.executable).with_name("mavlogdump.py")
    out = subprocess.run([sys.executable, str(tool), "--format", "csv", "--types", "SIM",
                          str(tmp_path / "00000001.BIN")], capture_output=True, text=True,
                         check=True, timeout=60).stdout.splitlines()
    assert out[0].startswith("timestamp,TimeUS,Roll,Pitch,Yaw,Lat,Lng,Alt")
    assert len(out) - 1 == pytest.approx(25, abs=2)  # 1 s at 25 Hz
    text = subprocess.run([sys.executable, str(tool), str(tmp_path / "00000001.BIN")],
                          capture_output=True, text=True, check=True, timeout=60).stdout
    for t in RECORD_TYPES:
        assert f"{t.name} {{" in text, t.name


def test_a_log_that_cannot_be_created_is_said_once_per_armed_period(tmp_path):
    v = _vehicle()
    folder = LogFolder(tmp_path)
    (tmp_path / "00000001.BIN").mkdir()  # the next log's name is taken by a folder
    (tmp_path / "LASTLOG.TXT").write_text("0\r\n")
    log = OnboardLog(folder)
    v.arm()
    _fly(v, log, 0.5)
    texts = [e.text for e in v.events if e.text.startswith("Log ")]
    assert texts == ["Log 00000001.BIN not written: Is a directory"]
    assert not log.active
    v.disarm()
    _fly(v, log, 0.1)
    v.arm()
    _fly(v, log, 0.1)
    assert log.active and log.number == 2  # the next armed period tries again, the next name
    log.close()


def test_a_temporary_folder_exists_only_from_the_first_log_until_close(tmp_path, monkeypatch):
    """``--state off``: a vehicle never armed (or killed before arming) leaves nothing behind."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    v = _vehicle()
    folder = LogFolder.temporary()
    log = OnboardLog(folder)
    _fly(v, log, 0.2)  # disarmed: no log
    assert folder.logs() == [] and folder.last_number() == 0
    assert list(tmp_path.iterdir()) == []
    v.arm()
    _fly(v, log, 0.2)
    made = list(tmp_path.glob("amsim-logs-*"))
    assert len(made) == 1 and (made[0] / "00000001.BIN").is_file()
    assert [f.number for f in folder.logs()] == [1]
    log.close()
    folder.close()
    assert list(tmp_path.iterdir()) == []


def test_a_record_group_writes_the_bytes_of_one_record_each(tmp_path):
    """The logger's 25 Hz and 10 Hz records go as groups packed in one call: the same bytes as
    one ``write`` each, values out of range and NaN in an integer field (clamped) included."""
    from amsim.onboard_log.dataflash import RecordGroup

    types = [RecordType(50, "ONE", "QfL", "TimeUS,F,Lat", "s-D", "F-G"),
             RecordType(51, "TWO", "QBhf", "TimeUS,B,h,F")]
    group = RecordGroup(*types)
    cases = [((1, 2.5, 47.3977421), (1, 7, -300, 0.25)),
             ((2, 1e300, math.nan), (2, 300, 40000, -1.0)),  # beyond float32, NaN lat, clamped
             ((3, -0.0, -122.1), (3, 0, 0, math.inf))]
    with pytest.raises(DataFlashError):
        RecordGroup(RecordType(52, "TXT", "Qn", "TimeUS,N"))
    for records in cases:
        with open(tmp_path / "a.bin", "wb") as f, open(tmp_path / "b.bin", "wb") as g:
            a, b = DataFlashWriter(f, types), DataFlashWriter(g, types)
            a.put_group(group, *records)
            for t, values in zip(types, records, strict=True):
                b.write(t.name, *values)
        assert (tmp_path / "a.bin").read_bytes() == (tmp_path / "b.bin").read_bytes()
