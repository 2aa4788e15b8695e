"""The paper's Table 5 runs as one Rerun recording (``amsim paper --rrd FILE``).

Each run gets its own vehicle entity trees (see :mod:`amsim.viz_blueprint`):
``world/<run>`` (pose, body, trail, path, target), ``plots/<run>/<group>/<signal>`` (every
column of :data:`amsim.paper.COLUMNS` but time) and ``log/<run>`` (the Table 5 rows, ours
beside the paper's). Time is the ``sim_time`` timeline in seconds from the start of each
run. Bulk series go in with ``send_columns``: the scalars and the pose at the full physics
rate, the growing trail at :data:`TRAIL_RATE_HZ`. The blueprint of
:func:`amsim.viz_blueprint.build_blueprint` is sent in the file.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr

from amsim import paper
from amsim import viz_blueprint as vb
from amsim.params import Params

APPLICATION_ID = "amsim_paper"
#: Rate of the growing trail (each row holds the whole path so far, so it is kept low).
TRAIL_RATE_HZ = 10.0

#: (metric, label, index of the paper's value in the Table 5 row or None if it has none)
_METRICS: tuple[tuple[str, str, int | None], ...] = (
    ("final", "final", 2), ("rise_time_s", "rise s", 3), ("delay_time_s", "delay s", 4),
    ("steady_state_time_s", "steady s", 5), ("settling_time_s", "settle s (2%)", None),
    ("overshoot_pct", "OS %", 6),
)


def quaternion_xyzw_from_euler(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray
                               ) -> np.ndarray:
    """Unit quaternions ``(x, y, z, w)`` of ZYX Euler angles, body to NED.

    The rotation is ``R = Rz(psi) Ry(theta) Rx(phi)``, the ``R_B^E`` of eq. 1
    (:func:`amsim.physics.frames.R_BE`), in Rerun's ``xyzw`` order.

    Parameters
    ----------
    phi, theta, psi
        Roll, pitch, yaw (rad), arrays of one shape ``S``.

    Returns
    -------
    numpy.ndarray
        Shape ``S + (4,)``.
    """
    cf, sf = np.cos(np.asarray(phi) / 2.0), np.sin(np.asarray(phi) / 2.0)
    ct, st = np.cos(np.asarray(theta) / 2.0), np.sin(np.asarray(theta) / 2.0)
    cp, sp = np.cos(np.asarray(psi) / 2.0), np.sin(np.asarray(psi) / 2.0)
    return np.stack([
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
        cf * ct * cp + sf * st * sp,
    ], axis=-1)


def decimation_indices(t_s: np.ndarray, rate_hz: float) -> np.ndarray:
    """Indices of the samples of ``t_s`` kept at about ``rate_hz``, always the last one.

    Parameters
    ----------
    t_s
        Sample times (s), evenly spaced and increasing.
    rate_hz
        The rate wanted; at or above the sample rate every sample is kept.

    Returns
    -------
    numpy.ndarray
        Increasing ``int`` indices, starting at 0 and ending at ``len(t_s) - 1``.
    """
    n = len(t_s)
    if n < 2:
        return np.arange(n)
    dt = float(t_s[-1] - t_s[0]) / (n - 1)
    stride = max(1, round(1.0 / (rate_hz * dt))) if dt > 0 else 1
    idx = np.arange(0, n, stride)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def _fmt(v: float) -> str:
    return "-" if math.isnan(v) else f"{v:.2f}"


def table5_log(run: paper.PaperRun) -> list[tuple[str, str]]:
    """The Table 5 rows of ``run``, ours beside the paper's, as ``(text, level)`` lines.

    One line per row; a row with a metric in the run's deviations
    (:attr:`amsim.paper.PaperRun.deviations`) is a ``WARN`` and is followed by one
    ``DEBUG`` line per reason. The heading row (drive, sail) gives the initial and final
    heading.
    """
    lines: list[tuple[str, str]] = []
    for row in run.rows:
        o, p = row.ours, row.paper
        cells = [f"initial {_fmt(o.initial)} / {_fmt(p[0])}"]
        cells += [f"{label} {_fmt(getattr(o, attr))} / {_fmt(math.nan if i is None else p[i])}"
                  for attr, label, i in _METRICS]
        reasons = [(attr, run.deviations[(row.run, row.axis, attr)])
                   for attr, _, _ in _METRICS if (row.run, row.axis, attr) in run.deviations]
        level = "WARN" if reasons else "INFO"
        lines.append((f"Table 5 {row.run} {row.axis} (ours / paper): " + ", ".join(cells),
                      level))
        lines += [(f"  {row.run} {row.axis} {attr}: {why}", "DEBUG") for attr, why in reasons]
    if run.name in paper.PAPER_HEADING_ROWS:
        psi = run.columns["psi_rad"]
        lines.append((f"Table 5 {run.name} psi (ours / paper): initial {_fmt(psi[0])} / "
                      f"{_fmt(paper.PAPER_HEADING_ROWS[run.name])}, final {_fmt(psi[-1])} "
                      "(the paper lists the initial heading only)", "INFO"))
    return lines


def _position(run: paper.PaperRun) -> np.ndarray:
    return np.column_stack([run.columns["x_m"], run.columns["y_m"], run.columns["z_m"]])


def log_paper_run(rec: rr.RecordingStream, run: paper.PaperRun, params: Params,
                  prefix: str | None = None, color: vb.RGB = vb.VEHICLE_COLORS[0]) -> None:
    """Log one Table 5 run into ``rec`` under the vehicle ``prefix``.

    Static, once: the body geometry, the series styles, the target and the whole path.
    Over ``sim_time`` (``send_columns``): every scalar series and the pose
    (``Transform3D``: translation, ZYX rotation) at every sample, the trail at
    :data:`TRAIL_RATE_HZ`, and the Table 5 lines (:func:`table5_log`) at ``t = 0`` so they
    show from the start.

    Parameters
    ----------
    rec
        The stream to log to (``world`` and the blueprint are the caller's).
    run
        The run, with its rows measured (:func:`amsim.paper.with_rows`).
    params
        The parameters it ran with (for the body dimensions).
    prefix
        The vehicle prefix; default ``world/<run.name>``.
    color
        The vehicle's colour.
    """
    prefix = prefix or f"{vb.WORLD}/{run.name}"
    v = vb.vehicle_entities(prefix)
    t = np.asarray(run.t_s, dtype=float)
    time = [rr.TimeColumn(vb.TIMELINE, duration=t)]

    vb.log_vehicle_geometry(rec, prefix, params, color=color)
    vb.log_series_styles(rec, prefix)
    vb.log_target(rec, prefix, run.target_m)

    for group in vb.SERIES:
        for s in group.series:
            rec.send_columns(v.series(group.name, s.leaf), indexes=time,
                             columns=rr.Scalars.columns(scalars=run.columns[s.column]))

    pos = _position(run)
    quat = quaternion_xyzw_from_euler(run.columns["phi_rad"], run.columns["theta_rad"],
                                      run.columns["psi_rad"])
    rec.send_columns(v.body, indexes=time,
                     columns=rr.Transform3D.columns(translation=pos, quaternion=quat))

    rec.log(v.path, rr.LineStrips3D([pos], colors=[(*color, 90)], radii=0.004), static=True)
    idx = decimation_indices(t, TRAIL_RATE_HZ)
    kept = pos[idx]
    rec.send_columns(v.trail, indexes=[rr.TimeColumn(vb.TIMELINE, duration=t[idx])],
                     columns=rr.LineStrips3D.columns(
                         strips=[kept[:k + 1] for k in range(len(idx))]))
    rec.log(v.trail, rr.LineStrips3D.from_fields(colors=[color], radii=0.012), static=True)

    lines = table5_log(run)
    if lines:
        texts, levels = zip(*lines, strict=True)
        rec.send_columns(v.log, indexes=[rr.TimeColumn(vb.TIMELINE, duration=np.zeros(len(lines)))],
                         columns=rr.TextLog.columns(text=list(texts), level=list(levels)))


def write_paper_recording(runs: Sequence[paper.PaperRun], path: str | os.PathLike[str],
                          params: Params) -> Path:
    """Write the Table 5 runs to one ``.rrd`` file, with its blueprint.

    The file is written to ``<path>.part`` and renamed over ``path`` once complete, so a
    reader never sees half a recording; on error the partial file is removed.

    Parameters
    ----------
    runs
        The runs (:func:`amsim.paper.run_all`); each becomes vehicle ``world/<run.name>``.
    path
        The ``.rrd`` file to write; its directory is created if missing.
    params
        The parameters the runs used (body dimensions of the drawn vehicle).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        If two runs share a name.
    """
    names = [r.name for r in runs]
    if len(set(names)) != len(names):
        raise ValueError(f"runs share a name: {names}")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    part = out.with_name(out.name + ".part")
    rec = rr.RecordingStream(APPLICATION_ID)
    try:
        rec.save(part)
        rec.send_recording_name("amsim: paper Table 5 runs (" + ", ".join(names) + ")")
        prefixes = [f"{vb.WORLD}/{n}" for n in names]
        if prefixes:
            rec.send_blueprint(vb.build_blueprint(prefixes))
        vb.log_world(rec)
        for i, run in enumerate(runs):
            log_paper_run(rec, run, params, prefixes[i], color=vb.vehicle_color(i))
        rec.flush()
        rec.disconnect()
        part.replace(out)
    except BaseException:
        rec.disconnect()
        with contextlib.suppress(FileNotFoundError):
            part.unlink()
        raise
    return out
