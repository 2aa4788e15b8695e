"""``amgcs watch --web``: a real ``amsim run``'s telemetry shown by Rerun's web viewer in headless Chromium.

The test process receives the SITL's UDP telemetry with pymavlink, feeds it to a
:class:`amgcs.view.LiveViewer` opened with ``web=True`` (and ``save_path``, to read
the same recording back), and drives Debian's ``chromium`` over the DevTools protocol
(``--remote-debugging-pipe``: NUL-separated JSON on file descriptors 3 and 4), taking
screenshots in real time: ``--screenshot`` with ``--virtual-time-budget`` fires before the
viewer's wasm has loaded (virtual time runs ahead of the real-time wasm compile), so it
only ever shows the "Loading" screen.

The screenshot must not be blank, must differ from the viewer before any data came, and
must contain the trail's environment colours (the 3D view drew the flight).
"""

from __future__ import annotations

import base64
import contextlib
import fcntl
import io
import json
import math
import os
import select
import subprocess
import tempfile
import time
from collections import defaultdict

import numpy as np
from PIL import Image
from pymavlink import mavutil
from rerun.chunk import RrdReader

from amgcs import view as lv
from amgcs.telemetry import Fleet
from amgcs.view import ViewerOptions, open_viewer
from amsim import mission_files as missions
from amsim import viz_blueprint as vb
from amsim.geo import Home
from amsim.world import default_world
from tests.helpers.sitl import ROOT, require_tool, start_sitl, stop_sitl

mavutil.set_dialect("all")
M = mavutil.mavlink
FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--use-gl=angle", "--use-angle=swiftshader",
         "--enable-unsafe-swiftshader", "--no-first-run", "--no-default-browser-check",
         "--disable-dev-shm-usage", "--hide-scrollbars")
SIZE = (1280, 800)


class Chromium:
    """Headless Chromium on a page, driven over ``--remote-debugging-pipe``."""

    def __init__(self, exe: str, url: str) -> None:
        self._dir = tempfile.TemporaryDirectory(prefix="amgcs-chromium-")
        r, self._to_browser = os.pipe()
        self._from_browser, w = os.pipe()
        # Chromium reads commands on fd 3 and answers on fd 4. Move the child's ends above 4
        # first so that dup2 onto 3 and 4 always makes new (inheritable) descriptors.
        child_r = fcntl.fcntl(r, fcntl.F_DUPFD_CLOEXEC, 10)
        child_w = fcntl.fcntl(w, fcntl.F_DUPFD_CLOEXEC, 10)
        os.close(r)
        os.close(w)

        def pipes_on_3_and_4() -> None:
            os.dup2(child_r, 3)
            os.dup2(child_w, 4)

        cmd = [exe, *FLAGS, f"--window-size={SIZE[0]},{SIZE[1]}", "--remote-debugging-pipe",
               f"--user-data-dir={self._dir.name}", url]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, preexec_fn=pipes_on_3_and_4,
                                     close_fds=False)
        os.close(child_r)
        os.close(child_w)
        self._buf = b""
        self._id = 0
        self._session: str | None = None
        try:
            page = next(t for t in self.call("Target.getTargets")["targetInfos"] if t["type"] == "page")
            self._session = self.call("Target.attachToTarget", targetId=page["targetId"],
                                      flatten=True)["sessionId"]
            self.call("Emulation.setDeviceMetricsOverride", width=SIZE[0], height=SIZE[1],
                      deviceScaleFactor=1, mobile=False)
        except BaseException:
            self.close()
            raise

    def call(self, method: str, timeout: float = 30.0, **params):
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params}
        if self._session is not None and not method.startswith(("Target.", "Browser.")):
            msg["sessionId"] = self._session
        os.write(self._to_browser, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            while b"\0" in self._buf:
                raw, self._buf = self._buf.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self._id:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply["result"]
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"chromium did not answer {method}")
            ready, _, _ = select.select([self._from_browser], [], [], left)
            if ready:
                chunk = os.read(self._from_browser, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed its DevTools pipe")
                self._buf += chunk

    def screenshot(self) -> np.ndarray:
        png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))

    def evaluate(self, expression: str):
        return self.call("Runtime.evaluate", expression=expression, returnByValue=True)["result"].get("value")

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.call("Browser.close", timeout=5)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        for fd in (self._to_browser, self._from_browser):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._dir.cleanup()


