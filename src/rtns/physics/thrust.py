"""Rocket thrust along the axis, eq. (36): F_r = F(t)·[cos θ0, sin θ0].

Every motor is reduced to one piecewise-linear table (time_s, thrust_N), zero outside its first and last
points, so the kernel has one thrust function. Tables come from a constant burn (Table 1), a CSV file, or a
RASP ``.eng`` motor file (the format rocketry users already own: ``;`` comments, one header line
``name diameter_mm length_mm delays propellant_kg total_kg maker``, then ``time thrust`` pairs; the curve is
taken to start at (0, 0) when its first point is later).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

from rtns.config.text import read_text


class ThrustFileError(ValueError):
    """A thrust table that cannot be used; the message names the file and line."""


def constant_table(thrust_N: float, burn_time_s: float) -> tuple[np.ndarray, np.ndarray]:
    return np.array([0.0, burn_time_s]), np.array([thrust_N, thrust_N])


def no_thrust_table() -> tuple[np.ndarray, np.ndarray]:
    return np.array([0.0, 0.0]), np.array([0.0, 0.0])


def read_thrust_file(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    path = Path(path)
    lines = read_text(path, ThrustFileError).splitlines()
    if path.suffix.lower() == ".eng":
        times, forces = _read_eng(path, lines)
    else:
        times, forces = _read_csv(path, lines)
    return _checked(path, times, forces)


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _read_csv(path: Path, lines: list[str]) -> tuple[list[float], list[float]]:
    times, forces, seen_row = [], [], False
    for number, line in enumerate(lines, start=1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        parts = [p.strip() for p in text.replace(";", ",").replace("\t", ",").split(",") if p.strip()]
        values = [_number(p) for p in parts]
        if not seen_row and all(v is None for v in values):  # a header line such as "time_s,thrust_N"
            seen_row = True
            continue
        seen_row = True
        if len(parts) != 2 or None in values:
            what = f"{len(parts)} columns" if len(parts) != 2 else "a value that is not a number"
            raise ThrustFileError(f"{path}:{number}: expected two numbers 'time_s, thrust_N', found {what}: "
                                  f"{line.strip()!r}")
        times.append(values[0])
        forces.append(values[1])
    return times, forces


def _read_eng(path: Path, lines: list[str]) -> tuple[list[float], list[float]]:
    times, forces, header_seen = [], [], False
    for number, line in enumerate(lines, start=1):
        text = line.split(";", 1)[0].strip()
        if not text:
            continue
        if not header_seen:
            if len(text.split()) < 7:
                raise ThrustFileError(f"{path}:{number}: RASP header needs 7 fields, got {line!r}")
            header_seen = True
            continue
        try:
            t, f = (float(p) for p in text.split())
        except ValueError:
            raise ThrustFileError(f"{path}:{number}: expected 'time thrust', got {line!r}") from None
        times.append(t)
        forces.append(f)
    if times and times[0] > 0:
        times.insert(0, 0.0)
        forces.insert(0, 0.0)
    return times, forces


def _checked(path: Path, times: list[float], forces: list[float]) -> tuple[np.ndarray, np.ndarray]:
    t, f = np.asarray(times, float), np.asarray(forces, float)
    if t.size < 2:
        raise ThrustFileError(f"{path}: a thrust table needs at least two points, found {t.size}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(f))):
        raise ThrustFileError(f"{path}: thrust table holds a non-finite number")
    if t[0] < 0 or np.any(np.diff(t) < 0):
        raise ThrustFileError(f"{path}: times must start at or after 0 s and never decrease")
    if np.any(f < 0):
        raise ThrustFileError(f"{path}: thrust must not be negative (row {int(np.argmax(f < 0)) + 1})")
    return t, f


def burnout_time(times: np.ndarray, forces: np.ndarray) -> float | None:
    """Last instant with thrust: the end of the table's last interval with positive thrust."""
    positive = np.nonzero(forces > 0)[0]
    if positive.size == 0:
        return None
    # the thrust falls linearly to zero at the next point, or stops at the table's end
    return float(times[min(positive[-1] + 1, times.size - 1)])


def total_impulse(times: np.ndarray, forces: np.ndarray) -> float:
    return float(np.trapezoid(forces, times))


@njit(cache=True)
def thrust_at(t, times, forces):
    """Linear interpolation in the table; zero before its first and after its last time."""
    if t < times[0] or t > times[-1]:
        return 0.0
    k = np.searchsorted(times, t, side="right") - 1
    if k >= times.size - 1:
        return forces[-1]
    span = times[k + 1] - times[k]
    if span <= 0.0:
        return forces[k + 1]
    return forces[k] + (forces[k + 1] - forces[k]) * (t - times[k]) / span
