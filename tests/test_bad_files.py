"""Bad files given to ``amgcs`` and ``amsim``: one error line naming the file and the place
(line, item or key), no traceback, and nothing changed.

- missions (``amgcs mission validate/show/upload``): a ``.plan`` with a bad JSON value or
  broken JSON, a WPL with a bad line, an unsupported command; after a failed upload the
  vehicle still has its old mission (downloaded and compared);
- worlds (``amsim run --world``): a bad TOML line, a bad GeoJSON ring (inline or in a
  ``.geojson`` file), an unknown key; ``amsim run`` exits before it opens a port;
- parameters (``amsim run --params``, ``amgcs param load``): bad TOML, an unknown name, a
  value out of range; the file stays byte for byte, the vehicle's parameters unchanged.
"""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from amsim import mission_files as mf
from tests.helpers.amgcs_cli import amgcs, ok
from tests.helpers.sitl import ROOT, SitlProcess, free_port, start_sitl, stop_sitl

PLAN = ROOT / "missions" / "ground_hop.plan"
WAYPOINTS = ROOT / "missions" / "ground_hop.waypoints"
WORLD = ROOT / "amsim" / "data" / "default_world.toml"
PONDS = ROOT / "missions" / "worlds" / "hills_ponds.toml"


def one_error(result: subprocess.CompletedProcess[str]) -> str:
    """Exit 1, no traceback, exactly one ``Error:`` line (and nothing else on stderr but a
    progress bar); returns that line."""
    assert result.returncode == 1, f"exit {result.returncode}\n{result.stdout}\n{result.stderr}"
    assert "Traceback" not in result.stderr, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("Error: ")]
    assert len(errors) == 1, result.stderr
    assert all(line == errors[0] or line.lstrip().startswith("uploading") for line in lines), result.stderr
    return errors[0]


# --------------------------------------------------------------------------- bad missions


def _plan_with(tmp: Path, name: str, change) -> Path:
    data = json.loads(PLAN.read_text())
    change(data)
    path = tmp / name
    path.write_text(json.dumps(data, indent=4))
    return path


def _wpl_with(tmp: Path, name: str, line_no: int, change) -> Path:
    lines = WAYPOINTS.read_text().splitlines()
    lines[line_no - 1] = change(lines[line_no - 1])
    path = tmp / name
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def bad_missions(tmp_path_factory) -> dict[str, tuple[Path, str]]:
    """name -> (file, the place its error must name)."""
    tmp = tmp_path_factory.mktemp("missions")

    def bad_value(d):
        d["mission"]["items"][2]["params"][4] = "north"

    def unsupported(d):
        d["mission"]["items"][1]["command"] = 31000

    broken = tmp / "broken.plan"
    broken.write_text(PLAN.read_text().replace('"frame": 3,', '"frame": 3,,', 1))
    line = next(n for n, s in enumerate(PLAN.read_text().splitlines(), 1) if '"frame": 3,' in s)
    return {
        "plan_bad_value": (_plan_with(tmp, "bad_value.plan", bad_value), "item 3: params[4]"),
        "plan_broken_json": (broken, f"broken.plan:{line}:"),
        "wpl_bad_line": (_wpl_with(tmp, "bad_line.waypoints", 4,
                                   lambda s: s.replace("\t16\t", "\t16\tx\t", 1)), "bad_line.waypoints:4:"),
        "wpl_bad_number": (_wpl_with(tmp, "bad_number.waypoints", 3, lambda s: s.replace("0.5", "half", 1)),
                           "bad_number.waypoints:3:"),
        "plan_unsupported": (_plan_with(tmp, "unsupported.plan", unsupported), "item 2 (seq 1)"),
        "wpl_unsupported": (_wpl_with(tmp, "unsupported.waypoints", 3,
                                      lambda s: s.replace("\t16\t", "\t31000\t", 1)),
                            "unsupported.waypoints:3: seq 1"),
    }


