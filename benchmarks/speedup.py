"""Speed figures of issue 7: per-environment sim seconds per CPU second, ``--speedup F``
against the wall clock on a real ``amsim run`` process, and a py-spy profile of the SITL.

Per environment: each environment's compiled model + controller at 400 Hz, timed with
``time.process_time`` (best of 5), called 8 steps at a time as the vehicle does and in one
10 s call, with the fixed cost of one call and the cost of one step (goals: flying >= 200x,
ground and water >= 500x). ``benchmarks/run.py`` prints the same per wall second.

One control period (:func:`vehicle_cpu`): ``Vehicle.advance`` as a whole (autopilot, plant,
navigation with data-sheet sensors), CPU microseconds per period hovering and per
environment over the headline mission (issue 14's 500x is 40 us per 20 ms period).

``--speedup F``:

A receiver (this process) listens on a UDP port; ``amsim run --tcp off --out
udpout:127.0.0.1:PORT --speedup F`` streams its default telemetry there. The receiver arms
the vehicle and takes off to 2 m (COMMAND_LONG over the same UDP link), so the figures are
for the most expensive environment, hovering with its controller. Battery failsafe
actions are set to 0 (report only) through a ``--params`` file, so a long or fast run keeps
hovering instead of returning home.

Sampling: every 0.5 s the receiver empties its socket (stale datagrams), waits for the next
datagram that carries a ``time_boot_ms`` (ATTITUDE, 25 Hz of sim time, and others) and
records ``(receiver wall clock, time_boot_ms)``; the sim time in a datagram is the
vehicle's when it was sent. After 2 s of settling:

* achieved speed-up = least-squares slope of sim time over wall time in the window
  (and the end-to-end ratio);
* at 1x, drift = (sim elapsed - wall elapsed) / wall elapsed over the window, in %, and the
  largest excursion of (sim - wall) from its start value, in ms.

Windows: 1x over ``SPEEDUP_DRIFT_S`` (default 60 s; the issue asks 10 min:
``make bench-long`` sets 600), 10x, 50x and 0 (as fast as possible) over
``SPEEDUP_WINDOW_S`` (default 15 s). Goals: >= 0.95 F for F = 1, 10, 50; drift < 0.5 % at 1x.
At 0 the CPU time of the amsim process (``/proc/PID/stat``) over the window is reported too.

Profile: a fifth run at ``--speedup 0`` with py-spy attached (``py-spy record --pid``,
250 Hz, raw stacks), summarised as the share of ``Sitl.step`` per function
(``SPEEDUP_PROFILE=0`` skips it).
"""

from __future__ import annotations

import math
import os
import select
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amsim.mavlink.dialect import Codec, mavlink

SAMPLE_EVERY_S = 0.5
SETTLE_S = 2.0
TAKEOFF_ALT_M = 2.0
PARAMS_TOML = "[params]\nFS_BATT_LOW_ACT = 0.0\nFS_BATT_CRT_ACT = 0.0\n"


