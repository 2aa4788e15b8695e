"""The paper's three point-to-point tests of Table 5, run on our models.

- fly: from rest (hovering) at the origin to (2, 2, -2) m, heading 0;
- drive: from (0, 0) heading pi to (8, 8) m;
- sail: from the origin, heading 0, to (5, 5) m.

Each run steps the environment's controller and model at the vehicle's physics rate
(:data:`PHYSICS_RATE_HZ`) with the paper's gains and limits, and keeps the full time
series; :func:`compare` puts our Table 5 figures beside the paper's. Where the paper's own
parameters cannot give one of its numbers, :data:`DEVIATIONS` says why, with the
arithmetic (also in ``docs/paper-notes.md``).

The sail test also runs under the hydrodynamic Coriolis models (``WTR_CA_MODEL``,
:class:`amsim.physics.water.CaModel`) the parameters do not select
(:func:`run_sail_ca_models`): Fossen's (the default), eq. 31 as printed, and none. Only
the last gives Table 5's sail rows; :data:`SAIL_DEVIATIONS` says why for the others.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from amsim import closed_loop
from amsim.control import drive as drive_ctl
from amsim.control import fly as fly_ctl
from amsim.control import sail as sail_ctl
from amsim.metrics import StepMetrics, step_metrics
from amsim.params import Params, kernel
from amsim.physics import air
from amsim.physics.water import CaModel

PHYSICS_RATE_HZ = 400.0
RUN_NAMES = ("fly", "drive", "sail")

#: Table 5 as printed: (run, axis) -> (initial, desired, final, rise, delay, steady-state, OS %)
PAPER_TABLE5: dict[tuple[str, str], tuple[float, float, float, float, float, float, float]] = {
    ("fly", "Z"): (0.0, -2.0, -2.0, 1.5, 0.7, 1.0, 1.9),
    ("fly", "X"): (0.0, 2.0, 2.0, 2.8, 2.0, 3.9, 4.0),
    ("fly", "Y"): (0.0, 2.0, 2.0, 2.8, 2.0, 3.9, 4.0),
    ("drive", "X"): (0.0, 8.0, 8.04, 4.4, 3.55, 6.1, 0.5),
    ("drive", "Y"): (0.0, 8.0, 8.0, 4.9, 3.25, 6.1, 0.0),
    ("sail", "X"): (0.0, 5.0, 5.0, 17.6, 11.55, 23.8, 0.0),
    ("sail", "Y"): (0.0, 5.0, 5.0, 15.9, 13.8, 28.4, 0.0),
}
#: Table 5's heading rows list only the initial heading (no step is commanded).
PAPER_HEADING_ROWS = {"drive": math.pi, "sail": 0.0}


def _thrust_limited_climb(p: Params, paper_delay_s: float = 0.7, half_step_m: float = 1.0) -> str:
    """Why the Z delay is longer than the paper's, with the numbers of the parameters."""
    f_max, m, g = p.limits.thrust_max_N, p.air.mass_kg, p.air.g_m_s2
    acc = (f_max - m * g) / m
    need = 2.0 * half_step_m / paper_delay_s ** 2
    return (f"thrust-limited climb: Table 4 caps F_T at {f_max:g} N, so the climb acceleration "
            f"is at most ({f_max:g} - {m:g}*{g:g})/{m:g} = {acc:.2f} m/s^2; even at full thrust "
            f"from t = 0 the robot needs sqrt(2*{half_step_m:.1f}/{acc:.2f}) = "
            f"{math.sqrt(2.0 * half_step_m / acc):.2f} s to climb the first {half_step_m:g} m "
            f"(50 %), more than the paper's {paper_delay_s:g} s + 30 %; {paper_delay_s:g} s would "
            f"need {need:.2f} m/s^2, i.e. F_T >= {m * (g + need):.1f} N")


Deviations = dict[tuple[str, str, str], str]

#: Rows where our figure differs from the paper's for a reason we can show:
#: (run, axis, metric) -> reason; the fly and drive runs'. Everything else is held to the
#: paper's value.
_FLY_DRIVE_DEVIATIONS: Deviations = {
    ("fly", "Z", "delay_time_s"): _thrust_limited_climb(Params()),
    ("fly", "Z", "steady_state_time_s"): (
        "the paper's Z is steady (1.0 s) before it has risen (0.7 + 1.5 s): not "
        "self-consistent; ours is steady after it rises"),
}

