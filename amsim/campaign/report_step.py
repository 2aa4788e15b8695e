"""The report of a step campaign (``kind = "step"``): Table 5's metrics as distributions over
the runs (seeds, sweeps) beside the paper's figure, and the final error by each swept value
(``DIR/report.html``, ``step_metrics.png``, ``step_by_value.png``; matplotlib, Agg), and the
worst runs with the commands that replay them in the SITL (``amsim.campaign.replay``)."""

from __future__ import annotations

import html
import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from amsim.campaign.replay import replay_html
from amsim.campaign.step import AXES, METRICS, STEP_OFFSETS_M, paper_value

__all__ = ["STEP_FIGURES", "metric_summary", "write_step_report"]

STEP_FIGURES = ("step_metrics.png", "step_by_value.png")
#: the metrics drawn (Table 5's columns and the error)
SHOWN = ("rise_time_s", "delay_time_s", "steady_state_time_s", "overshoot_pct", "error_m")
_LABELS = {"final_m": "final (m)", "error_m": "error |final - step| (m)", "rise_time_s": "rise time (s)",
           "delay_time_s": "delay time (s)", "steady_state_time_s": "steady-state time, 5 % (s)",
           "settling_time_s": "settling time, 2 % (s)", "overshoot_pct": "overshoot (%)"}
WORST = 10


def _values(rows: list[dict[str, Any]], column: str) -> np.ndarray:
    return np.array([r[column] for r in rows if r["outcome"] != "refused"], dtype=float)


def metric_summary(rows: list[dict[str, Any]], test: str) -> list[dict[str, Any]]:
    """Per axis and metric: the paper's figure, mean, standard deviation, min, median, max
    over the runs that reach it, and how many never do (nan)."""
    out = []
    for axis in AXES[test]:
        for metric in METRICS:
            v = _values(rows, f"{axis}_{metric}")
            ok = v[np.isfinite(v)]
            stats = ((float(ok.mean()), float(ok.std()), float(ok.min()), float(np.median(ok)),
                      float(ok.max())) if ok.size else (math.nan,) * 5)
            out.append({"axis": axis.upper(), "metric": _LABELS[metric],
                        "paper": paper_value(test, axis, metric), "mean": stats[0], "sd": stats[1],
                        "min": stats[2], "median": stats[3], "max": stats[4],
                        "never": int(v.size - ok.size)})
    return out


def _plots(rows: list[dict[str, Any]], test: str, keys: list[str], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = AXES[test]
    fig, grid = plt.subplots(1, len(SHOWN), figsize=(3.2 * len(SHOWN), 3.4), squeeze=False)
    for ax, metric in zip(grid[0], SHOWN, strict=True):
        data = [_finite(_values(rows, f"{a}_{metric}")) for a in axes]
        ax.boxplot(data, tick_labels=[a.upper() for a in axes])
        paper = [paper_value(test, a, metric) for a in axes]
        if any(math.isfinite(p) for p in paper):
            ax.plot(range(1, len(axes) + 1), paper, "rx", markersize=9, label="Table 5")
            ax.legend(fontsize=8)
        ax.set_title(_LABELS[metric], fontsize=9)
    fig.suptitle(f"{test} step: {len(rows)} runs (boxes) against Table 5 (x)")
    fig.tight_layout()
    fig.savefig(out / "step_metrics.png", dpi=100)
    plt.close(fig)
    shown = keys or ["seed"]
    fig, grid = plt.subplots(1, len(shown), figsize=(4.2 * len(shown), 3.4), squeeze=False)
    for ax, key in zip(grid[0], shown, strict=True):
        xs = sorted({r[key] for r in rows})
        for a in axes:
            q = np.array([_quartiles(_values([r for r in rows if r[key] == x], f"{a}_error_m")) for x in xs])
            ax.errorbar(xs, q[:, 1], yerr=[q[:, 1] - q[:, 0], q[:, 2] - q[:, 1]], fmt="o-", capsize=3,
                        label=f"{a.upper()}")
        ax.axhline(0.05 * min(abs(v) for v in STEP_OFFSETS_M[test] if v), linestyle=":", color="grey",
                   label="5 % band")
        ax.set_xlabel(key)
        ax.set_ylabel("error |final - step| (m)")
        ax.legend(fontsize=8)
    fig.suptitle("Final error by swept value (median, quartiles)")
    fig.tight_layout()
    fig.savefig(out / "step_by_value.png", dpi=100)
    plt.close(fig)


def _finite(v: np.ndarray) -> np.ndarray:
    return v[np.isfinite(v)]


def _quartiles(v: np.ndarray) -> tuple[float, float, float]:
    ok = _finite(v)
    return tuple(float(x) for x in np.percentile(ok, [25, 50, 75])) if ok.size else (math.nan,) * 3


def _worst(rows: list[dict[str, Any]], test: str) -> list[dict[str, Any]]:
    """Refused and interrupted runs first, then the largest error over the axes."""
    def badness(r: dict[str, Any]) -> tuple:
        errors = [r[f"{a}_error_m"] for a in AXES[test]]
        worst = max((e for e in errors if math.isfinite(e)), default=math.inf)
        return (r["outcome"] == "completed", -worst, r["run"])
    return sorted(rows, key=badness)[:WORST]


def write_step_report(camp: Any, rows: list[dict[str, Any]], table: Any, style: str) -> Path:
    """Write ``report.html`` and its PNGs for a step campaign; ``table`` renders rows as HTML."""
    spec, out = camp.spec, camp.out
    keys = list(spec.swept_keys)
    _plots(rows, spec.test, keys, out)
    counts = Counter(r["outcome"] for r in rows)
    worst = _worst(rows, spec.test)
    replays = replay_html(camp, worst[:3], out / "replay")
    cols = ["run", "seed", *keys, "outcome", *(f"{a}_error_m" for a in AXES[spec.test]),
            *(f"{a}_steady_state_time_s" for a in AXES[spec.test]), "max_track_error_m"]
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>{html.escape(spec.name)}</title>
<style>{style}</style></head><body>
<h1>Step campaign {html.escape(spec.name)}: Table 5's {html.escape(spec.test)} step</h1>
<p>{len(rows)} of {len(camp.runs)} runs; the step commanded to the whole vehicle (sensors,
estimator, world) and recorded on the truth for {spec.time_limit_s:g} s. Outcomes:
{html.escape(", ".join(f"{o} {n}" for o, n in counts.most_common()))}. "paper": Table 5 as printed
(<code>amsim.paper.PAPER_TABLE5</code>; why our model differs on some rows: <code>amsim paper</code>,
docs/paper-notes.md).</p>
<h2>Table 5's metrics over the runs</h2>
{table(metric_summary(rows, spec.test), ["axis", "metric", "paper", "mean", "sd", "min", "median",
                                            "max", "never"])}
<p>"never": runs whose response does not get there (or leaves the band again) within the record.</p>
<h2>Figures</h2>
{"".join(f'<img src="{f}" alt="{f}">' for f in STEP_FIGURES)}
<h2>Worst runs</h2>
{table(worst, cols)}
<h2>Replay in the SITL</h2>
<p>From this folder; the parameters of each run are in <code>replay/</code>: the same parameters,
world and seed, the step commanded with <code>amgcs</code> (a live run over MAVLink on the wall clock,
so near the campaign's run, not bit for bit). Watch it with <code>rerun run-NNNNNN.rrd</code>.</p>
{replays}
</body></html>
"""
    path = out / "report.html"
    path.write_text(page, encoding="utf-8")
    return path
