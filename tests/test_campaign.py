"""``amsim campaign``: spec errors in one line, the same rows on 1 and 2 local workers and on a
real Dask cluster (``dask scheduler`` + two ``dask worker`` processes on loopback), resume after
a stop, the report and the Parquet file read back."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from amsim.campaign.spec import load_spec
from amsim.cli import main
from tests.helpers.sitl import free_port

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ROOT / "missions"

# the ground hop (take off, fly, land, drive) in the breezy lake: 2 seeds x 2 drive gains
TINY = f"""
[campaign]
name = "tiny"
mission = "{MISSIONS / 'ground_hop.plan'}"
world = "{MISSIONS / 'worlds' / 'breezy_lake.toml'}"
seeds = [3, 5]
time_limit_s = 30.0
perfect_sensors = true

[grid]
DRV_KP_T = [1.0, 2.5]
"""


def _spec(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _campaign(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "amsim.cli", "campaign", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def _rows(out: Path) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(out / "results.parquet").to_pylist()


@pytest.fixture(scope="module")
def local2(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The shipped smoke campaign (what CI runs) on two local workers: (spec, out)."""
    tmp = tmp_path_factory.mktemp("campaign")
    spec = MISSIONS / "campaigns" / "smoke.toml"
    out = tmp / "two"
    _campaign(str(spec), "--out", str(out), "--workers", "2")
    return spec, out


# ------------------------------------------------------------------ spec errors
@pytest.mark.parametrize(("body", "key"), [
    ("[campaign]\nseeds = 3\n", "campaign.mission: missing"),
    (TINY.replace("DRV_KP_T = [1.0, 2.5]", "DRV_KP_T = [1.0, 2500.0]"), "grid.DRV_KP_T: DRV_KP_T: 2500"),
    (TINY.replace("DRV_KP_T", "NO_SUCH"), "grid.NO_SUCH: unknown parameter"),
    (TINY.replace("seeds = [3, 5]", "seeds = [5, 3]"), "campaign.seeds:"),
    (TINY.replace("time_limit_s = 30.0", "time_limit_s = -1"), "campaign.time_limit_s:"),
    (TINY.replace("time_limit_s", "time_limt_s"), "campaign.time_limt_s: unknown key"),
    (TINY + "\n[random]\nsamples = 2\n[random.ranges]\n\"wind.speed_m_s\" = [4, 1]\n",
     "random.ranges.wind.speed_m_s: expected low < high"),
    (TINY + "\n[params]\n\"wind.speedy\" = 1.0\n", "params.wind.speedy: unknown world value"),
    (TINY + "\n[[failures]]\nat_s = 3\n", "failures.1.unit: missing"),
    ("[campaign\n", "invalid TOML"),
    (TINY + '\n[params]\n"wind.speed_m_s" = -1.0\n', "wind.speed_m_s"),
    (TINY.replace("seeds =", "home = [95.0, 8.5, 488.0]\nseeds ="), "campaign.home:"),
])
def test_bad_spec_is_one_line_naming_the_key(tmp_path: Path, body: str, key: str) -> None:
    spec = _spec(tmp_path, body)
    result = CliRunner().invoke(main, ["campaign", str(spec), "--out", str(tmp_path / "out")])
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Error: {spec}: "), result.output
    assert key in lines[0], lines[0]


def test_expansion_is_deterministic_and_ordered(tmp_path: Path) -> None:
    from amsim.campaign.spec import expand

    text = TINY + "\n[random]\nsamples = 3\nseed = 7\n[random.ranges]\nAIR_MASS = [3.5, 4.3]\n"
    spec = load_spec(_spec(tmp_path, text))
    runs = expand(spec)
    assert [r.run for r in runs] == list(range(2 * 3 * 2)) == list(range(spec.run_count))
    assert [r.seed for r in runs[:4]] == [3, 4, 3, 4]  # the seed innermost
    masses = [r.value_map()["AIR_MASS"] for r in runs]
    assert masses == [r.value_map()["AIR_MASS"] for r in expand(load_spec(_spec(tmp_path, text, "b.toml")))]
    assert len(set(masses)) == 3 and all(3.5 <= m <= 4.3 for m in masses)
    assert expand(spec, 5) == runs[:5]