#: The sail run's deviations under each hydrodynamic Coriolis model (``WTR_CA_MODEL``).
SAIL_DEVIATIONS: dict[CaModel, Deviations] = {
    CaModel.FOSSEN: {
        ("sail", "X", "overshoot_pct"): (
            "the hull's Munk moment (Y_vdot - X_udot) u v of Fossen's C_A with Table 2's "
            "coefficients leaves the P/PD heading loop underdamped at the pumps' 0.35 m/s: "
            "the (v, r, psi) linearisation has eigenvalues -2.26 and -0.089 +/- 0.373j "
            "(damping ratio 0.23), so the path weaves and the boat, which cannot brake "
            "(pumps push forward only), circles the goal instead of stopping on it; "
            "without C_A (WTR_CA_MODEL 2) the rows are the paper's"),
        ("sail", "Y", "overshoot_pct"): "as sail X: underdamped heading, the boat circles the goal",
        ("sail", "X", "final"): "as sail X overshoot: the boat circles within ~0.5 m of the goal",
        ("sail", "Y", "final"): "as sail X overshoot: the boat circles within ~0.5 m of the goal",
        ("sail", "X", "steady_state_time_s"): (
            "as sail X overshoot: circling, it is inside the 5 % band only near the end of "
            "the run, by chance"),
        ("sail", "Y", "steady_state_time_s"): "as sail X steady-state time",
    },
    CaModel.AS_PRINTED: {
        ("sail", "X", "overshoot_pct"): (
            "eq. 31 as printed has no Munk moment (Table 2 gives no Y_v|v|, Y_r|r|), but its "
            "C_A keeps the yaw moment -X_udot u v = +2.45 u v; with the sway a turn makes "
            "(v = -6.35 u r / 4.3) that is extra yaw damping, 3.6 u^2 = 0.44 N m s at "
            "0.35 m/s: the (v, r, psi) linearisation has eigenvalues -1.13 +/- 0.84j and "
            "-0.166 (time constant 6.0 s), so the heading lags the bearing, the boat comes "
            "to the goal with it abeam and circles it"),
        ("sail", "Y", "overshoot_pct"): "as sail X: the heading lags, the boat circles the goal",
        ("sail", "X", "final"): "as sail X overshoot: the boat circles the goal",
        ("sail", "Y", "final"): "as sail X overshoot: the boat circles the goal",
        ("sail", "X", "steady_state_time_s"): "as sail X overshoot: it never stays in the band",
        ("sail", "Y", "steady_state_time_s"): "as sail X overshoot: it never stays in the band",
    },
    CaModel.NONE: {},
}

#: What :func:`compare` calls each C_A model (the sail run's ``label``).
CA_MODEL_LABELS: dict[CaModel, str] = {
    CaModel.FOSSEN: "Fossen C_A (WTR_CA_MODEL 0)",
    CaModel.AS_PRINTED: "C_A as printed in eq. 31 (WTR_CA_MODEL 1)",
    CaModel.NONE: "no C_A (WTR_CA_MODEL 2)",
}

#: The deviations of the runs with the default parameters (Fossen C_A).
DEVIATIONS: Deviations = {**_FLY_DRIVE_DEVIATIONS, **SAIL_DEVIATIONS[CaModel.FOSSEN]}


#: CSV / recording columns, in order, with units in the names.
COLUMNS: tuple[str, ...] = (
    "t_s", "x_m", "y_m", "z_m", "phi_rad", "theta_rad", "psi_rad",
    "u_m_s", "v_m_s", "w_m_s", "p_rad_s", "q_rad_s", "r_rad_s",
    "A_rotor_rad_s", "B_rotor_rad_s", "C_rotor_rad_s", "D_rotor_rad_s",
    "E_wheel_rad_s", "F_wheel_rad_s", "G_pump_N", "H_pump_N",
)


@dataclass(frozen=True)
class RowResult:
    """One row of Table 5: our metrics and the paper's."""

    run: str
    axis: str
    ours: StepMetrics
    paper: tuple[float, float, float, float, float, float, float]


@dataclass(frozen=True)
class PaperRun:
    """One Table 5 run: the full time series and its rows; ``label`` names the model
    variant where there are several (the sail run's C_A), ``deviations`` are the rows that
    differ from the paper's, with the reason (a subset of :data:`DEVIATIONS` /
    :data:`SAIL_DEVIATIONS`)."""

    name: str
    columns: dict[str, np.ndarray]
    rows: tuple[RowResult, ...] = field(default=())
    target_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    label: str = ""
    deviations: Deviations = field(default_factory=dict)

    @property
    def t_s(self) -> np.ndarray:
        return self.columns["t_s"]


