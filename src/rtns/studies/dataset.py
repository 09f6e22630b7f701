"""A study's cases as one xarray Dataset on a ``case`` dimension, and its statistics.

Variables: every input a study varies (named by its dotted path, role "input"), ``failed`` (1: the case has
no results) and ``message`` (why), every summary factor of the flights (role "output", NaN where a case has
none), ``stopped``, ``bar_release_time_s`` on (case, bar) and the ballistic curves ``curve_time``,
``curve_x``, ``curve_y`` on (case, sample), NaN after a case's landing.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import xarray as xr

from rtns.results.files import atomic_write, write_netcdf
from rtns.studies.fields import units

PERCENTILES = (5, 25, 50, 75, 95)
CURVES = {"curve_time": ("time_s", "s", "time of the ballistic curve's sample"),
          "curve_x": ("x_m", "m", "rocket centroid x"), "curve_y": ("y_m", "m", "rocket centroid y (height)")}


def cases_dataset(records: Sequence[Mapping[str, Any]], inputs: Mapping[str, str],
                  attrs: Mapping[str, Any]) -> xr.Dataset:
    """``inputs``: each varied path and how it was varied (a distribution, a list of values), for its
    attributes."""
    ok = [r["status"] == "ok" for r in records]
    data: dict[str, Any] = {}
    for path, how in inputs.items():
        data[path] = ("case", np.array([r["inputs"][path] for r in records], float),
                      {"role": "input", "units": units(path), "varied_as": how})
    data["failed"] = ("case", np.array([not good for good in ok], np.int8),
                      {"long_name": "1: the case has no results (see message)"})
    data["message"] = ("case", np.array([r["message"] for r in records], dtype=object),
                       {"long_name": "why the case failed (empty: it did not)"})
    flown = [r for r in records if r["status"] == "ok"]
    factors = list(dict.fromkeys(key for r in flown for key in r["summary"]))
    for key in factors:
        values = [r["summary"].get(key) if r["status"] == "ok" else None for r in records]
        if key == "stopped":
            data[key] = ("case", np.array([v or "" for v in values], dtype=object),
                         {"role": "output", "long_name": "how the run stopped: landed, at rest, t_end"})
        else:
            data[key] = ("case", np.array([np.nan if v is None else v for v in values], float),
                         {"role": "output", "units": units(key)})
    if flown:
        data["bar_release_time_s"] = (("case", "bar"), _padded([r.get("bar_release_times_s") for r in records]),
                                      {"role": "output", "units": "s", "long_name": "supporting bar released"})
        for name, (key, unit, long_name) in CURVES.items():
            data[name] = (("case", "sample"), _padded([(r.get("curve") or {}).get(key) for r in records]),
                          {"units": unit, "long_name": long_name})
    return xr.Dataset(data, coords={"case": ("case", np.array([r["case"] for r in records], np.int64))},
                      attrs=dict(attrs))


def _padded(rows: Sequence[Sequence[float | None] | None]) -> np.ndarray:
    """Rows of unequal length (or none) as one float array, NaN where a row has no value."""
    width = max((len(row) for row in rows if row), default=0)
    out = np.full((len(rows), width), np.nan)
    for i, row in enumerate(rows):
        for j, value in enumerate(row or []):
            if value is not None:
                out[i, j] = value
    return out


def describe(values: Sequence[float]) -> dict[str, Any]:
    """count, mean, std (n − 1), min, max, span and percentiles of the finite values."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"count": 0}
    stats = {"count": int(v.size), "mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else None,
             "min": float(v.min()), "max": float(v.max()), "span": float(v.max() - v.min())}
    stats.update({f"p{p}": float(np.percentile(v, p)) for p in PERCENTILES})
    return stats


def statistics(ds: xr.Dataset, sampled: np.ndarray, measured: Mapping[str, Sequence[float]] | None = None,
               source: str | None = None, nominal_case: int | None = None) -> dict[str, Any]:
    """Statistics of every input and output over the ``sampled`` cases that did not fail; with ``measured``
    (factor name → flight-test values) the tests' own statistics beside them; with ``nominal_case`` that
    case's outputs (None where it has none)."""
    use = np.asarray(sampled, bool) & (ds.failed.values == 0)
    by_role = {role: [name for name, var in ds.data_vars.items()
                      if var.attrs.get("role") == role and var.dims == ("case",) and var.dtype.kind == "f"]
               for role in ("input", "output")}
    out: dict[str, Any] = {
        "cases": int(ds.sizes["case"]),
        "cases_in_statistics": int(use.sum()),
        "failed_cases": [int(c) for c in ds.case.values[ds.failed.values == 1]],
        "inputs": {name: describe(ds[name].values[use]) for name in by_role["input"]},
        "outputs": {name: describe(ds[name].values[use]) for name in by_role["output"]},
    }
    if nominal_case is not None:
        nominal = ds.sel(case=nominal_case)
        out["nominal"] = {name: (float(nominal[name]) if np.isfinite(nominal[name]) else None)
                          for name in by_role["output"]}
    if measured is not None:
        out["flight_tests"] = {"file": source, "outputs": {name: describe(v) for name, v in measured.items()}}
    return out


def write_statistics(stats: Mapping[str, Any], path: Path) -> Path:
    text = json.dumps(stats, indent=2) + "\n"
    return atomic_write(path, lambda tmp: tmp.write_text(text))


def write_dataset(ds: xr.Dataset, path: Path) -> Path:
    return write_netcdf(ds, path)
