"""Step-response metrics of Table 5, with the definitions written down.

For a response ``y(t)`` stepping from ``y0`` to the target ``y_ref`` (normalised
``s = (y - y0) / (y_ref - y0)``):

- rise time: from the first time ``s >= 0.1`` to the first time ``s >= 0.9`` (10-90 %);
- delay time: the first time ``s >= 0.5`` (50 %);
- steady-state time (Table 5's "steady state time"): the time after which ``s`` stays
  within 5 % of the step (``|s - 1| <= 0.05``);
- settling time: the same with a 2 % band;
- overshoot: ``max(0, max(s) - 1)`` in % of the step;
- final value: ``y`` at the end of the run.

Times are from the start of the run, in s; ``nan`` where the response never gets there
(or leaves the band again before the run ends).

The paper does not define its "steady state time". The two usual definitions are the
settling times into a 2 % and a 5 % band; its own rows are the 5 % one: our fly X/Y
reach it at 3.79 s (paper 3.9 s) and our drive X/Y at 6.10 s and 5.92 s (paper 6.1 s),
where the 2 % settling times are 7.62, 6.56 and 6.38 s (docs/paper-notes.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepMetrics:
    """Table 5's columns for one response."""

    initial: float
    target: float
    final: float
    rise_time_s: float
    delay_time_s: float
    settling_time_s: float
    overshoot_pct: float
    steady_state_time_s: float


def _first_crossing(t: np.ndarray, s: np.ndarray, level: float) -> float:
    above = np.nonzero(s >= level)[0]
    return float(t[above[0]]) if above.size else math.nan


def _settling(t: np.ndarray, s: np.ndarray, band: float) -> float:
    """The time after which ``|s - 1| <= band`` to the end (``nan`` if never)."""
    outside = np.nonzero(np.abs(s - 1.0) > band)[0]
    if outside.size == 0:
        return 0.0
    if outside[-1] + 1 < t.size:
        return float(t[outside[-1] + 1])
    return math.nan


#: The band of Table 5's steady-state time (see the module docstring).
STEADY_STATE_BAND = 0.05


def step_metrics(t_s: np.ndarray, y: np.ndarray, target: float, band: float = 0.02
                 ) -> StepMetrics:
    """The :class:`StepMetrics` of ``y(t)`` stepping from ``y[0]`` to ``target``;
    ``band`` is the settling time's (the steady-state time's is
    :data:`STEADY_STATE_BAND`)."""
    t_s, y = np.asarray(t_s, float), np.asarray(y, float)
    y0 = float(y[0])
    step = target - y0
    if step == 0.0:
        raise ValueError("a step response needs a target different from the start")
    s = (y - y0) / step
    t10, t50, t90 = (_first_crossing(t_s, s, lv) for lv in (0.1, 0.5, 0.9))
    return StepMetrics(initial=y0, target=float(target), final=float(y[-1]),
                       rise_time_s=t90 - t10, delay_time_s=t50,
                       settling_time_s=_settling(t_s, s, band),
                       overshoot_pct=max(0.0, float(s.max()) - 1.0) * 100.0,
                       steady_state_time_s=_settling(t_s, s, STEADY_STATE_BAND))