@dataclass
class SpeedupResult:
    speedup: float
    window_s: float  # wall seconds measured
    slope: float  # sim s per wall s, least squares
    ratio: float  # end to end
    drift_pct: float  # (sim - wall) / wall at the end, %
    max_offset_ms: float  # largest |(sim - wall) - start value|
    samples: int
    landed_state: int  # EXTENDED_SYS_STATE.landed_state seen last (2 = in air)
    cpu_rate: float  # sim s per CPU s of the amsim process over the window (nan: unknown)
    trace: tuple[tuple[float, float], ...] = ()  # (wall since start, (sim - wall) offset) per sample


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process so far (Linux /proc; nan elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return float("nan")


class _Receiver:
    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.codec = Codec(255, 190)
        self.peer: tuple[str, int] | None = None
        self.landed_state = -1

    def close(self) -> None:
        self.sock.close()

    def _recv(self, timeout_s: float) -> list:
        """Messages of the next datagram (waiting up to ``timeout_s``), or []."""
        r, _, _ = select.select([self.sock], [], [], timeout_s)
        if not r:
            return []
        data, self.peer = self.sock.recvfrom(65536)
        msgs = self.codec.parse(data, datagram=True)
        for m in msgs:
            if m.get_type() == "EXTENDED_SYS_STATE":
                self.landed_state = m.landed_state
        return msgs

    def drain(self) -> None:
        while True:
            try:
                self.sock.recv(65536)
            except BlockingIOError:
                return

    def sample(self, timeout_s: float = 5.0) -> tuple[float, float] | None:
        """``(wall, sim)`` from the next fresh datagram with a ``time_boot_ms``."""
        self.drain()
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            msgs = self._recv(end - time.monotonic())
            wall = time.monotonic()
            for m in msgs:
                tb = getattr(m, "time_boot_ms", None)
                if tb is not None:
                    return wall, tb / 1000.0
        return None

    def command(self, cmd: int, *params: float, timeout_s: float = 10.0) -> int:
        """Send COMMAND_LONG until its COMMAND_ACK comes; returns the result (-1: none)."""
        p = [*params, *[0.0] * (7 - len(params))]
        msg = mavlink.MAVLink_command_long_message(1, 1, cmd, 0, *p)
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if self.peer is not None:
                self.sock.sendto(self.codec.encode(msg), self.peer)
            until = time.monotonic() + 0.5
            while time.monotonic() < until:
                for m in self._recv(until - time.monotonic()):
                    if m.get_type() == "COMMAND_ACK" and m.command == cmd:
                        return m.result
        return -1


def measure(speedup: float, window_s: float, profile_to: Path | None = None) -> SpeedupResult:
    """Start ``amsim run --speedup F``, take off, then sample for ``window_s`` wall seconds.

    ``profile_to``: also record the process with py-spy over the window (raw, by function)."""
    rx = _Receiver()
    with tempfile.TemporaryDirectory() as tmp:
        params = Path(tmp) / "params.toml"
        params.write_text(PARAMS_TOML)
        proc = subprocess.Popen(
            [sys.executable, "-m", "amsim.cli", "run", "--tcp", "off", "--out",
             f"udpout:127.0.0.1:{rx.port}", "--speedup", f"{speedup:g}", "--params", str(params),
             "--state", "off"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            if rx.sample(timeout_s=60.0) is None:
                raise RuntimeError("amsim run sent nothing")
            if rx.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0) != 0:
                raise RuntimeError("arming refused")
            if rx.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"),
                          float("nan"), TAKEOFF_ALT_M) != 0:
                raise RuntimeError("takeoff refused")
            time.sleep(SETTLE_S)
            spy = None
            if profile_to is not None:
                spy = subprocess.Popen(
                    [_py_spy(), "record", "--pid", str(proc.pid), "--duration", f"{window_s:.0f}",
                     "--rate", "250", "--nonblocking", "--format", "raw",
                     "--output", str(profile_to)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            samples = []
            cpu0 = _cpu_s(proc.pid)
            t_end = time.monotonic() + window_s
            while time.monotonic() < t_end:
                s = rx.sample()
                if s is not None:
                    samples.append(s)
                time.sleep(max(0.0, min(SAMPLE_EVERY_S, t_end - time.monotonic())))
            s = rx.sample()
            if s is not None:
                samples.append(s)
            cpu1 = _cpu_s(proc.pid)
            if spy is not None:
                spy.wait(timeout=window_s + 30)
            for _ in range(200):  # a fresh EXTENDED_SYS_STATE (1 Hz of sim time)
                rx.landed_state = -1
                rx._recv(1.0)
                if rx.landed_state >= 0:
                    break
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            rx.close()
    w = np.array([a for a, _ in samples])
    s = np.array([b for _, b in samples])
    slope = float(np.polyfit(w - w[0], s - s[0], 1)[0])
    ratio = float((s[-1] - s[0]) / (w[-1] - w[0]))
    offset = (s - s[0]) - (w - w[0])
    drift_pct = 100.0 * float(offset[-1] / (w[-1] - w[0]))
    return SpeedupResult(speedup, float(w[-1] - w[0]), slope, ratio, drift_pct,
                         1000.0 * float(np.max(np.abs(offset))), len(samples), rx.landed_state,
                         float((s[-1] - s[0]) / (cpu1 - cpu0)) if cpu1 > cpu0 else float("nan"),
                         tuple(zip((w - w[0]).tolist(), offset.tolist(), strict=True)))


ENV_GOALS = {"fly": 200.0, "drive": 500.0, "sail": 500.0}


def environments_cpu(repeats: int = 5) -> dict[str, tuple[float, float, float, float]]:
    """Sim seconds per CPU second of each environment's compiled model + controller at
    400 Hz, as the vehicle calls it (8 steps per call, the plant's compiled loop through its
    entry point with its own parameter and work arrays) and in one 10 s call; with the cost
    of one call (``n = 0``: argument unboxing) and of one step, best of ``repeats`` (the
    issue's figure is per CPU second; run.py's is per wall second)."""

    from amsim import closed_loop
    from amsim.compiled import compiled
    from amsim.control import drive as drive_ctl
    from amsim.control import fly as fly_ctl
    from amsim.control import sail as sail_ctl
    from amsim.params import Params, kernel
    from amsim.physics import air, ground, water

    p = Params()
    dt = 1.0 / 400.0
    x_fly = np.zeros(air.N_STATE)
    x_fly[2] = -2.0
    x_fly[12:16] = air.hover_rotor_speed(kernel(p.air))
    rows, cols = closed_loop.WORK_ROWS, {"fly": closed_loop.FLY_COLUMNS,
                                         "drive": closed_loop.DRIVE_COLUMNS,
                                         "sail": closed_loop.SAIL_COLUMNS}
    args = {
        "fly": lambda n: (x_fly, np.empty(16), fly_ctl.make_target(2, 2, -2), np.zeros(fly_ctl.N_CTRL),
                          np.zeros(3), air.params_array(p.air), fly_ctl.params_array(p.fly, p.limits),
                          dt, n, math.inf, True, np.zeros(16), closed_loop.NO_ROTOR_FAULT,
                          np.empty((1, cols["fly"])), False, np.empty((rows, 16))),
        "drive": lambda n: (np.array([0.0, 0.0, math.pi]), drive_ctl.make_target(8, 8), np.zeros(1),
                            drive_ctl.params_array(p.drive, p.limits), ground.params_array(p.ground),
                            dt, n, np.zeros(3), closed_loop.NO_PAIR_FAULT,
                            np.empty((1, cols["drive"])), False, np.empty((rows, 3))),
        "sail": lambda n: (np.zeros(6), sail_ctl.make_target(5, 5), np.zeros(1), np.zeros(5),
                           sail_ctl.params_array(p.sail, p.limits, p.water),
                           water.params_array(p.water, p.air.mass_kg, p.air.Izz_kg_m2), dt, n,
                           np.zeros(6), closed_loop.NO_PAIR_FAULT, np.empty((1, cols["sail"])),
                           False, np.empty((rows, 6))),
    }
    loops = {"fly": closed_loop.fly_loop, "drive": closed_loop.drive_loop,
             "sail": closed_loop.sail_loop}
    out = {}
    for name, make in args.items():
        cost = {}
        for n, reps in ((0, 5000), (8, 5000), (4000, 20)):
            a = make(n)
            f = compiled(loops[name], a)  # load / compile
            best = math.inf
            for _ in range(repeats):
                t0 = time.process_time()
                for _ in range(reps):
                    f(*a)
                best = min(best, (time.process_time() - t0) / reps)
            cost[n] = best
        out[name] = (8 * dt / cost[8], 4000 * dt / cost[4000], cost[0] * 1e6, cost[4000] / 4000 * 1e6)
    return out


def vehicle_cpu(repeats: int = 3) -> dict[str, tuple[float, int]]:
    """CPU microseconds of one control period (``Vehicle.advance``: autopilot, plant,
    navigation with data-sheet sensors) per environment: hovering at 2 m in the default world
    (best of ``repeats`` × 1000 periods), and the mean per environment over the headline
    mission (``missions/fly_sail_drive.plan`` in ``missions/worlds/breezy_lake.toml``, seed 1:
    gusts, waves, a lake). Returns name -> (us per period, periods)."""
    import collections

    from amsim.api import Simulation

    root = Path(__file__).resolve().parents[1]
    sim = Simulation(seed=1)
    sim.arm()
    sim.takeoff(2.0)
    sim.run_for(8.0)
    best = math.inf
    for _ in range(repeats):
        t0 = time.process_time()
        for _ in range(1000):
            sim.vehicle.advance()
        best = min(best, (time.process_time() - t0) / 1000)
    out = {"hover": (best * 1e6, 1000)}
    sim = Simulation(world=str(root / "missions" / "worlds" / "breezy_lake.toml"), seed=1,
                     plan=str(root / "missions" / "fly_sail_drive.plan"))
    sim.arm()
    sim.start_mission()
    v, spent, count = sim.vehicle, collections.defaultdict(float), collections.Counter()
    advance = v.advance

    def timed(ticks: int = 8) -> None:
        env, t0 = v.env.name.lower(), time.process_time()
        advance(ticks)
        spent[env] += time.process_time() - t0
        count[env] += 1

    v.advance = timed
    sim.run_mission(timeout_s=900)
    for env in spent:
        out[f"mission {env}"] = (spent[env] / count[env] * 1e6, count[env])
    return out


def machine() -> str:
    """CPU model, cores, load and the versions the figures depend on (for RESULTS.md)."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    model = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        model = platform.processor() or platform.machine()
    versions = []
    for pkg in ("numpy", "numba", "scipy", "rotorpy"):
        try:
            versions.append(f"{pkg} {version(pkg)}")
        except PackageNotFoundError:
            versions.append(f"{pkg} -")
    try:
        load = " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        load = "?"
    return (f"{model}, {os.cpu_count()} cores (load avg {load}), {platform.system()} "
            f"{platform.release()}, Python {platform.python_version()}, {', '.join(versions)}")


def _py_spy() -> str:
    exe = Path(sys.executable).with_name("py-spy")
    return str(exe) if exe.exists() else "py-spy"


def summarize_profile(raw: Path, root: str = "Sitl.step", depth: int = 3, min_pct: float = 2.0,
                      top: int = 8) -> list[str]:
    """py-spy raw (collapsed) stacks -> an indented tree of the time under ``root`` by
    function (share of the samples inside ``root``, inclusive, and self), then the source
    lines with the most self time (a compiled numba call counts as its calling line)."""
    tree: dict = {}
    leaves: dict[str, int] = {}
    total = 0
    for line in raw.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        frames = stack.split(";")
        names = [f.split(" (")[0] + " (" + f.split(" (")[1].split(":")[0].split("/")[-1] + ")"
                 if " (" in f else f for f in frames]
        at = next((i for i, n in enumerate(names) if n.startswith(root + " ")), None)
        if at is None:
            continue
        n = int(count)
        total += n
        leaf = frames[-1].split(" (")[0] + " (" + frames[-1].split("/")[-1] if " (" in frames[-1] \
            else frames[-1]
        leaves[leaf] = leaves.get(leaf, 0) + n
        node = tree
        for name in names[at + 1:at + 1 + depth]:
            entry = node.setdefault(name, [0, {}])
            entry[0] += n
            node = entry[1]
    pct = 100.0 / max(total, 1)
    out = [f"{root}: {total} samples = 100 %"]

    def walk(node: dict, indent: int) -> None:
        for name, (n, children) in sorted(node.items(), key=lambda kv: -kv[1][0]):
            if n * pct >= min_pct:
                own = n - sum(c[0] for c in children.values())
                out.append(f"{'  ' * indent}{n * pct:5.1f}%  {name}" +
                           (f"  (self {own * pct:.1f}%)" if children and indent < depth else ""))
                walk(children, indent + 1)

    walk(tree, 1)
    out.append("most self time (line):")
    for name, n in sorted(leaves.items(), key=lambda kv: -kv[1])[:top]:
        out.append(f"  {n * pct:5.1f}%  {name}")
    return out


def profile(window_s: float = 10.0) -> list[str]:
    """Where the time of ``amsim run --speedup 0`` (hovering) goes, by py-spy."""
    try:
        subprocess.run([_py_spy(), "--version"], check=True, capture_output=True)
    except (OSError, subprocess.CalledProcessError):
        return ["py-spy not installed: pip install -e '.[bench]'"]
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "profile.txt"
        r = measure(0.0, window_s, profile_to=raw)
        if not raw.exists():
            return ["py-spy could not attach (ptrace not permitted?)"]
        lines = summarize_profile(raw)
    return [f"profile of `amsim run --speedup 0` hovering, {r.slope:.0f}x while sampled by py-spy "
            f"(250 Hz, {window_s:.0f} s), share of Sitl.step (inclusive):", *lines]


def main() -> list[SpeedupResult]:
    print("per environment, sim s per CPU s (time.process_time, best of 5; model + controller, 400 Hz):")
    for name, (chunked, bulk, call_us, step_us) in environments_cpu().items():
        ok = "ok" if chunked >= ENV_GOALS[name] else "BELOW GOAL"
        print(f"  {name:6} {chunked:7.0f}x (8-step calls)  {bulk:7.0f}x (10 s calls)   one call "
              f"{call_us:.1f} us + {step_us:.2f} us per step   goal {ENV_GOALS[name]:.0f}x: {ok}")
    print("one control period (Vehicle.advance, data-sheet sensors), CPU us (time.process_time):")
    for name, (us, n) in vehicle_cpu().items():
        print(f"  {name:14} {us:7.1f} us per period ({n} periods)   goal 40 us (500x)")
    drift_s = float(os.environ.get("SPEEDUP_DRIFT_S", "60"))
    window_s = float(os.environ.get("SPEEDUP_WINDOW_S", "15"))
    print(f"speedup: real `amsim run` hovering at {TAKEOFF_ALT_M:.0f} m, default telemetry over UDP; "
          f"time_boot_ms vs the receiver's wall clock, sampled every {SAMPLE_EVERY_S} s "
          f"(1x over {drift_s:.0f} s, others over {window_s:.0f} s)")
    out = []
    for f, win in ((1.0, drift_s), (10.0, window_s), (50.0, window_s), (0.0, window_s)):
        r = measure(f, win)
        out.append(r)
        state = {2: "in air", 1: "ON GROUND", 3: "taking off", 4: "LANDING"}.get(r.landed_state, "?")
        if f > 0:
            ok = "ok" if r.slope >= 0.95 * f else "BELOW GOAL"
            line = (f"  --speedup {f:<4g} achieved {r.slope:8.3f}x (end to end {r.ratio:.3f}x) over "
                    f"{r.window_s:.0f} s wall, {r.samples} samples, {state}   goal >= {0.95 * f:g}x: {ok}")
            if f == 1.0:
                ok = "ok" if abs(r.drift_pct) < 0.5 else "ABOVE GOAL"
                line += (f"\n  --speedup 1    drift {r.drift_pct:+.4f} % over {r.window_s:.0f} s "
                         f"(largest |sim - wall| excursion {r.max_offset_ms:.1f} ms)   goal < 0.5 %: {ok}")
        else:
            line = (f"  --speedup 0    achieved {r.slope:8.0f}x (as fast as the machine allows) over "
                    f"{r.window_s:.0f} s wall, {r.samples} samples, {state}; {r.cpu_rate:.0f}x per CPU "
                    f"second of the amsim process")
        print(line)
    if os.environ.get("SPEEDUP_PROFILE", "1") != "0":
        for line in profile():
            print("  " + line)
    return out


if __name__ == "__main__":
    main()
