"""Measured flights to set beside a study: a JSON file shaped as ``shared/reference/flight_tests.json``.

Its ``flight_tests`` table holds one list per measured quantity, one value per flight; the paper's names
(``flight_time_Tf_s``, ``apex_Ymax_m``, ``range_Xmax_m``, ``first_bar_pullout_time_tw_s``) are read as the
summary factors they measure; any other list of numbers is taken as the factor it is named after
(``max_wire_rope_tension_N``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from rtns.config.loading import ConfigError

PAPER_NAMES = {
    "flight_time_Tf_s": "flight_time_s",
    "apex_Ymax_m": "apex_m",
    "range_Xmax_m": "range_m",
    "first_bar_pullout_time_tw_s": "first_bar_release_s",
}


def read_flight_tests(path: str | Path) -> dict[str, list[float]]:
    """Factor name → measured values; lists that are not all numbers (the runs' labels) are skipped."""
    path = Path(path)
    try:
        table = json.loads(path.read_text())["flight_tests"]
    except FileNotFoundError:
        raise ConfigError(f"--tests: file not found: {path}") from None
    except (OSError, ValueError) as err:
        raise ConfigError(f"--tests {path}: not readable JSON: {err}") from None
    except (KeyError, TypeError):
        raise ConfigError(f"--tests {path}: expected a \"flight_tests\" table of measured lists") from None
    if not isinstance(table, dict):
        raise ConfigError(f"--tests {path}: flight_tests must be a table of lists")
    measured = {}
    for key, values in table.items():
        numbers = isinstance(values, list) and values and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        if not numbers:
            continue
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"--tests {path}: flight_tests.{key} holds a non-finite number")
        measured[PAPER_NAMES.get(key, key)] = [float(v) for v in values]
    if not measured:
        raise ConfigError(f"--tests {path}: flight_tests holds no list of measured numbers")
    return measured
