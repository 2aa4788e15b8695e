"""The Table 5 Rerun recording, read back with Rerun's own chunk reader."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import Chunk, RrdReader

from amsim import paper, recording
from amsim import viz_blueprint as vb
from amsim.params import Params
from amsim.physics.frames import R_BE
from tests.helpers.rrd_read import chunks_by_entity, static_rows, temporal_rows

TIMELINE_NS = 1e9


@pytest.fixture(scope="module")
def runs() -> list[paper.PaperRun]:
    return paper.run_all(Params())


@pytest.fixture(scope="module")
def rrd(runs, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("rrd") / "sub" / "paper.rrd"
    assert recording.write_paper_recording(runs, path, Params()) == path
    return path


_chunks, _static = chunks_by_entity, static_rows


def _temporal(chunks: list[Chunk], component: str) -> tuple[np.ndarray, list]:
    """``(sim_time in ns, values)`` of a one-instance temporal component, time-sorted."""
    t, rows = temporal_rows(chunks, component)
    assert all(len(r) == 1 for r in rows), component
    return t, [r[0] for r in rows]


def _ns(t_s: float) -> int:
    return round(t_s * TIMELINE_NS)


def test_cli_paper_writes_recording(tmp_path):
    out = tmp_path / "x.rrd"
    script = Path(sys.executable).with_name("amsim")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "amsim.cli"]
    res = subprocess.run([*cmd, "paper", "--rrd", str(out)], capture_output=True, text=True,
                         timeout=600, check=False)
    assert res.returncode == 0, res.stderr
    assert f"wrote {out}" in res.stdout
    assert out.is_file() and not out.with_name("x.rrd.part").exists()
    reader = RrdReader(out)
    assert [s.application_id for s in reader.recordings()] == [recording.APPLICATION_ID]
    assert len(reader.blueprints()) == 1
    entities = _chunks(out)
    for name in paper.RUN_NAMES:
        v = vb.vehicle_entities(name)
        for path in (v.body, f"{v.body}/frame", f"{v.body}/rotors", f"{v.body}/wheels",
                     f"{v.body}/pumps", v.trail, v.path, v.target, v.log,
                     v.series("position", "z"), v.series("pumps", "H")):
            assert path in entities, path
    assert entities["world"][0].is_static


@pytest.mark.parametrize("name", paper.RUN_NAMES)
def test_series_rows_and_time_range(runs, rrd, name):
    run = next(r for r in runs if r.name == name)
    entities = _chunks(rrd)
    v = vb.vehicle_entities(f"world/{name}")
    n = len(run.t_s)
    t_end = _ns(run.t_s[-1])
    assert run.t_s[0] == 0.0 and t_end > 0
    for group in vb.SERIES:
        for s in group.series:
            t, values = _temporal(entities[v.series(group.name, s.leaf)], "Scalars:scalars")
            assert len(t) == n, (group.name, s.leaf)
            assert (t[0], t[-1]) == (0, t_end)
            np.testing.assert_allclose(values, run.columns[s.column])
            # legend, logged once as static
            assert _static(entities[v.series(group.name, s.leaf)], "SeriesLines:names") == [
                [s.label]]


@pytest.mark.parametrize("name", paper.RUN_NAMES)
def test_pose_trail_target_log(runs, rrd, name):
    run = next(r for r in runs if r.name == name)
    entities = _chunks(rrd)
    v = vb.vehicle_entities(f"world/{name}")
    n, t_end = len(run.t_s), _ns(run.t_s[-1])
    pos = np.column_stack([run.columns[c] for c in ("x_m", "y_m", "z_m")])

    t, trans = _temporal(entities[v.body], "Transform3D:translation")
    assert len(t) == n and (t[0], t[-1]) == (0, t_end)
    np.testing.assert_allclose(np.array(trans), pos, rtol=1e-6, atol=1e-6)  # stored as float32
    tq, quat = _temporal(entities[v.body], "Transform3D:quaternion")
    assert len(tq) == n
    np.testing.assert_allclose(np.linalg.norm(np.array(quat), axis=1), 1.0, atol=1e-6)

    idx = recording.decimation_indices(run.t_s, recording.TRAIL_RATE_HZ)
    assert 1 < len(idx) < n
    t, strips = _temporal(entities[v.trail], "LineStrips3D:strips")
    assert len(t) == len(idx) and (t[0], t[-1]) == (0, t_end)
    assert [len(s) for s in strips] == list(range(1, len(idx) + 1))
    np.testing.assert_allclose(np.array(strips[-1]), pos[idx], rtol=1e-6, atol=1e-6)

    assert _static(entities[v.target], "Points3D:positions") == [[list(run.target_m)]]
    assert len(_static(entities[v.path], "LineStrips3D:strips")[0][0]) == n

    t, texts = _temporal(entities[v.log], "TextLog:text")
    expected = recording.table5_log(run)
    assert texts == [text for text, _ in expected]
    assert _temporal(entities[v.log], "TextLog:level")[1] == [level for _, level in expected]
    assert ("WARN" in [level for _, level in expected]) == any(
        (name, axis, m) in paper.DEVIATIONS for axis in ("X", "Y", "Z")
        for m in ("final", "rise_time_s", "delay_time_s", "steady_state_time_s",
                  "overshoot_pct"))
    assert np.all(t == 0)
    axes = {row.axis for row in run.rows}
    assert axes and all(any(f"Table 5 {name} {a} " in x for x in texts) for a in axes)


def test_static_geometry_logged_once(rrd):
    entities = _chunks(rrd)
    for name in paper.RUN_NAMES:
        body = vb.vehicle_entities(name).body
        for part in ("frame", "arms", "rotors", "wheels", "pumps"):
            chunks = entities[f"{body}/{part}"]
            assert all(c.is_static for c in chunks), part
            assert sum(c.num_rows for c in chunks) == 1, part
        labels = _static(entities[f"{body}/rotors"], "LineStrips3D:labels")
        assert labels == [["A", "B", "C", "D"]]
    vd = rr.components.ViewCoordinates.ViewDir
    # NED: x forward (North), y right (East), z down
    assert _static(entities["world"], "ViewCoordinates:xyz") == [
        [[vd.Forward.value, vd.Right.value, vd.Down.value]]]


def test_blueprint_in_recording_names_every_panel(rrd):
    reader = RrdReader(rrd)
    origins = set()
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:space_origin" in batch.schema.names:
            origins |= {o[0] for o in batch.column("ViewBlueprint:space_origin").to_pylist()}
    expected = {"world", "log"} | {f"plots/{n}/{g.name}" for n in paper.RUN_NAMES
                                    for g in vb.SERIES}
    assert origins == expected


def test_blueprint_several_vehicles(tmp_path):
    bp = vb.build_blueprint(["world/vehicles/1", "world/vehicles/2"])
    path = tmp_path / "bp.rbl"
    bp.save("amsim_test", path)
    reader = RrdReader(path)
    origins = set()
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:space_origin" in batch.schema.names:
            origins |= {o[0] for o in batch.column("ViewBlueprint:space_origin").to_pylist()}
    assert "plots/vehicles/2/rotors" in origins and "plots/vehicles/1/pumps" in origins
    assert len(origins) == 2 + 2 * len(vb.SERIES)
    with pytest.raises(ValueError):
        vb.build_blueprint([])
    with pytest.raises(ValueError):
        vb.build_blueprint(["world/fly", "fly"])


def test_vehicle_entities():
    v = vb.vehicle_entities("world/vehicles/1")
    assert (v.world, v.plots, v.log, v.body) == (
        "world/vehicles/1", "plots/vehicles/1", "log/vehicles/1", "world/vehicles/1/body")
    assert vb.vehicle_entities("fly") == vb.vehicle_entities("/world/fly/")
    for bad in ("", "world", "/world/"):
        with pytest.raises(ValueError):
            vb.vehicle_entities(bad)


def test_every_column_has_a_series():
    columns = [s.column for g in vb.SERIES for s in g.series]
    assert sorted(columns) == sorted(paper.COLUMNS[1:])


def _matrix_xyzw(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def test_quaternion_is_R_BE():
    rng = np.random.default_rng(7)
    angles = rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi], size=(50, 3))
    quats = recording.quaternion_xyzw_from_euler(angles[:, 0], angles[:, 1], angles[:, 2])
    assert quats.shape == (50, 4)
    for (phi, theta, psi), q in zip(angles, quats, strict=True):
        np.testing.assert_allclose(_matrix_xyzw(q), R_BE(phi, theta, psi), atol=1e-12)


def test_rotor_layout_is_eq13():
    params = Params()
    arm = params.air.arm_m
    hubs = vb.rotor_positions(params)
    # moment of a unit thrust (along -z) at each hub: r x (0, 0, -1) = (-y, x, 0)
    moments = np.cross(hubs, [0.0, 0.0, -1.0])
    np.testing.assert_allclose(moments[:, 0], arm * np.array([1, -1, -1, 1]))  # M_actx row
    np.testing.assert_allclose(moments[:, 1], arm * np.array([1, 1, -1, -1]))  # M_acty row
    wheels, pumps = vb.wheel_positions(params), vb.pump_positions(params)
    assert wheels[0, 1] == -params.ground.track_m / 2 < 0 < wheels[1, 1]  # E left, F right
    assert pumps[0, 1] == -params.water.pump_offset_m < 0 < pumps[1, 1]  # G port, H stbd


def test_decimation_indices():
    t = np.arange(4801) / 400.0
    idx = recording.decimation_indices(t, 10.0)
    assert idx[0] == 0 and idx[-1] == 4800 and np.all(np.diff(idx) == 40)
    t = np.arange(4803) / 400.0
    idx = recording.decimation_indices(t, 10.0)
    assert idx[-1] == 4802 and idx[-2] == 4800
    assert list(recording.decimation_indices(t[:3], 1e6)) == [0, 1, 2]


def test_failed_write_leaves_old_file(runs, tmp_path):
    path = tmp_path / "old.rrd"
    path.write_bytes(b"old")
    broken = paper.PaperRun("fly", {k: v for k, v in runs[0].columns.items() if k != "H_pump_N"},
                            runs[0].rows, runs[0].target_m)
    with pytest.raises(KeyError):
        recording.write_paper_recording([broken], path, Params())
    assert path.read_bytes() == b"old"
    assert list(tmp_path.iterdir()) == [path]
    with pytest.raises(ValueError):
        recording.write_paper_recording([runs[0], runs[0]], path, Params())
