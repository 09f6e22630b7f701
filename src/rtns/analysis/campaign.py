"""A flight-test campaign: per run, any subset of the scalar factors (named as in summary.json), values shared
by the whole campaign (the paper's characteristic times), optional phase averages and time series tracked from
high-speed video (CSV). The format is documented in docs/campaign-format.md; the reference paper's
``flight_tests.json`` is one such file, read as it is.

Every problem with a file (a missing or unknown field, lists of the wrong length, a run name that is not among
the runs, a CSV column without a known unit, time not increasing) raises :class:`CampaignError`, a
:class:`~rtns.config.loading.ConfigError`, whose one message names the file and the field.
"""

from __future__ import annotations

import csv
import io
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from rtns.config.loading import ConfigError, format_validation_error
from rtns.config.text import read_text
from rtns.results.phases import PHASE_QUANTITIES

# Factors a campaign may give, named (and in the units) of summary.json -> (label, unit)
FACTORS: dict[str, tuple[str, str]] = {
    "flight_time_s": ("flight time", "s"),
    "apex_m": ("apex", "m"),
    "apex_time_s": ("time of the apex", "s"),
    "range_m": ("range", "m"),
    "first_bar_release_s": ("first bar pulled out, t_w", "s"),
    "first_unit_out_s": ("first net unit out, t1", "s"),
    "burnout_s": ("burnout, t2", "s"),
    "retaining_rope_taut_s": ("retaining rope taut, t3", "s"),
    "max_speed_mps": ("maximum speed", "m/s"),
    "max_speed_time_s": ("time of the maximum speed", "s"),
    "max_vx_mps": ("maximum v_x", "m/s"),
    "max_vx_time_s": ("time of the maximum v_x", "s"),
    "max_vy_mps": ("maximum v_y", "m/s"),
    "max_vy_time_s": ("time of the maximum v_y", "s"),
    "max_wire_rope_tension_N": ("maximum wire rope tension", "N"),
    "max_wire_rope_tension_time_s": ("time of the maximum wire rope tension", "s"),
}
# the reference paper's names in flight_tests.json -> the summary's
FACTOR_ALIASES = {
    "flight_time_Tf_s": "flight_time_s",
    "apex_Ymax_m": "apex_m",
    "range_Xmax_m": "range_m",
    "first_bar_pullout_time_tw_s": "first_bar_release_s",
    "t_w": "first_bar_release_s",
    "t1_first_unit_out": "first_unit_out_s",
    "t2_burnout": "burnout_s",
    "t3_retaining_rope_taut": "retaining_rope_taut_s",
    "Tf_s": "flight_time_s",
    "Ymax_m": "apex_m",
    "Xmax_m": "range_m",
    "t_w_s": "first_bar_release_s",
}
ALL_RUNS = "all runs"  # the run name of a value the campaign gives once for every run
ACCEPTED_UNITS = ("si", "si; angles in degrees")

# CSV columns: quantity -> (dimension, name in the campaign's series); each header is quantity_unit
SERIES_QUANTITIES = {
    "t": ("time", "t_s"),
    "x": ("length", "x_m"),
    "y": ("length", "y_m"),
    "v_x": ("speed", "vx_mps"),
    "vx": ("speed", "vx_mps"),
    "v_y": ("speed", "vy_mps"),
    "vy": ("speed", "vy_mps"),
    "speed": ("speed", "speed_mps"),
    "pitch": ("angle", "pitch_deg"),
}
# unit -> factor to the stored unit (SI; pitch in degrees, as the summary)
SERIES_UNITS = {
    "time": {"s": 1.0, "ms": 1e-3},
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "speed": {"mps": 1.0, "kmh": 1.0 / 3.6},
    "angle": {"deg": 1.0, "rad": 180.0 / math.pi},
}


class CampaignError(ConfigError):
    """A campaign file (or one of its CSV series) that cannot be read; the message names file and field."""


# --- the file, as pydantic validates it -----------------------------------------------------------------------

Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