def distinct_colours(img: np.ndarray) -> int:
    return len(np.unique(img.reshape(-1, 3) >> 3, axis=0))


def pixels_near(img: np.ndarray, rgb: tuple[int, int, int], tol: int = 24) -> int:
    return int(np.all(np.abs(img.astype(int) - np.array(rgb)) <= tol, axis=-1).sum())


def wait_until(pred, timeout: float, step: float = 1.0):
    deadline = time.monotonic() + timeout
    while True:
        value = pred()
        if (value is not None and value is not False) or time.monotonic() > deadline:
            return value
        time.sleep(step)


class Feeder:
    """pymavlink on the SITL's UDP port; every message into the vehicle's state, the state into
    the viewer (as amgcs does)."""

    def __init__(self, udp_port: int, viewer: lv.LiveViewer) -> None:
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{udp_port}", source_system=250,
                                               source_component=190)
        self.viewer = viewer
        self.fleet = Fleet()
        self.count: dict[str, int] = defaultdict(int)
        self.boot_ms: list[int] = []  # the vehicle's time_boot_ms at each message the view reads
        self.logged_ms: list[int] = []  # ... of those it always logs (not fallbacks)
        self.last: dict[str, object] = {}

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            m = self.conn.recv_match(blocking=True, timeout=0.1)
            if m is None or m.get_type() == "BAD_DATA" or m.get_srcSystem() != 1:
                continue
            d = m.to_dict()
            state = self.fleet.feed(m)
            if state is not None:
                self.viewer.log_state(state, m.get_type())
            kind = m.get_type()
            self.count[kind] += 1
            self.last[kind] = m
            if kind in lv.MESSAGE_TYPES and state is not None and state.time_boot_ms is not None:
                # the time the view logs it at: the vehicle's latest time_boot_ms, which may come
                # from a message the view does not draw (SCALED_IMU, SYSTEM_TIME, ...)
                self.boot_ms.append(state.time_boot_ms)
            if kind in ("ATTITUDE", "GLOBAL_POSITION_INT"):
                self.logged_ms.append(d["time_boot_ms"])

    def until(self, kind: str, pred, timeout: float = 60.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.pump(0.05)
            m = self.last.get(kind)
            if m is not None and pred(m):
                return m
        raise AssertionError(f"no {kind} as wanted within {timeout} s")

    def command(self, cmd: int, *params: float) -> None:
        p = [*params] + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, 1, cmd, 0, *p)

    def goto_local(self, n: float, e: float, d: float) -> None:
        self.conn.mav.set_position_target_local_ned_send(0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                         n, e, d, 0, 0, 0, 0, 0, 0, 0, 0)


