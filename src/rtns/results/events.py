"""The events of a run, one kind each, shared by the summary and the figures."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any


class EventKind(enum.Enum):
    """What happened; the value is the summary's wording."""

    LINE_BROKE_AWAY = "line broke away from the container"
    RAIL_EXIT = "rocket left the launch rail"
    BAR_RELEASED = "supporting bar released"
    FIRST_UNIT_OUT = "first net unit out of the container"
    BURNOUT = "burnout"
    RETAINING_TAUT = "retaining rope taut"
    LANDED = "rocket landed"
    AT_REST = "system at rest"


@dataclass(frozen=True)
class Event:
    kind: EventKind
    time_s: float
    bar: int | None = None  # supporting bar number, from 1 at the rocket, for BAR_RELEASED

    @property
    def name(self) -> str:
        return f"supporting bar {self.bar} released" if self.kind is EventKind.BAR_RELEASED else self.kind.value

    def as_dict(self) -> dict[str, Any]:
        return {"event": self.name, "time_s": self.time_s}


def first_unit_out(bar_release_times: list[float | None]) -> float | None:
    """t1, the paper's "first of the six net units is fully pulled out of the container": the release of the
    second supporting bar, the one that closes the first net unit. Paid out through the container mouth, a
    stowed bar is released when its node enters the line at the mouth, so by then the whole of the first
    unit's belt has left the container; hung on rails, when that bar leaves its rails (the unit's last bar off
    its rails). None with fewer than two bars, or when the second was never held (bars free from t = 0)."""
    return bar_release_times[1] if len(bar_release_times) >= 2 else None


def run_events(bar_release_times: list[float | None], burnout_s: float | None, t_last: float,
               track: dict[str, float]) -> list[Event]:
    """Events in time order from the kernel's event times (``track``, rtns.core.integrators.TRACK_FIELDS),
    each bar's release time (None: never) and the motor's burnout (listed if the run reached it)."""
    found = [Event(EventKind.BAR_RELEASED, t, k + 1) for k, t in enumerate(bar_release_times) if t is not None]
    if (t1 := first_unit_out(bar_release_times)) is not None:
        found.append(Event(EventKind.FIRST_UNIT_OUT, t1))
    if burnout_s is not None and burnout_s <= t_last:
        found.append(Event(EventKind.BURNOUT, burnout_s))
    for kind, key in ((EventKind.LINE_BROKE_AWAY, "break_away_time"), (EventKind.RAIL_EXIT, "rail_exit_time"),
                      (EventKind.RETAINING_TAUT, "retaining_taut_time"), (EventKind.LANDED, "landing_time"),
                      (EventKind.AT_REST, "rest_time")):
        t = track[key]
        if t is not None and math.isfinite(t):
            found.append(Event(kind, float(t)))
    return sorted(found, key=lambda e: e.time_s)
