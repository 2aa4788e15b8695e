"""``DIR/report.html`` and its PNGs (matplotlib, Agg): the success rate with its Wilson 95 %
interval (scipy's ``binomtest``), outcomes, energy and time per environment, the success rate
by each swept value, and the worst runs with the commands that replay one in the SITL (their
parameters written as ``DIR/replay/run-NNNNNN.params.toml``, a world file when world values
were swept)."""

from __future__ import annotations

import html
from collections import Counter
from pathlib import Path
from typing import Any

from amsim.campaign.replay import replay_html
from amsim.campaign.run import ENVIRONMENTS, OUTCOMES

__all__ = ["FIGURES", "success_interval", "worst_runs", "write_report"]

#: the PNGs of a report, in the order shown
FIGURES = ("outcomes.png", "energy.png", "time.png", "by_value.png")
WORST = 10
CONFIDENCE = 0.95


def success_interval(successes: int, runs: int) -> tuple[float, float, float]:
    """(rate, low, high): the success rate and its Wilson interval at :data:`CONFIDENCE`."""
    if runs == 0:
        return 0.0, 0.0, 1.0
    from scipy.stats import binomtest

    ci = binomtest(successes, runs).proportion_ci(confidence_level=CONFIDENCE, method="wilson")
    return successes / runs, float(ci.low), float(ci.high)


def worst_runs(rows: list[dict[str, Any]], count: int = WORST) -> list[dict[str, Any]]:
    """The runs that did not complete first (earliest end first), then the completed ones
    with the largest tracking error."""
    def badness(r: dict[str, Any]) -> tuple:
        return (r["outcome"] == "completed", r["sim_time_s"] if r["outcome"] != "completed"
                else -r["max_track_error_m"], r["run"])
    return sorted(rows, key=badness)[:count]


def _plots(rows: list[dict[str, Any]], keys: list[str], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    counts = Counter(r["outcome"] for r in rows)
    names = [o for o in OUTCOMES if counts[o]]
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.bar(names, [counts[o] for o in names], color=["tab:green" if o == "completed" else "tab:red"
                                                     for o in names])
    ax.set_ylabel("runs")
    ax.set_title("Outcomes")
    fig.autofmt_xdate(rotation=20)
    fig.tight_layout()
    fig.savefig(out / "outcomes.png", dpi=100)
    plt.close(fig)
    for name, quantity, unit in (("energy.png", "energy", "wh"), ("time.png", "time", "s")):
        fig, ax = plt.subplots(figsize=(6, 3.2))
        data = [[r[f"{quantity}_{env}_{unit}"] for r in rows] for env in ENVIRONMENTS]
        ax.boxplot(data, tick_labels=list(ENVIRONMENTS))
        ax.set_ylabel(f"{quantity} per run ({'Wh' if unit == 'wh' else 's'})")
        ax.set_title(f"{quantity.capitalize()} per environment ({len(rows)} runs)")
        fig.tight_layout()
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
    _by_value(plt, rows, keys, out / "by_value.png")


def _groups(rows: list[dict[str, Any]], key: str) -> list[tuple[float, list[dict[str, Any]]]]:
    """Rows by the key's value; more than 8 distinct values (random samples) in 6 equal bins."""
    values = sorted({r[key] for r in rows})
    if len(values) <= 8:
        return [(v, [r for r in rows if r[key] == v]) for v in values]
    lo, hi = values[0], values[-1]
    width = (hi - lo) / 6
    bins = [(lo + (i + 0.5) * width, [r for r in rows if min(int((r[key] - lo) / width), 5) == i])
            for i in range(6)]
    return [b for b in bins if b[1]]


def _by_value(plt: Any, rows: list[dict[str, Any]], keys: list[str], path: Path) -> None:
    shown = keys or ["seed"]
    fig, axes = plt.subplots(1, len(shown), figsize=(4.2 * len(shown), 3.2), squeeze=False)
    for ax, key in zip(axes[0], shown, strict=True):
        xs, rates, lows, highs = [], [], [], []
        for value, group in _groups(rows, key):
            rate, low, high = success_interval(sum(r["outcome"] == "completed" for r in group), len(group))
            xs.append(value)
            rates.append(rate)
            lows.append(rate - low)
            highs.append(high - rate)
        ax.errorbar(xs, rates, yerr=[lows, highs], fmt="o-", capsize=3)
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel(key)
        ax.set_ylabel("success rate (Wilson 95 %)")
    fig.suptitle("Success by swept value")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _table(rows: list[dict[str, Any]], cols: list[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(r.get(c)))}</td>" for c in cols) + "</tr>"
                   for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _fmt(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


_STYLE = ("body{font-family:sans-serif;max-width:70em;margin:1em auto}table{border-collapse:collapse}"
          "td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}img{max-width:48%}"
          "pre{background:#f4f4f4;padding:6px;white-space:pre-wrap}")


def write_report(camp: Any, rows: list[dict[str, Any]]) -> Path:
    """Write ``report.html`` and its PNGs into the campaign's folder; returns the page's path."""
    out = camp.out
    if camp.spec.test is not None:
        from amsim.campaign.report_step import write_step_report

        return write_step_report(camp, rows, _table, _STYLE)
    keys = list(camp.spec.swept_keys)
    _plots(rows, keys, out)
    ok = sum(r["outcome"] == "completed" for r in rows)
    rate, low, high = success_interval(ok, len(rows))
    worst = worst_runs(rows)
    replays = replay_html(camp, worst[:3], out / "replay")
    summary = [{"quantity": q, "mean": sum(r[c] for r in rows) / len(rows) if rows else 0.0,
                "max": max((r[c] for r in rows), default=0.0)}
               for q, c in (("sim time s", "sim_time_s"), ("energy Wh", "energy_wh"),
                            ("battery left %", "battery_left_pct"), ("max tracking error m",
                                                                     "max_track_error_m"))]
    cols = ["run", "seed", *keys, "outcome", "sim_time_s", "energy_wh", "battery_left_pct",
            "max_track_error_m", "touchdown_max_m_s", "items_reached"]
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>{html.escape(camp.spec.name)}</title>
<style>{_STYLE}</style></head><body>
<h1>Campaign {html.escape(camp.spec.name)}</h1>
<p>{len(rows)} of {len(camp.runs)} runs; mission {html.escape(camp.spec.mission.name)}; sim-time limit
{camp.spec.time_limit_s:g} s per run.</p>
<h2>Success rate: {100 * rate:.1f} % ({ok} of {len(rows)}), 95 % interval
{100 * low:.1f} – {100 * high:.1f} %</h2>
<p>Wilson score interval (scipy.stats.binomtest). Outcomes: {html.escape(", ".join(
        f"{o} {n}" for o, n in Counter(r["outcome"] for r in rows).most_common()))}.</p>
{_table(summary, ["quantity", "mean", "max"])}
<h2>Figures</h2>
{"".join(f'<img src="{f}" alt="{f}">' for f in FIGURES)}
<h2>Worst runs</h2>
{_table(worst, cols)}
<h2>Replay in the SITL</h2>
<p>From this folder; the parameters of each run are in <code>replay/</code>. Watch it in Rerun
with <code>rerun run-NNNNNN.rrd</code> (the same parameters, world and seed; a live run over
MAVLink, so not bit for bit the headless one).</p>
{replays}
</body></html>
"""
    path = out / "report.html"
    path.write_text(page, encoding="utf-8")
    return path