PARSE_ERRORS = ["plan_bad_value", "plan_broken_json", "wpl_bad_line", "wpl_bad_number"]
ALL_MISSIONS = [*PARSE_ERRORS, "plan_unsupported", "wpl_unsupported"]


@pytest.mark.parametrize("case", ALL_MISSIONS)
def test_validate_names_the_file_and_the_place(bad_missions, case):
    path, place = bad_missions[case]
    line = one_error(amgcs("mission", "validate", str(path)))
    assert str(path) in line and place in line, line


@pytest.mark.parametrize("case", PARSE_ERRORS)
def test_show_of_a_file_that_does_not_parse_names_the_place(bad_missions, case):
    path, place = bad_missions[case]
    line = one_error(amgcs("mission", "show", str(path)))
    assert str(path) in line and place in line, line


@pytest.fixture(scope="module")
def ground() -> Iterator[SitlProcess]:
    s = start_sitl(speedup=20.0)
    yield s
    stop_sitl(s)


def test_failed_upload_leaves_the_old_mission(ground, bad_missions, tmp_path):
    ok(amgcs("mission", "upload", str(PLAN), sitl=ground))
    old = mf.load(PLAN).items
    for case in ALL_MISSIONS:
        path, place = bad_missions[case]
        line = one_error(amgcs("mission", "upload", str(path), sitl=ground))
        assert str(path) in line and place in line, (case, line)
        if case.endswith("unsupported"):
            assert "rejected" in line and "UNSUPPORTED" in line, line  # the vehicle's answer
    back = tmp_path / "back.plan"
    ok(amgcs("mission", "download", "-o", str(back), sitl=ground))
    assert mf.load(back).items == old


# --------------------------------------------------------------------------- bad worlds


@pytest.fixture(scope="module")
def bad_worlds(tmp_path_factory) -> dict[str, tuple[Path, str]]:
    tmp = tmp_path_factory.mktemp("worlds")
    text = WORLD.read_text()
    lines = text.splitlines()
    n = next(i for i, s in enumerate(lines, 1) if s.startswith("altitude_m"))
    cases = {
        "toml_bad_line": (text.replace("altitude_m = 488.0", "altitude_m = = 488.0", 1), f"line {n}"),
        "open_ring": (text.replace("  [8.5469187, 47.3977420]\n]]", "  [8.5469187, 47.39]\n]]"),
                      "water[0].geometry.coordinates[0]"),
        "unknown_key": (text.replace("altitude_m = 488.0", "altitude_m = 488.0\nheight_m = 3.0", 1),
                        "ground.height_m"),
    }
    out = {}
    for name, (content, place) in cases.items():
        assert content != text, name
        path = tmp / f"{name}.toml"
        path.write_text(content)
        out[name] = (path, place)
    # a GeoJSON file whose ring has 3 positions
    shutil.copy(PONDS, tmp / "ponds.toml")
    geo = json.loads((PONDS.parent / "hills_ponds.geojson").read_text())
    ring = geo["features"][0]["geometry"]["coordinates"][0]
    geo["features"][0]["geometry"]["coordinates"][0] = [ring[0], ring[1], ring[0]]
    (tmp / "hills_ponds.geojson").write_text(json.dumps(geo))
    out["geojson_short_ring"] = (tmp / "ponds.toml",
                                 "hills_ponds.geojson: features[0].geometry.coordinates[0]")
    return out


def amsim_run(*args: str, udp_port: int | None = None,
              timeout_s: float = 60.0) -> subprocess.CompletedProcess[str]:
    """``amsim run`` that would send to ``udp_port`` and listen on a free TCP port."""
    udp_port = udp_port or free_port(socket.SOCK_DGRAM)
    cmd = [sys.executable, "-m", "amsim.cli", "run", "--tcp", f"127.0.0.1:{free_port()}",
           "--out", f"udpout:127.0.0.1:{udp_port}", "--speedup", "0", "--duration", "2",
           "--state", "off", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=timeout_s)