# ------------------------------------------------------------------ local runs
def test_rows_report_and_parquet(local2: tuple[Path, Path]) -> None:
    _, out = local2
    rows = _rows(out)
    assert [r["run"] for r in rows] == [0, 1, 2, 3]
    assert [(r["seed"], r["DRV_KP_T"]) for r in rows] == [(0, 1.0), (1, 1.0), (0, 2.0), (1, 2.0)]
    for r in rows:
        assert r["outcome"] == "completed", r
        assert r["items_reached"] == r["items_total"] > 0
        assert r["distance_air_m"] > 5.0 and r["distance_ground_m"] > 5.0 and r["distance_water_m"] == 0.0
        by_env = r["energy_air_wh"] + r["energy_ground_wh"] + r["energy_water_wh"]
        assert r["energy_wh"] == pytest.approx(by_env)
        assert 0.0 < r["battery_left_pct"] < 100.0 and r["touchdowns"] >= 1
        assert 0.0 < r["max_track_error_m"] < 5.0
    assert rows[0] != rows[1]  # another seed, other gusts
    csv_lines = (out / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 5 and csv_lines[0].startswith("run,seed,world,perfect_sensors,DRV_KP_T,outcome")
    page = (out / "report.html").read_text()
    from amsim.campaign.report import FIGURES

    for figure in FIGURES:
        assert f'src="{figure}"' in page and (out / figure).stat().st_size > 1000
    assert "Success rate: 100.0 % (4 of 4), 95 % interval" in page
    replay = next((out / "replay").glob("*.params.toml"))
    assert "amsim run --speedup 10 --state off --seed" in page and f"replay/{replay.name}" in page
    from amsim.params import load_toml

    run = int(replay.name.split("-")[1].split(".")[0])
    assert load_toml(replay).drive.K_ptXY == rows[run]["DRV_KP_T"]


def test_one_worker_gives_the_same_rows(local2: tuple[Path, Path], tmp_path: Path) -> None:
    spec, out = local2
    _campaign(str(spec), "--out", str(tmp_path / "one"), "--workers", "1", "--no-report")
    assert _rows(tmp_path / "one") == _rows(out)
    assert (tmp_path / "one" / "results.csv").read_text() == (out / "results.csv").read_text()


def test_runs_then_resume_redoes_nothing(local2: tuple[Path, Path], tmp_path: Path) -> None:
    spec, out = local2
    part = tmp_path / "part"
    _campaign(str(spec), "--out", str(part), "--workers", "1", "--runs", "2", "--no-report")
    assert [r["run"] for r in _rows(part)] == [0, 1]
    before = {p.name: p.stat().st_mtime_ns for p in (part / "rows").glob("*.json")}
    done = _campaign(str(spec), "--out", str(part), "--workers", "1", "--no-report")
    assert "4 runs (2 done before)" in done.stderr
    after = {p.name: p.stat().st_mtime_ns for p in (part / "rows").glob("*.json")}
    assert {k: after[k] for k in before} == before and len(after) == 4
    assert _rows(part) == _rows(out)
    again = _campaign(str(spec), "--out", str(part), "--no-report")
    assert "4 runs (4 done before)" in again.stderr


def test_shipped_specs_load() -> None:
    counts = {p.stem: load_spec(p).run_count for p in (MISSIONS / "campaigns").glob("*.toml")}
    assert counts == {"smoke": 4, "headline": 200, "sail_gains": 45}


def test_another_spec_in_the_same_folder_is_refused(local2: tuple[Path, Path], tmp_path: Path) -> None:
    _, out = local2
    other = _spec(tmp_path, TINY)
    proc = _campaign(str(other), "--out", str(out), check=False)
    assert proc.returncode == 1 and "holds the rows of another spec" in proc.stderr


def test_interrupt_keeps_rows_and_a_rerun_finishes(tmp_path: Path) -> None:
    """SIGINT (Ctrl-C) once a row is saved: exit 130 with the rows kept; the same command
    then runs only the others."""
    spec = _spec(tmp_path, TINY.replace("ground_hop.plan", "fly_sail_drive.plan")
                 .replace("seeds = [3, 5]", "seeds = [0, 3]").replace("time_limit_s = 30.0",
                                                                      "time_limit_s = 60.0"))
    out = tmp_path / "out"
    # started with SIGINT ignored, as a script's background job's children are (CI ran so): the
    # campaign ran on to the end; it now takes SIGINT itself, as `amsim run` does
    proc = subprocess.Popen([sys.executable, "-m", "amsim.cli", "campaign", str(spec), "--out", str(out),
                             "--workers", "1", "--no-report"], cwd=ROOT, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.monotonic() + 300.0
    while not list((out / "rows").glob("*.json")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=120)[1]
    kept = {p.name: p.read_text() for p in (out / "rows").glob("*.json")}
    assert proc.returncode == 130, err
    assert 1 <= len(kept) < 6 and "rows kept; the same command resumes" in err
    assert len(_rows(out)) == len(kept)  # the results hold what was finished
    _campaign(str(spec), "--out", str(out), "--workers", "1", "--no-report")
    rows = _rows(out)
    assert [r["run"] for r in rows] == list(range(6))
    assert all((out / "rows" / name).read_text() == text for name, text in kept.items())
    assert all(r["outcome"] == "timed_out" and r["sim_time_s"] == pytest.approx(60.0, abs=0.05)
               for r in rows)


# ------------------------------------------------------------------ a Dask cluster
def test_dask_cluster_gives_the_local_rows(local2: tuple[Path, Path], tmp_path: Path) -> None:
    """A real ``dask scheduler`` and two ``dask worker`` processes on loopback."""
    spec, out = local2
    dask = str(Path(sys.executable).parent / "dask")
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], cwd=tmp_path, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for i in range(2):
            procs.append(subprocess.Popen(
                [dask, "worker", address, "--host", "127.0.0.1", "--nworkers", "1", "--nthreads", "1",
                 "--no-dashboard", "--local-directory", str(tmp_path / f"w{i}"), "--name", f"w{i}"],
                cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        done = _campaign(str(spec), "--out", str(tmp_path / "dask"), "--scheduler", address, "--no-report")
        assert f"scheduler {address}" in done.stderr
        assert _rows(tmp_path / "dask") == _rows(out)
        stamp = json.loads((tmp_path / "dask" / "campaign.json").read_text())
        assert stamp["fingerprint"] == json.loads((out / "campaign.json").read_text())["fingerprint"]
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
