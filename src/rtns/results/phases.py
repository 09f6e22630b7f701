"""Phase averages: the mean of the rocket's speed, v_x, v_y and pitch between characteristic times (the paper's
Tables 8–11, by default its phases 0–t1, t1–t2 and t2–t3).

One function serves a simulation and a flight test's tracked series alike, so both are averaged the same way.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

# summary name of each averaged quantity -> the dataset variable it averages
PHASE_QUANTITIES = {
    "speed_mps": "rocket_speed",
    "vx_mps": "rocket_vx",
    "vy_mps": "rocket_vy",
    "pitch_deg": "rocket_pitch_deg",
}


def time_average(t: np.ndarray, values: np.ndarray, start: float, end: float) -> float | None:
    """(1/(end − start)) ∫ values dt from start to end, the samples joined by straight lines (exact for a
    quantity linear between samples). None unless start < end and both lie within the sampled times: a phase
    the run or the test does not cover has no average, rather than the average of the part it covers."""
    if not (math.isfinite(start) and math.isfinite(end) and t[0] <= start < end <= t[-1]):
        return None
    inside = (t > start) & (t < end)
    tt = np.concatenate(([start], t[inside], [end]))
    vv = np.concatenate(([np.interp(start, t, values)], values[inside], [np.interp(end, t, values)]))
    return float(np.trapezoid(vv, tt) / (end - start))


def phase_averages(t: np.ndarray, series: Mapping[str, np.ndarray],
                   bounds_s: Sequence[float | None]) -> dict[str, list]:
    """``{"bounds_s": [...], name: [average over each phase], ...}`` for each series; a phase with an unknown
    bound (None) or outside the samples averages to None."""
    bounds = [None if b is None else float(b) for b in bounds_s]
    phases = list(zip(bounds[:-1], bounds[1:]))
    out: dict[str, list] = {"bounds_s": bounds}
    for name, values in series.items():
        values = np.asarray(values, dtype=float)
        out[name] = [None if a is None or b is None else time_average(t, values, a, b) for a, b in phases]
    return out