def _factor_name(key: str) -> str:
    name = FACTOR_ALIASES.get(key, key)
    if name not in FACTORS:
        raise ValueError(f"{key}: unknown factor; known: {', '.join(FACTORS)} "
                         f"(or the paper's {', '.join(FACTOR_ALIASES)})")
    return name


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where}: expected a finite number (got {value!r})")
    return float(value)


def _run_values(name: str, values: Any, runs: list[str]) -> dict[str, float]:
    """A factor's values as run -> value, from a list aligned with the runs (null: not measured) or a table."""
    if isinstance(values, list):
        if len(values) != len(runs):
            raise ValueError(f"{name}: {len(values)} values for {len(runs)} runs {runs}")
        return {run: _number(v, f"{name}[{k}]") for k, (run, v) in enumerate(zip(runs, values)) if v is not None}
    if isinstance(values, dict):
        _check_run_names(values, set(runs), name)
        return {run: _number(v, f"{name}.{run}") for run, v in values.items()}
    raise ValueError(f"{name}: expected a list aligned with runs or a table run -> value (got {values!r})")


def _check_run_names(table: dict[str, Any], known: set[str], where: str) -> None:
    unknown = [run for run in table if run not in known]
    if unknown:
        raise ValueError(f"{where}: run(s) {unknown} not among runs {sorted(known)}")


class PhaseTable(_Strict):
    """Phase averages measured per run: bounds and, for each quantity, run -> one value per phase."""

    bounds_s: list[Finite] = Field(min_length=2)
    speed_mps: dict[str, list[Finite | None]] = {}
    vx_mps: dict[str, list[Finite | None]] = {}
    vy_mps: dict[str, list[Finite | None]] = {}
    pitch_deg: dict[str, list[Finite | None]] = {}

    @field_validator("bounds_s")
    @classmethod
    def _increasing(cls, bounds):
        if any(b <= a for a, b in zip(bounds, bounds[1:])):
            raise ValueError(f"bounds must increase (got {bounds})")
        return bounds

    @model_validator(mode="after")
    def _one_value_per_phase(self):
        phases = len(self.bounds_s) - 1
        for name in PHASE_QUANTITIES:
            for run, values in getattr(self, name).items():
                if len(values) != phases:
                    raise ValueError(f"{name}.{run}: {len(values)} values for {phases} phases")
        return self


class FlightTests(_Strict):
    """Per-run values: ``runs`` names them; each factor is a list aligned with ``runs`` (null: not measured)
    or a table run -> value, kept as run -> value; ``series`` maps a run to its CSV file."""

    runs: list[Annotated[str, Field(min_length=1)]] = Field(min_length=1)
    factors: dict[str, dict[str, float]] = {}
    series: dict[str, str] = {}
    phase_averages: PhaseTable | None = None

    @model_validator(mode="before")
    @classmethod
    def _gather_factors(cls, data: Any):
        if not isinstance(data, dict):
            return data
        runs = data.get("runs")
        if not (isinstance(runs, list) and all(isinstance(r, str) for r in runs)):
            return data  # the field's own check names the problem
        if len(set(runs)) != len(runs):
            raise ValueError(f"runs: names repeat ({runs})")
        reserved = {"runs", "series", "phase_averages"}
        factors: dict[str, dict[str, float]] = {}
        for key in [k for k in data if k not in reserved]:
            name = _factor_name(key)
            if name in factors:
                raise ValueError(f"{key}: {name} given twice")
            factors[name] = _run_values(key, data[key], runs)
        return {**{k: data[k] for k in reserved if k in data}, "factors": factors}

    @model_validator(mode="after")
    def _match_runs(self):
        known = set(self.runs)
        _check_run_names(self.series, known, "series")
        if self.phase_averages is not None:
            for quantity in PHASE_QUANTITIES:
                _check_run_names(getattr(self.phase_averages, quantity), known, f"phase_averages.{quantity}")
        return self