def _empty_columns(n: int) -> dict[str, np.ndarray]:
    return {c: np.zeros(n) for c in COLUMNS}


def run_fly(params: Params, duration_s: float = 12.0) -> PaperRun:
    """Table 5 flying run: hovering at the origin, step to (2, 2, -2) m."""
    ap = kernel(params.air)
    dt = 1.0 / PHYSICS_RATE_HZ
    n = round(duration_s * PHYSICS_RATE_HZ) + 1
    x0 = np.zeros(air.N_STATE)
    x0[12:16] = air.hover_rotor_speed(ap)  # "from rest": hovering, rotors at hover speed
    target = fly_ctl.make_target(2.0, 2.0, -2.0, 0.0)
    _, _, h, _ = closed_loop.run_fly(x0, target, np.zeros(fly_ctl.N_CTRL), np.zeros(3),
                                  kernel(params.fly), kernel(params.limits), ap, dt, n, True)
    cols = _empty_columns(n)
    cols["t_s"] = np.arange(n) * dt
    for i, name in enumerate(COLUMNS[1:13]):
        cols[name] = h[:, i].copy()
    for i, name in enumerate(COLUMNS[13:17]):
        cols[name] = h[:, 16 + i].copy()
    return PaperRun("fly", cols, target_m=(2.0, 2.0, -2.0),
                    deviations=_own(_FLY_DRIVE_DEVIATIONS, "fly", params))


def run_drive(params: Params, duration_s: float = 12.0) -> PaperRun:
    """Table 5 mobile run: from (0, 0) heading pi to (8, 8) m."""
    gp = kernel(params.ground)
    dt = 1.0 / PHYSICS_RATE_HZ
    n = round(duration_s * PHYSICS_RATE_HZ) + 1
    x0 = np.array([0.0, 0.0, math.pi])
    _, _, h = closed_loop.run_drive(x0, drive_ctl.make_target(8.0, 8.0),
                                    np.zeros(drive_ctl.N_CTRL), kernel(params.drive),
                                    kernel(params.limits), gp, dt, n, True)
    cols = _empty_columns(n)
    cols["t_s"] = np.arange(n) * dt
    cols["x_m"], cols["y_m"], cols["psi_rad"] = h[:, 0].copy(), h[:, 1].copy(), h[:, 2].copy()
    wl, wr = h[:, 3].copy(), h[:, 4].copy()
    R, L = params.ground.wheel_radius_m, params.ground.track_m
    cols["u_m_s"] = R * (wl + wr) / 2.0  # eq. 16
    cols["r_rad_s"] = R / L * (wl - wr)  # eq. 17
    cols["E_wheel_rad_s"], cols["F_wheel_rad_s"] = wl, wr
    return PaperRun("drive", cols, target_m=(8.0, 8.0, 0.0),
                    deviations=_own(_FLY_DRIVE_DEVIATIONS, "drive", params))


def run_sail(params: Params, duration_s: float = 40.0) -> PaperRun:
    """Table 5 sailing run: from the origin, heading 0, to (5, 5) m."""
    wp = kernel(params.water)
    dt = 1.0 / PHYSICS_RATE_HZ
    n = round(duration_s * PHYSICS_RATE_HZ) + 1
    _, _, h = closed_loop.run_sail(np.zeros(6), sail_ctl.make_target(5.0, 5.0),
                                   np.zeros(sail_ctl.N_CTRL), np.zeros(5),
                                   kernel(params.sail), kernel(params.limits), wp,
                                   params.air.mass_kg, params.air.Izz_kg_m2, dt, n, True)
    cols = _empty_columns(n)
    cols["t_s"] = np.arange(n) * dt
    cols["x_m"], cols["y_m"], cols["psi_rad"] = h[:, 0].copy(), h[:, 1].copy(), h[:, 2].copy()
    cols["u_m_s"], cols["v_m_s"], cols["r_rad_s"] = h[:, 3].copy(), h[:, 4].copy(), h[:, 5].copy()
    cols["G_pump_N"], cols["H_pump_N"] = h[:, 6].copy(), h[:, 7].copy()
    model = CaModel(round(params.water.ca_model))
    return PaperRun("sail", cols, target_m=(5.0, 5.0, 0.0), label=CA_MODEL_LABELS[model],
                    deviations=_own(SAIL_DEVIATIONS[model], "sail", params))


