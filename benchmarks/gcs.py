"""GCS-side figures of issue 7: mission transfers with ``amgcs`` and MAVProxy, and what the
live Rerun view costs.

Missions: a 1000-item mission (a take-off and 999 waypoints, written with
:mod:`amsim.mission_files` as ``.plan`` and ``.waypoints`` into a temp dir) against one
``amsim run --speedup 1`` process over TCP on loopback:

* ``amgcs --connect tcp:... mission upload FILE`` / ``mission download -o OUT`` as
  subprocesses (wall time of the whole command: Python start-up, the wait for the vehicle's
  1 Hz heartbeat, the transfer; the download also asks for the fence and rally lists);
* the same transfer in process with :class:`amgcs.link.Client` (``upload_mission``,
  ``download_items``), timed around the transfer only;
* MAVProxy (``mavproxy.py --master tcp:...``, commands on its standard input): ``wp load
  FILE`` timed from the command to "Sent all 1000 waypoints" (MAVProxy's own "Loaded 1000
  waypoints in X s" is printed too), ``wp save OUT`` to "Saved 1000 waypoints".

Every download is compared with the upload (command, frame, flags, params within 1e-3,
lat/lon within 1e-7 deg).

Rerun cost: ``amsim run --speedup 0 --duration SIM_S --tcp off --out udpout:127.0.0.1:PORT``
(on the ground, disarmed: DRIVE), its speed from its ``amsim: stopped: sim X s in Y s wall``
line and its CPU time (``os.wait4`` rusage), three ways: nobody on PORT; ``amgcs watch`` on
``udpin:127.0.0.1:PORT``; ``amgcs watch --rerun --save out.rrd`` there. The recording is read
back (``rerun.chunk.RrdReader``) for the scalars logged and the ATTITUDE samples kept.

10 vehicles: telemetry captured from a real ``amsim run`` (hovering at 2 m), re-encoded as
system ids 1..10 and interleaved by vehicle time, fed as fast as possible as amgcs feeds it
(each message into its vehicle's ``VehicleState``, the state to the view's ``log_state``) to
``open_viewer(ViewerOptions(save_path=...))`` in process; messages/s per wall and per CPU
second (all threads, the Rerun encoder included), ``close()`` (the final flush) included,
against the rate 10 vehicles send at 1x and the issue's 8500 messages/s (10 vehicles x 17
types x 50 Hz; ``tests/test_live_view.py`` checks what is drawn, not how fast).
"""

from __future__ import annotations

import math
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
N_ITEMS = 1000
REPEATS = int(os.environ.get("GCS_REPEATS", "3"))
SIM_S = float(os.environ.get("GCS_SIM_S", "600"))
LAT0, LON0 = 47.397742, 8.545594
#: What the issue budgets for 10 vehicles x 50 Hz telemetry (about 17 messages per tick).
ISSUE_RATE = 8500.0
STOPPED = re.compile(r"stopped: sim ([\d.]+) s in ([\d.]+) s wall")


def _free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _exe(name: str) -> str:
    return str(BIN / name) if (BIN / name).exists() else name