class CampaignFile(_Strict):
    """The whole file; ``source`` and ``prototype_parameters_table1`` are free-form notes, not read."""

    name: str | None = None
    source: str | None = None
    units: str | None = None
    flight_tests: FlightTests
    characteristic_times_s: dict[str, Any] = {}  # factor -> seconds, or text (a description)
    paper_simulation_errors_vs_tests: dict[str, Any] = {}  # factor -> [lowest, highest], or text
    prototype_parameters_table1: dict[str, Any] | None = None

    @field_validator("units")
    @classmethod
    def _si(cls, units):
        if units is not None and " ".join(units.lower().split()) not in ACCEPTED_UNITS:
            raise ValueError(f"unknown units {units!r}: a campaign is in SI with angles in degrees "
                             "('SI; angles in degrees'), each field's unit ending its name")
        return units

    @field_validator("characteristic_times_s")
    @classmethod
    def _times(cls, table):
        for key, value in table.items():
            if not isinstance(value, str):
                _factor_name(key)
                _number(value, key)
        return table

    @field_validator("paper_simulation_errors_vs_tests")
    @classmethod
    def _error_ranges(cls, table):
        for key, value in table.items():
            if isinstance(value, str):
                continue
            _factor_name(key)
            if not (isinstance(value, list) and len(value) == 2):
                raise ValueError(f"{key}: expected [lowest, highest] (got {value!r})")
            low, high = (_number(v, key) for v in value)
            if low > high:
                raise ValueError(f"{key}: lowest above highest ({value})")
        return table


# --- the campaign, as the comparison uses it -------------------------------------------------------------------


@dataclass(frozen=True)
class Series:
    """One run's tracked time series: ``t_s`` and quantities by their campaign names (x_m, y_m, vx_mps, vy_mps,
    speed_mps, pitch_deg; the speed from v_x and v_y when not given)."""

    t_s: np.ndarray
    values: dict[str, np.ndarray]
    path: Path


@dataclass(frozen=True)
class Campaign:
    name: str
    runs: list[str]
    factors: dict[str, dict[str, float]]  # factor -> run name (or ALL_RUNS) -> value
    series: dict[str, Series] = field(default_factory=dict)
    phase_averages: PhaseTable | None = None  # measured ones, given in the file
    reference_errors: dict[str, tuple[float, float]] = field(default_factory=dict)  # another model's
    path: Path | None = None

    def phase_bounds(self) -> list[float] | None:
        """The bounds the campaign's own phases use: those of its measured phase averages, else 0–t1–t2–t3
        when it gives those three for every run; None otherwise (the simulation's own are used)."""
        if self.phase_averages is not None:
            return list(self.phase_averages.bounds_s)
        times = [self.factors.get(name, {}).get(ALL_RUNS)
                 for name in ("first_unit_out_s", "burnout_s", "retaining_rope_taut_s")]
        return [0.0, *times] if all(t is not None for t in times) else None


def read_campaign(path: str | Path) -> Campaign:
    """Read and check a campaign file (.json or .toml) and the CSV series it names (relative to it)."""
    path = Path(path)
    raw = _read_document(path)
    try:
        parsed = CampaignFile.model_validate(raw)
    except ValidationError as err:
        text = format_validation_error(err).replace("invalid configuration:", "invalid campaign file:", 1)
        raise CampaignError(f"{path}: {text}") from None
    tests = parsed.flight_tests
    factors = dict(tests.factors)
    for key, value in parsed.characteristic_times_s.items():
        if isinstance(value, str):
            continue
        name = FACTOR_ALIASES.get(key, key)
        if name in factors:
            raise CampaignError(f"{path}: characteristic_times_s.{key}: {name} is given per run in flight_tests "
                                "too; give it once")
        factors[name] = {ALL_RUNS: float(value)}
    reference = {FACTOR_ALIASES.get(k, k): (float(v[0]), float(v[1]))
                 for k, v in parsed.paper_simulation_errors_vs_tests.items() if not isinstance(v, str)}
    series = {run: read_series(path.parent / file) for run, file in tests.series.items()}
    return Campaign(name=parsed.name or path.stem, runs=list(tests.runs), factors=factors, series=series,
                    phase_averages=tests.phase_averages, reference_errors=reference, path=path)