def run_sail_ca_models(params: Params) -> list[PaperRun]:
    """The sail run, measured, under each C_A model ``params`` does not select."""
    own = CaModel(round(params.water.ca_model))
    return [with_rows(run_sail(dataclasses.replace(
                params, water=dataclasses.replace(params.water, ca_model=float(m)))))
            for m in CaModel if m != own]


def _own(deviations: Deviations, name: str, params: Params) -> Deviations:
    """The deviations of run ``name``: the reasons hold for the paper's parameters (any
    C_A model), so other parameters get none."""
    paper_params = params == dataclasses.replace(
        Params(), water=dataclasses.replace(Params().water, ca_model=params.water.ca_model))
    return {k: v for k, v in deviations.items() if k[0] == name} if paper_params else {}


_AXIS_COLUMN = {"X": "x_m", "Y": "y_m", "Z": "z_m"}
_RUNNERS = {"fly": run_fly, "drive": run_drive, "sail": run_sail}


def with_rows(run: PaperRun) -> PaperRun:
    """``run`` with its Table 5 rows measured."""
    rows = []
    for (name, axis), paper in PAPER_TABLE5.items():
        if name != run.name:
            continue
        ours = step_metrics(run.t_s, run.columns[_AXIS_COLUMN[axis]], paper[1])
        rows.append(RowResult(name, axis, ours, paper))
    return dataclasses.replace(run, rows=tuple(rows))


def run_all(params: Params | None = None, names: Iterable[str] = RUN_NAMES) -> list[PaperRun]:
    """The Table 5 runs named (default: all three), measured."""
    params = params or Params()
    return [with_rows(_RUNNERS[n](params)) for n in names]


def _fmt(v: float) -> str:
    return "   -  " if math.isnan(v) else f"{v:6.2f}"


_METRICS = ("final", "rise_time_s", "delay_time_s", "steady_state_time_s",
            "settling_time_s", "overshoot_pct")


def compare(runs: Iterable[PaperRun]) -> str:
    """Table 5, ours beside the paper's, one line per row, deviations explained below.

    Table 5's "steady state time" is beside our 5 % settling time; our 2 % settling time
    has no paper column (:mod:`amsim.metrics`). A run with a ``label`` (the sail run's
    C_A model) gets a caption line above its rows.
    """
    head = (f"{'run':6} {'axis':4} | {'initial':>13} | {'final':>13} | {'rise s':>13} | "
            f"{'delay s':>13} | {'steady s (5%)':>13} | {'settle s (2%)':>13} | "
            f"{'overshoot %':>13}")
    sub = f"{'':6} {'':4} | " + " | ".join(f"{'ours':>6} {'paper':>6}" for _ in range(7))
    lines = [head, sub, "-" * len(head)]
    notes: list[str] = []
    for run in runs:
        if run.label:
            lines.append(f"  {run.name} with {run.label}:")
        tag = f" [{run.label}]" if run.label else ""
        for row in run.rows:
            o, p = row.ours, row.paper
            pairs = [(o.initial, p[0]), (o.final, p[2]), (o.rise_time_s, p[3]),
                     (o.delay_time_s, p[4]), (o.steady_state_time_s, p[5]),
                     (o.settling_time_s, math.nan), (o.overshoot_pct, p[6])]
            cells = " | ".join(f"{_fmt(a)} {_fmt(b)}" for a, b in pairs)
            lines.append(f"{row.run:6} {row.axis:4} | {cells}")
            for metric in _METRICS:
                reason = run.deviations.get((row.run, row.axis, metric))
                if reason:
                    notes.append(f"  {row.run} {row.axis} {metric}{tag}: {reason}")
        if run.name in PAPER_HEADING_ROWS:
            psi = run.columns["psi_rad"]
            lines.append(f"{run.name:6} {'psi':4} | {psi[0]:6.2f} {PAPER_HEADING_ROWS[run.name]:6.2f}"
                         f" | {psi[-1]:6.2f}      -  (heading: initial value only in Table 5)")
    if notes:
        lines += ["", "Where ours differs from the paper's, and why:", *notes]
    return "\n".join(lines)


def write_csv(run: PaperRun, directory: Path) -> Path:
    """``DIR/<run>.csv`` with a header of unit-suffixed names, one row per physics step."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{run.name}.csv"
    tmp = path.with_suffix(".csv.part")
    with tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        data = np.column_stack([run.columns[c] for c in COLUMNS])
        for row in data:
            w.writerow([repr(float(v)) for v in row])
    tmp.replace(path)
    return path