def mission_plan(n: int = N_ITEMS):
    """A take-off and ``n - 1`` waypoints on a 1 m grid north-east of the default home."""
    from amsim import mission_files as mf

    items = [mf.MissionItem.from_params(22, 3, (0.0, 0.0, 0.0, math.nan, LAT0, LON0, 3.0), current=True)]
    for i in range(1, n):
        lat = round(LAT0 + 9e-6 * (i % 40), 7)
        lon = round(LON0 + 1.3e-5 * (i // 40), 7)
        items.append(mf.MissionItem.from_params(16, 3, (0.0, 0.5, 0.0, math.nan, lat, lon, 3.0 + (i % 7))))
    return mf.MissionPlan(items=tuple(items), planned_home=(LAT0, LON0, 488.0))


def same_items(a, b) -> str:
    """'' when the item lists match (params 1e-3, lat/lon 1e-7 deg), else the first difference."""
    if len(a) != len(b):
        return f"{len(b)} items back, {len(a)} sent"
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        if (x.command, x.frame, bool(x.autocontinue)) != (y.command, y.frame, bool(y.autocontinue)):
            return f"item {i}: command/frame/autocontinue differ"
        for k, (u, v) in enumerate(zip(x.params, y.params, strict=True)):
            tol = 1.01e-7 if k in (4, 5) else 1e-3
            if not ((math.isnan(u) and math.isnan(v)) or abs(u - v) <= tol):
                return f"item {i}: param {k + 1} {u!r} != {v!r}"
    return ""


def _wpl_items(path: Path):
    """MAVProxy's saved file as MissionItems (our WPL reader; line 0 is the first item)."""
    from amsim import mission_files as mf

    return mf.load(path).items


def start_sitl(speedup: float, *extra: str) -> tuple[subprocess.Popen, int]:
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "amsim.cli", "run", "--tcp", f"127.0.0.1:{port}",
                             "--out", "udpout:127.0.0.1:9", "--speedup", f"{speedup:g}", "--state", "off",
                             *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    end = time.monotonic() + 60
    while time.monotonic() < end:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                return proc, port
        except OSError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("amsim did not open its TCP port")


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


class _MavProxy:
    """MAVProxy fed on standard input (as tests/test_external_tools.py drives it)."""

    def __init__(self, master: str, home: Path) -> None:
        from amsim.mavlink.modes import install_mavproxy_mode_map

        install_mavproxy_mode_map(home)
        self.text = ""
        self._lock = threading.Lock()
        self.proc = subprocess.Popen(
            [_exe("mavproxy.py"), f"--master={master}", "--nodtr", "--source-system=255"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env=dict(os.environ, HOME=str(home)), cwd=home, bufsize=1)
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._lock:
                self.text += line

    def wait_for(self, pattern: str, start: int = 0, timeout: float = 120.0) -> re.Match:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self._lock:
                m = re.compile(pattern).search(self.text, start)
            if m:
                return m
            if self.proc.poll() is not None:
                break
            time.sleep(0.002)
        raise RuntimeError(f"MAVProxy never printed {pattern!r}: ...{self.text[-1500:]}")

    def send(self, line: str) -> int:
        with self._lock:
            mark = len(self.text)
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return mark

    def close(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=5)


def _rng(values: list[float], fmt: str = ".0f") -> str:
    lo, hi = min(values), max(values)
    return f"{lo:{fmt}}" if f"{lo:{fmt}}" == f"{hi:{fmt}}" else f"{lo:{fmt}}–{hi:{fmt}}"


def bench_missions(repeats: int = REPEATS) -> dict[str, list[float]]:
    """Items/s of each way of moving the 1000-item mission; prints one line per way."""
    from amgcs.link import Client
    from amsim import mission_files as mf

    plan = mission_plan()
    res: dict[str, list[float]] = {}
    bad: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        files = {"plan": d / "m.plan", "waypoints": d / "m.waypoints"}
        for f in files.values():
            mf.save(plan, f)
        # with a state store, as a user runs it: each accepted upload is fsynced before its ACK
        proc, port = start_sitl(1.0, "--state", str(d / "state"))
        url = f"tcp:127.0.0.1:{port}"
        try:
            for r in range(repeats):
                for kind, f in files.items():  # amgcs as a command
                    t0 = time.perf_counter()
                    subprocess.run([_exe("amgcs"), "--connect", url, "mission", "upload", str(f)],
                                   check=True, capture_output=True, cwd=ROOT)
                    res.setdefault(f"cli upload {kind}", []).append(N_ITEMS / (time.perf_counter() - t0))
                    out = d / f"back{r}.{kind}"
                    t0 = time.perf_counter()
                    subprocess.run([_exe("amgcs"), "--connect", url, "mission", "download", "-o", str(out)],
                                   check=True, capture_output=True, cwd=ROOT)
                    res.setdefault(f"cli download {kind}", []).append(N_ITEMS / (time.perf_counter() - t0))
                    if diff := same_items(plan.items, mf.load(out).items):
                        bad.append(f"amgcs {kind}: {diff}")
            t0 = time.perf_counter()
            subprocess.run([_exe("amgcs"), "--connect", url, "status"], check=True, capture_output=True,
                           cwd=ROOT)
            res["cli status s"] = [time.perf_counter() - t0]
            with Client(url, timeout_s=10.0) as c:  # in process: the transfer alone
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    c.upload_mission(plan)
                    res.setdefault("client upload", []).append(N_ITEMS / (time.perf_counter() - t0))
                    t0 = time.perf_counter()
                    back = c.download_items(0)
                    res.setdefault("client download", []).append(N_ITEMS / (time.perf_counter() - t0))
                    if diff := same_items(plan.items, back):
                        bad.append(f"Client: {diff}")
            mp = _MavProxy(url, d)
            try:
                mp.wait_for("Detected vehicle")
                mp.wait_for(r"DRIVE>")
                for r in range(repeats):
                    t0 = time.perf_counter()
                    mark = mp.send(f"wp load {files['waypoints']}")
                    mp.wait_for(f"Sent all {N_ITEMS} waypoints", mark)
                    t1 = time.perf_counter()
                    mp.wait_for("MISSION_ACK: TYPE_MISSION: ACCEPTED", mark, timeout=10)
                    t2 = time.perf_counter()
                    res.setdefault("mavproxy upload", []).append(N_ITEMS / (t1 - t0))
                    res.setdefault("mavproxy upload to ack", []).append(N_ITEMS / (t2 - t0))
                    own = mp.wait_for(rf"Loaded {N_ITEMS} waypoints in ([\d.]+)s", mark)
                    res.setdefault("mavproxy own", []).append(N_ITEMS / max(float(own.group(1)), 1e-3))
                    saved = d / f"mavproxy{r}.waypoints"
                    t0 = time.perf_counter()
                    mark = mp.send(f"wp save {saved}")
                    mp.wait_for(f"Saved {N_ITEMS} waypoints to {re.escape(str(saved))}", mark)
                    res.setdefault("mavproxy download", []).append(N_ITEMS / (time.perf_counter() - t0))
                    if diff := same_items(plan.items, _wpl_items(saved)):
                        bad.append(f"MAVProxy: {diff}")
            finally:
                mp.close()
        finally:
            _stop(proc)
    print(f"missions: {N_ITEMS} items (take-off + waypoints) over TCP to one `amsim run --speedup 1`, "
          f"{repeats} repeats, items/s:")
    print(f"  amgcs mission upload   (subprocess, whole command) .plan {_rng(res['cli upload plan'])}, "
          f".waypoints {_rng(res['cli upload waypoints'])}")
    print(f"  amgcs mission download (subprocess, whole command) .plan {_rng(res['cli download plan'])}, "
          f".waypoints {_rng(res['cli download waypoints'])}   (amgcs status alone: "
          f"{res['cli status s'][0]:.2f} s)")
    print(f"  amgcs Client in process (transfer only)  upload {_rng(res['client upload'])}, "
          f"download {_rng(res['client download'])}")
    print(f"  MAVProxy wp load  {_rng(res['mavproxy upload'])} to 'Sent all' "
          f"({_rng(res['mavproxy upload to ack'])} to its MISSION_ACK ACCEPTED; MAVProxy's own "
          f"'Loaded in' figure {_rng(res['mavproxy own'])}), wp save {_rng(res['mavproxy download'])}")
    print("  downloads equal the upload: " + ("yes, every one" if not bad else "NO: " + "; ".join(bad)))
    return res


# ------------------------------------------------------------------------------ Rerun


def _cpu_of_wait4(proc: subprocess.Popen) -> float:
    _, status, ru = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return ru.ru_utime + ru.ru_stime


def _cpu_s(pid: int) -> float:
    import speedup as sp  # benchmarks/ is on sys.path: this file runs as a script

    return sp._cpu_s(pid)


def _udp_bound(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return True
    return False


def run_sitl_with(consumer: str, sim_s: float, rrd: Path | None) -> dict[str, float]:
    """``amsim run --speedup 0 --duration sim_s`` with ``consumer`` ('none', 'watch', 'rerun')
    on its UDP port; its speed, CPU and (with amgcs) amgcs's CPU."""
    port = _free_port(socket.SOCK_DGRAM)
    gcs = None
    if consumer != "none":
        cmd = [_exe("amgcs"), "--connect", f"udpin:127.0.0.1:{port}", "--timeout", "120", "watch"]
        if consumer == "rerun":
            cmd += ["--rerun", "--save", str(rrd)]
        gcs = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        end = time.monotonic() + 60
        while not _udp_bound(port) and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(0.5)
    sitl = subprocess.Popen([sys.executable, "-m", "amsim.cli", "run", "--tcp", "off", "--out",
                             f"udpout:127.0.0.1:{port}", "--speedup", "0", "--duration", f"{sim_s:g}",
                             "--state", "off"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=ROOT,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    assert sitl.stdout is not None
    out = ""
    for line in sitl.stdout:  # the world line is the last before Sitl.run: CPU from there
        out += line
        if out.count("\n") >= 2 and out.splitlines()[-2].startswith("amsim: system"):
            break
    cpu0, gcs0 = _cpu_s(sitl.pid), (_cpu_s(gcs.pid) if gcs is not None else 0.0)
    out += sitl.stdout.read()
    cpu = _cpu_of_wait4(sitl) - cpu0
    m = STOPPED.search(out)
    if m is None:
        raise RuntimeError(f"no summary line from amsim: {out[-500:]}")
    res = {"sim": float(m.group(1)), "wall": float(m.group(2)), "cpu": cpu,
           "out": float(re.search(r"messages out (\d+)", out).group(1))}
    if gcs is not None:
        time.sleep(0.3)
        res["gcs_cpu"] = _cpu_s(gcs.pid) - gcs0  # from the vehicle's start to its end (+0.3 s)
        gcs.send_signal(signal.SIGINT)  # watch ends on Ctrl-C, closing the .rrd
        try:
            _cpu_of_wait4_timeout(gcs, 60.0)
        except subprocess.TimeoutExpired:
            gcs.kill()
            gcs.wait()
            raise
    return res


def _cpu_of_wait4_timeout(proc: subprocess.Popen, timeout: float) -> float:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        pid, status, ru = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            proc.returncode = os.waitstatus_to_exitcode(status)
            return ru.ru_utime + ru.ru_stime
        time.sleep(0.05)
    raise subprocess.TimeoutExpired(proc.args, timeout)


def count_recording(path: Path) -> dict[str, float]:
    """Scalar values, scalar rows and ATTITUDE rows (``plots/.../attitude``) in an .rrd."""
    from rerun.chunk import RrdReader

    values = rows = att = 0
    for chunk in RrdReader(path).stream().to_chunks():
        ent = chunk.entity_path.lstrip("/")
        if chunk.is_static or not ent.startswith("plots/"):
            continue
        batch = chunk.to_record_batch()
        col = next((n for n in batch.schema.names if n.endswith(":scalars")), None)
        if col is None:
            continue
        n = batch.num_rows
        rows += n
        values += sum(len(v) for v in batch.column(col).to_pylist() if v is not None)
        if ent.endswith("/attitude"):
            att += n
    return {"values": values, "rows": rows, "attitude_rows": att}


def capture(seconds_wall: float = 6.0, speedup: float = 2.0) -> tuple[list, float]:
    """Telemetry of a real ``amsim run`` hovering at 2 m, as amgcs receives it (decoded
    pymavlink messages); and the sim seconds it spans."""
    import speedup as sp  # benchmarks/ is on sys.path: this file runs as a script

    from amsim.mavlink.dialect import mavlink

    rx = sp._Receiver()
    with tempfile.TemporaryDirectory() as tmp:
        params = Path(tmp) / "params.toml"
        params.write_text(sp.PARAMS_TOML)
        proc = subprocess.Popen([sys.executable, "-m", "amsim.cli", "run", "--tcp", "off", "--out",
                                 f"udpout:127.0.0.1:{rx.port}", "--speedup", f"{speedup:g}",
                                 "--params", str(params), "--state", "off"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
        try:
            if rx.sample(timeout_s=60.0) is None:
                raise RuntimeError("amsim run sent nothing")
            rx.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
            rx.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, 2.0)
            rx.drain()
            msgs: list = []
            end = time.monotonic() + seconds_wall
            while time.monotonic() < end:
                msgs += rx._recv(0.2)
        finally:
            _stop(proc)
            rx.close()
    times = [m.time_boot_ms for m in msgs if hasattr(m, "time_boot_ms")]
    return msgs, (max(times) - min(times)) / 1000.0


def fleet_feed(msgs: list, span_s: float, vehicles: int = 10) -> dict[str, float]:
    """Feed ``msgs`` as ``vehicles`` vehicles (sysid 1..N, re-encoded from each, interleaved by
    vehicle time) to ``open_viewer(save_path)`` as amgcs does (each message into its vehicle's
    state, ``amgcs.telemetry.Fleet``, the state into the view): messages/s per wall and CPU
    second, close() included."""
    from amgcs.telemetry import Fleet
    from amgcs.view import MESSAGE_TYPES, ViewerOptions, open_viewer
    from amsim.mavlink.dialect import roundtrip

    feed = []
    t = 0
    for i, m in enumerate(msgs):
        t = getattr(m, "time_boot_ms", t)
        for s in range(1, vehicles + 1):
            feed.append((t, i, s, roundtrip(m, s, 1)))
    feed.sort(key=lambda x: x[:3])
    stream = [m for *_, m in feed]
    used = sum(1 for m in stream if m.get_type() in MESSAGE_TYPES)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fleet.rrd"
        viewer = open_viewer(ViewerOptions(save_path=path))
        fleet = Fleet()
        w0, c0 = time.perf_counter(), time.process_time()
        for m in stream:
            state = fleet.feed(m)
            if state is not None:
                viewer.log_state(state, m.get_type())
        w1 = time.perf_counter()
        viewer.close()
        w2, c2 = time.perf_counter(), time.process_time()
        counts = count_recording(path)
    return {"messages": len(stream), "used": used, "rate_wall": len(stream) / (w2 - w0),
            "rate_log_only": len(stream) / (w1 - w0), "rate_cpu": len(stream) / (c2 - c0),
            "needed": len(msgs) / span_s * vehicles, "scalars": counts["values"],
            "scalars_rate": counts["values"] / (w2 - w0), "sim_s": span_s}


def bench_rerun(repeats: int = 2, sim_s: float = SIM_S) -> None:
    msgs, span = capture()
    att_hz = sum(1 for m in msgs if m.get_type() == "ATTITUDE") / span
    print(f"rerun: `amsim run --speedup 0 --duration {sim_s:g}` (on the ground, DRIVE), default "
          f"telemetry over UDP, {repeats} runs each; speed per wall s and per CPU s of the amsim process:")
    rows: dict[str, list[dict]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeats):
            for consumer in ("none", "watch", "rerun"):
                rrd = Path(tmp) / f"watch{r}.rrd"
                res = run_sitl_with(consumer, sim_s, rrd)
                if consumer == "rerun":
                    res.update(count_recording(rrd))
                rows.setdefault(consumer, []).append(res)
    names = {"none": "nobody listening", "watch": "amgcs watch", "rerun": "amgcs watch --rerun --save"}
    for consumer, rs in rows.items():
        line = (f"  {names[consumer]:27} {_rng([r['sim'] / r['wall'] for r in rs])}x wall, "
                f"{_rng([r['sim'] / r['cpu'] for r in rs])}x per CPU s; offered "
                f"{_rng([r['out'] / r['wall'] for r in rs])} msgs/s")
        if consumer != "none":
            line += f"; amgcs CPU {_rng([100 * r['gcs_cpu'] / r['wall'] for r in rs])} % of the run"
        if consumer == "rerun":
            line += (f"; logged {_rng([r['values'] / r['wall'] for r in rs])} scalars/s "
                     f"({_rng([r['rows'] / r['wall'] for r in rs])} rows/s), ATTITUDE kept "
                     f"{_rng([100 * r['attitude_rows'] / (att_hz * r['sim']) for r in rs])} %")
        print(line)
    f = [fleet_feed(msgs, span) for _ in range(repeats)]
    need = f[0]["needed"]
    worst = min(x["rate_wall"] for x in f)
    ok = "ok" if worst >= need else "BELOW GOAL"
    ok_issue = "ok" if worst >= ISSUE_RATE else "BELOW GOAL"
    print(f"  10 vehicles in process: {len(msgs)} captured messages ({span:.1f} s of hover telemetry, "
          f"{len(msgs) / span:.0f} msgs/s per vehicle at 1x, {att_hz:.0f} Hz ATTITUDE) x 10 sysids = "
          f"{f[0]['messages']} ({f[0]['used']} of types the view uses) into open_viewer(save_path): "
          f"{_rng([x['rate_wall'] for x in f])} msgs/s wall incl. close() "
          f"({_rng([x['rate_log_only'] for x in f])} state + log_state only, "
          f"{_rng([x['rate_cpu'] for x in f])} "
          f"per CPU s of all threads), {_rng([x['scalars_rate'] for x in f])} scalars/s; "
          f"needed at amsim's default rates {need:.0f}/s: {ok}; the issue's ~{ISSUE_RATE:.0f}/s: {ok_issue}")


def main() -> None:
    bench_missions()
    bench_rerun()


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    main()