def test_web_viewer_shows_a_live_flight(tmp_path):
    chromium = require_tool("chromium")
    rrd = tmp_path / "watch.rrd"
    sitl = start_sitl(speedup=4.0)
    viewer = open_viewer(ViewerOptions(web=True, save_path=rrd, web_port=0, grpc_port=0))
    browser = None
    try:
        assert viewer.url is not None and viewer.url.startswith("http://127.0.0.1:")
        browser = Chromium(chromium, viewer.url)
        # the viewer with no data yet: wait for the app to start (a canvas, and no "Loading")
        loaded = wait_until(lambda: browser.evaluate(
            "!!document.querySelector('canvas') && !document.body.innerText.includes('Loading')"), 90)
        assert loaded, "the Rerun web viewer did not load"
        empty = wait_until(lambda: (lambda img: img if distinct_colours(img) > 20 else None)(
            browser.screenshot()), 60)  # the viewer's panels drawn, still without data
        empty = browser.screenshot() if empty is None else empty

        viewer.log_world(default_world(Home()))  # the SITL's world: its lake
        viewer.log_mission(1, missions.load(ROOT / "missions" / "fly_sail_drive.plan"))
        feeder = Feeder(sitl.udp_port, viewer)
        feeder.conn.wait_heartbeat(timeout=30)
        feeder.pump(1.0)
        feeder.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        feeder.pump(0.5)
        feeder.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 4.0)
        feeder.until("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 3500)
        feeder.until("HEARTBEAT", lambda m: m.custom_mode == 3 << 16)  # FLY
        feeder.goto_local(12.0, 8.0, -4.0)
        feeder.until("LOCAL_POSITION_NED", lambda m: math.hypot(m.x - 12, m.y - 8) < 1.0)
        feeder.command(M.MAV_CMD_NAV_LAND)
        feeder.until("HEARTBEAT", lambda m: m.type == M.MAV_TYPE_GROUND_ROVER and m.custom_mode == 16 << 16)
        feeder.goto_local(0.0, 0.0, 0.0)
        feeder.pump(6.0)
        viewer.flush()

        air, ground = vb.ENVIRONMENT_COLORS["air"], vb.ENVIRONMENT_COLORS["ground"]

        def drawn():
            img = browser.screenshot()
            return img if pixels_near(img, air) > 30 and pixels_near(img, ground) > 10 else None

        shot = wait_until(drawn, 90, step=2.0)
        final = shot if shot is not None else browser.screenshot()
        Image.fromarray(final).save(tmp_path / "web_viewer.png")
        Image.fromarray(empty).save(tmp_path / "web_viewer_empty.png")
        print(f"\nscreenshots in {tmp_path}: distinct colours {distinct_colours(empty)} empty, "
              f"{distinct_colours(final)} with data; air pixels {pixels_near(final, air)}, "
              f"ground pixels {pixels_near(final, ground)}")
        assert final.shape[0] >= 600 and final.shape[1] == SIZE[0]
        assert final.std() > 10 and distinct_colours(final) > 200, "blank screenshot"
        assert np.mean(np.any(final != empty, axis=-1)) > 0.05, "no change once data came"
        assert pixels_near(empty, air) < 5, "the trail colour was there before any data"
        assert shot is not None, "the trail (air and ground colours) never showed in the 3D view"
    finally:
        if browser is not None:
            browser.close()
        viewer.close()
        stop_sitl(sitl)

    # the same recording, read back: what the browser was shown
    reader = RrdReader(rrd)
    assert [r.application_id for r in reader.recordings()] == [lv.APPLICATION_ID]
    entities: dict[str, int] = defaultdict(int)
    t_min, t_max = math.inf, -math.inf
    for chunk in reader.stream().to_chunks():
        path = chunk.entity_path.lstrip("/")
        entities[path] += chunk.num_rows
        if not chunk.is_static:
            t = chunk.to_record_batch().column(vb.TIMELINE).cast("int64").to_numpy()
            t_min, t_max = min(t_min, t.min()), max(t_max, t.max())
    v = vb.vehicle_entities(lv.vehicle_prefix(1))
    # the time range is the span of time_boot_ms fed: from the first message the view
    # reads to the last one it logs (a trailing ATTITUDE_QUATERNION or LOCAL_POSITION_NED
    # is a fallback, not logged while ATTITUDE and GLOBAL_POSITION_INT come)
    assert t_min == min(feeder.boot_ms) * 1_000_000
    assert max(feeder.logged_ms) * 1_000_000 <= t_max <= max(feeder.boot_ms) * 1_000_000
    assert entities[v.group("position")] == feeder.count["GLOBAL_POSITION_INT"] + 1  # + the style
    assert entities[v.group("attitude")] == feeder.count["ATTITUDE"] + 1
    assert entities[v.group("actuators")] == feeder.count["SERVO_OUTPUT_RAW"] + 1
    assert entities[v.trail_block(0)] > 0 and entities[v.home] == 1
    assert entities["world/water/lake"] == 1 and entities[f"{v.mission}/waypoints"] >= 1
    assert entities[v.log] >= 4  # environment, mode, armed, takeoff/land changes, texts