def _read_document(path: Path) -> Any:
    if not path.is_file():
        raise CampaignError(f"campaign file not found: {path}")
    text = read_text(path, CampaignError)
    try:
        if path.suffix.lower() == ".toml":
            return tomllib.loads(text)
        if path.suffix.lower() == ".json":
            return json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as err:
        raise CampaignError(f"{path}: not valid {path.suffix[1:].upper()}: {err}") from None
    raise CampaignError(f"{path}: a campaign file is .json or .toml (got {path.suffix or 'no suffix'!r})")


# --- time series ----------------------------------------------------------------------------------------------


def _column(header: str, path: Path) -> tuple[str, float]:
    """The campaign name of a CSV column and the factor that converts it, from its header quantity_unit."""
    name = header.strip()
    for quantity in sorted(SERIES_QUANTITIES, key=len, reverse=True):
        if name == quantity:
            units = ", ".join(f"{quantity}_{u}" for u in SERIES_UNITS[SERIES_QUANTITIES[quantity][0]])
            raise CampaignError(f"{path}: column {name!r} names no unit (write {units})")
        if name.startswith(quantity + "_"):
            dimension, stored = SERIES_QUANTITIES[quantity]
            unit = name[len(quantity) + 1:]
            if unit not in SERIES_UNITS[dimension]:
                raise CampaignError(f"{path}: column {name!r}: unknown unit {unit!r} for {quantity} "
                                    f"(known: {', '.join(SERIES_UNITS[dimension])})")
            return stored, SERIES_UNITS[dimension][unit]
    raise CampaignError(f"{path}: unknown column {name!r}; columns are t_s and any of x_m, y_m, v_x_mps, v_y_mps, "
                        "speed_mps, pitch_deg (other units: see docs/campaign-format.md)")


def read_series(path: Path) -> Series:
    """Read a tracked time series: a header of quantity_unit columns (t_s first among them), one row per
    frame; lines starting with # are comments."""
    if not path.is_file():
        raise CampaignError(f"time series file not found: {path}")
    text = read_text(path, CampaignError)
    rows = [(n, row) for n, row in enumerate(csv.reader(io.StringIO(text, newline="")), start=1)
            if row and not row[0].lstrip().startswith("#")]
    if not rows:
        raise CampaignError(f"{path}: empty time series")
    (_, header), data = rows[0], rows[1:]
    columns = [_column(h, path) for h in header]
    names = [c[0] for c in columns]
    if "t_s" not in names:
        raise CampaignError(f"{path}: missing the time column t_s (or t_ms)")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise CampaignError(f"{path}: column(s) {repeated} given twice")
    if len(names) < 2:
        raise CampaignError(f"{path}: no quantity beside time")
    if len(data) < 2:
        raise CampaignError(f"{path}: fewer than two rows of data")
    table = np.empty((len(data), len(names)))
    for k, (line, row) in enumerate(data):
        if len(row) != len(names):
            raise CampaignError(f"{path}: line {line}: {len(row)} values for {len(names)} columns")
        try:
            table[k] = [float(v) for v in row]
        except ValueError:
            raise CampaignError(f"{path}: line {line}: not a number in {row}") from None
    if not np.all(np.isfinite(table)):
        line = data[int(np.flatnonzero(~np.all(np.isfinite(table), axis=1))[0])][0]
        raise CampaignError(f"{path}: line {line}: a value is not finite")
    table *= np.array([c[1] for c in columns])
    values = dict(zip(names, table.T))
    t = values.pop("t_s")
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        line = data[int(back[0]) + 1][0]
        raise CampaignError(f"{path}: line {line}: time does not increase ({t[back[0]]:g} s, then "
                            f"{t[back[0] + 1]:g} s)")
    if "speed_mps" not in values and {"vx_mps", "vy_mps"} <= values.keys():
        values["speed_mps"] = np.hypot(values["vx_mps"], values["vy_mps"])
    return Series(t, values, path)