@pytest.mark.parametrize("case", ["toml_bad_line", "open_ring", "unknown_key", "geojson_short_ring"])
def test_bad_world_names_the_place_and_opens_no_port(bad_worlds, case):
    path, place = bad_worlds[case]
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.setblocking(False)
    try:
        result = amsim_run("--world", str(path), udp_port=listener.getsockname()[1])
        line = one_error(result)
        assert (path.name in line or ".geojson" in place) and place in line, line
        assert "amsim:" not in result.stdout  # no link described, nothing started
        with pytest.raises(BlockingIOError):
            listener.recv(65535)  # not one heartbeat was sent
    finally:
        listener.close()


def test_bad_world_for_the_amgcs_view_names_the_place(bad_worlds, tmp_path):
    path, place = bad_worlds["unknown_key"]
    rrd = tmp_path / "x.rrd"
    line = one_error(amgcs("replay", str(tmp_path / "none.tlog"), "--save", str(rrd), "--world", str(path)))
    assert path.name in line and place in line, line
    assert not rrd.exists()


# --------------------------------------------------------------------------- bad parameters


@pytest.fixture(scope="module")
def bad_params(tmp_path_factory) -> dict[str, tuple[Path, str]]:
    tmp = tmp_path_factory.mktemp("params")
    cases = {
        "bad_toml": ("[params]\nAIR_MASS = 1.5\nAIR_ARM = = 0.2\n", "line 3"),
        "unknown_name": ("[params]\nAIR_MASS = 1.5\nAIR_MAS = 1.0\n", "AIR_MAS"),
        "unknown_section_key": ("[air]\nmass_kg = 1.5\nmass_lb = 3.0\n", "[air] mass_lb"),
        "out_of_range": ("[air]\nmass_kg = 1.5\narm_m = 50.0\n", "AIR_ARM"),
        "not_a_number": ('[params]\nAIR_MASS = "heavy"\n', "AIR_MASS"),
    }
    out = {}
    for name, (content, place) in cases.items():
        path = tmp / f"{name}.toml"
        path.write_text(content)
        out[name] = (path, place)
    return out


@pytest.mark.parametrize("case", ["bad_toml", "unknown_name", "unknown_section_key", "out_of_range",
                                  "not_a_number"])
def test_bad_params_file_names_the_place_and_stays_as_it_was(bad_params, case):
    path, place = bad_params[case]
    before = path.read_bytes(), path.stat().st_mtime_ns
    line = one_error(amsim_run("--params", str(path)))
    assert path.name in line and place in line, line
    assert (path.read_bytes(), path.stat().st_mtime_ns) == before


def _params(sitl: SitlProcess) -> dict[str, float]:
    return json.loads(ok(amgcs("param", "list", "--json", sitl=sitl)))


def test_param_load_of_a_bad_file_changes_nothing(ground, tmp_path):
    before = _params(ground)
    assert before["AIR_MASS"] != 1.75
    cases = {
        "syntax.params": ("AIR_MASS 1.75\nAIR_ARM abc\n", ":2:"),
        "unknown.params": ("AIR_MASS 1.75\nAIR_MAS 1.0\n", ":2: AIR_MAS"),
        "range.params": ("AIR_MASS 1.75\nAIR_ARM 50\n", ":2: AIR_ARM"),
        "qgc.params": (f"1\t1\tAIR_MASS\t1.75\t9\n1\t1\tAIR_ARM\t{1e9}\t9\n", ":2: AIR_ARM"),
    }
    for name, (content, place) in cases.items():
        path = tmp_path / name
        path.write_text(content)
        line = one_error(amgcs("param", "load", str(path), sitl=ground))
        assert f"{path}{place}" in line, line
        assert path.read_text() == content
    assert _params(ground) == before
    good = tmp_path / "good.params"
    good.write_text("AIR_MASS 1.75\n")
    ok(amgcs("param", "load", str(good), sitl=ground))
    assert _params(ground) == {**before, "AIR_MASS": 1.75}
