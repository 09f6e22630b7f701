"""How far is a simulation from a flight-test campaign? For every factor the campaign gives and every phase
average: the simulation, each run, their mean, min and max, and the error against each run (simulation − run,
absolute and relative to the run's value) with its range, as the paper reports it (Table 2, Tables 8–11);
where runs have tracked time series, the Pearson correlation between simulation and each run per phase
(Tables 3–6).

``compare(summary, dataset, campaign)`` works on what ``rtns simulate`` wrote (``load_run``) or on a fresh
``Result`` (``result.summary(), result.dataset``); ``write_comparison`` writes comparison.json, .md, .csv,
the overlay figures and report.html.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import xarray as xr

from rtns.analysis.campaign import ALL_RUNS, FACTORS, Campaign
from rtns.config.loading import ConfigError
from rtns.results.files import atomic_write
from rtns.results.phases import PHASE_QUANTITIES, phase_averages

# campaign series name -> simulation dataset variable, for overlays
SERIES_VARIABLES = {"x_m": "rocket_x", "y_m": "rocket_y", **PHASE_QUANTITIES}
PHASE_LABELS = {"speed_mps": ("resultant speed", "m/s"), "vx_mps": ("v_x", "m/s"), "vy_mps": ("v_y", "m/s"),
                "pitch_deg": ("pitch", "°")}
STAT_KEYS = ("mean", "min", "max", "error_min", "error_max", "relative_error_min", "relative_error_max")


@dataclass(frozen=True)
class RunOutput:
    """What ``rtns simulate --out DIR`` wrote: the summary and the time histories (with the configuration)."""

    summary: dict[str, Any]
    dataset: xr.Dataset
    run_dir: Path | None = None

    @property
    def configuration(self) -> dict[str, Any]:
        return json.loads(self.dataset.attrs["configuration_json"])

    def animation(self) -> Path | None:
        path = None if self.run_dir is None else self.run_dir / "deployment.gif"
        return path if path is not None and path.is_file() else None


def load_run(run_dir: str | Path) -> RunOutput:
    """Read summary.json and result.nc from a run's folder; a missing or unreadable file is a ConfigError."""
    run_dir = Path(run_dir)
    summary_path, result_path = run_dir / "summary.json", run_dir / "result.nc"
    for path in (summary_path, result_path):
        if not path.is_file():
            raise ConfigError(f"{run_dir}: no {path.name} (write it with rtns simulate --out {run_dir})")
    try:
        summary = json.loads(summary_path.read_text())
        with xr.open_dataset(result_path) as ds:
            dataset = ds.load()
    except (json.JSONDecodeError, OSError, ValueError) as err:
        raise ConfigError(f"{run_dir}: cannot read the run's files: {err}") from None
    if "rocket_x" not in dataset or "configuration_json" not in dataset.attrs:
        raise ConfigError(f"{result_path}: not a rocket flight written by rtns simulate")
    return RunOutput(summary, dataset, run_dir)


# --- statistics ------------------------------------------------------------------------------------------------


def factor_statistics(simulation: float | None, runs: dict[str, float]) -> dict[str, Any]:
    """The simulation against the runs' values: their mean, min and max; each run's error (simulation − run)
    and relative error (over |run|, None for a run of 0) and the ranges of both."""
    values = list(runs.values())
    out: dict[str, Any] = {"simulation": simulation, "runs": dict(runs)}
    out["mean"] = float(np.mean(values)) if values else None
    out["min"] = min(values) if values else None
    out["max"] = max(values) if values else None
    errors = {run: simulation - v for run, v in runs.items()} if simulation is not None else {}
    relative = {run: errors[run] / abs(v) for run, v in runs.items() if run in errors and v != 0}
    out["errors"] = errors
    out["relative_errors"] = relative
    out["error_min"] = min(errors.values()) if errors else None
    out["error_max"] = max(errors.values()) if errors else None
    out["relative_error_min"] = min(relative.values()) if relative else None
    out["relative_error_max"] = max(relative.values()) if relative else None
    return out


def pearson(t_test: np.ndarray, test: np.ndarray, t_sim: np.ndarray, sim: np.ndarray, start: float,
            end: float) -> float | None:
    """Pearson's r between a run's samples in [start, end] and the simulation at the same times (linear
    between its samples). None unless both cover the phase, three samples fall in it and neither is constant."""
    if not (t_sim[0] <= start and end <= t_sim[-1] and t_test[0] <= start and end <= t_test[-1]):
        return None
    inside = (t_test >= start) & (t_test <= end)
    a, b = test[inside], np.interp(t_test[inside], t_sim, sim)
    if a.size < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return None
    return float(np.corrcoef(a, b)[0, 1])


# --- the comparison --------------------------------------------------------------------------------------------


def phase_bounds(summary: dict[str, Any], campaign: Campaign, bounds_s: Sequence[float] | None) -> list:
    """The bounds given, else the campaign's own phases, else the simulation's 0–t1–t2–t3."""
    if bounds_s is not None:
        bounds = [float(b) for b in bounds_s]
        if len(bounds) < 2 or any(b <= a for a, b in zip(bounds, bounds[1:])):
            raise ConfigError(f"phase bounds must be two or more increasing times in s (got {bounds})")
        return bounds
    return campaign.phase_bounds() or [0.0, summary.get("first_unit_out_s"), summary.get("burnout_s"),
                                       summary.get("retaining_rope_taut_s")]


def _simulation_series(dataset: xr.Dataset) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    return dataset.time.values, {name: dataset[var].values for name, var in SERIES_VARIABLES.items()}


def _run_phase_averages(campaign: Campaign, bounds: list) -> dict[str, dict[str, list]]:
    """quantity -> run -> its averages per phase: measured (when the file's bounds are these) or from its
    tracked series."""
    out: dict[str, dict[str, list]] = {q: {} for q in PHASE_QUANTITIES}
    for run, series in campaign.series.items():
        averaged = phase_averages(series.t_s, {q: v for q, v in series.values.items() if q in PHASE_QUANTITIES},
                                  bounds)
        for quantity in PHASE_QUANTITIES:
            if quantity in averaged:
                out[quantity][run] = averaged[quantity]
    measured = campaign.phase_averages
    if measured is not None and list(measured.bounds_s) == bounds:
        for quantity in PHASE_QUANTITIES:
            out[quantity].update(getattr(measured, quantity))
    return out


def compare(summary: dict[str, Any], dataset: xr.Dataset, campaign: Campaign,
            bounds_s: Sequence[float] | None = None) -> dict[str, Any]:
    """Every number of the comparison, JSON-ready (comparison.json)."""
    factors = {}
    for name, runs in campaign.factors.items():
        row = {"label": FACTORS[name][0], "unit": FACTORS[name][1], **factor_statistics(summary.get(name), runs)}
        if name in campaign.reference_errors:
            row["reference_error_min"], row["reference_error_max"] = campaign.reference_errors[name]
        factors[name] = row
    bounds = phase_bounds(summary, campaign, bounds_s)
    t_sim, sim = _simulation_series(dataset)
    simulated = phase_averages(t_sim, {q: sim[q] for q in PHASE_QUANTITIES}, bounds)
    measured = _run_phase_averages(campaign, bounds)
    phases: dict[str, Any] = {"bounds_s": bounds}
    for quantity in PHASE_QUANTITIES:
        rows = []
        for k in range(len(bounds) - 1):
            runs = {run: v[k] for run, v in measured[quantity].items() if v[k] is not None}
            rows.append(factor_statistics(simulated[quantity][k], runs))
        phases[quantity] = rows
    correlations: dict[str, Any] = {"bounds_s": bounds}
    for quantity in PHASE_QUANTITIES:
        per_run = {}
        for run, series in campaign.series.items():
            if quantity in series.values:
                per_run[run] = [None if a is None or b is None else
                                pearson(series.t_s, series.values[quantity], t_sim, sim[quantity], a, b)
                                for a, b in zip(bounds[:-1], bounds[1:])]
        correlations[quantity] = per_run
    return {
        "simulation": {"name": summary.get("name"), "stopped": summary.get("stopped")},
        "campaign": {"name": campaign.name, "file": str(campaign.path) if campaign.path else None,
                     "runs": campaign.runs, "series": sorted(campaign.series)},
        "factors": factors,
        "phase_averages": phases,
        "correlations": correlations,
    }


# --- tables ----------------------------------------------------------------------------------------------------


STAT_HEADERS = ["mean", "min", "max", "error min", "error max", "rel. error min", "rel. error max"]


def tables(comparison: dict[str, Any]):
    """The comparison's tables, for comparison.md and report.html alike (rtns.plots.report); each number's
    cell names its place in comparison.json (data-key)."""
    from rtns.plots.report import Cell, Table, phase_name

    runs = comparison["campaign"]["runs"]
    factor_runs = runs + [ALL_RUNS] * any(ALL_RUNS in r["runs"] for r in comparison["factors"].values())

    def row(label, unit, stats, key, runs=runs):
        cells = [Cell(label, "text"), Cell(unit, "text"), Cell(stats["simulation"], key=f"{key}.simulation")]
        cells += [Cell(stats["runs"].get(run), key=f"{key}.runs.{run}" if run in stats["runs"] else "")
                  for run in runs]
        cells += [Cell(stats[s], "percent" if s.startswith("relative") else "number", key=f"{key}.{s}")
                  for s in STAT_KEYS]
        return cells

    factor_rows = [row(f"{r['label']} ({name})", r["unit"], r, f"factors.{name}", factor_runs)
                   for name, r in comparison["factors"].items()]
    out = [Table("Factors", ["factor", "unit", "simulation", *factor_runs, *STAT_HEADERS], factor_rows,
                 "error = simulation − run; relative error over the run's value")]
    reference = {name: r for name, r in comparison["factors"].items() if "reference_error_min" in r}
    if reference:
        out.append(Table(
            "Error ranges beside the reference model's", ["factor", "unit", "error min", "error max",
                                                          "reference error min", "reference error max"],
            [[Cell(name, "text"), Cell(r["unit"], "text"), Cell(r["error_min"], key=f"factors.{name}.error_min"),
              Cell(r["error_max"], key=f"factors.{name}.error_max"),
              Cell(r["reference_error_min"], key=f"factors.{name}.reference_error_min"),
              Cell(r["reference_error_max"], key=f"factors.{name}.reference_error_max")]
             for name, r in reference.items()],
            "the reference model's range as the campaign file gives it (the paper's model)"))
    phases = comparison["phase_averages"]
    bounds = phases["bounds_s"]
    for quantity, (label, unit) in PHASE_LABELS.items():
        rows = [row(phase_name(bounds, k), unit, stats, f"phase_averages.{quantity}.{k}")
                for k, stats in enumerate(phases[quantity])]
        out.append(Table(f"Phase averages: {label}", ["phase", "unit", "simulation", *runs, *STAT_HEADERS], rows,
                         "time averages over each phase; a run's from its tracked series or as the file gives them"))
    correlations = comparison["correlations"]
    corr_rows = []
    for quantity, (label, _) in PHASE_LABELS.items():
        for run, values in correlations[quantity].items():
            corr_rows.append([Cell(label, "text"), Cell(run, "text")]
                             + [Cell(v, key=f"correlations.{quantity}.{run}.{k}") for k, v in enumerate(values)])
    if corr_rows:
        out.append(Table("Pearson correlation, simulation against each run",
                         ["quantity", "run", *(phase_name(bounds, k) for k in range(len(bounds) - 1))],
                         corr_rows, "over each run's samples in the phase, the simulation interpolated to them"))
    return out


def csv_text(comparison: dict[str, Any]) -> str:
    """One row per factor and per phase average: the numbers at full precision."""
    runs = comparison["campaign"]["runs"]
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["quantity", "unit", "phase_start_s", "phase_end_s", "simulation", *runs, ALL_RUNS,
                     *STAT_KEYS])
    number = (lambda v: "" if v is None else repr(float(v)))

    def write(name, unit, start, end, stats):
        writer.writerow([name, unit, number(start), number(end), number(stats["simulation"]),
                         *(number(stats["runs"].get(run)) for run in [*runs, ALL_RUNS]),
                         *(number(stats[s]) for s in STAT_KEYS)])

    for name, stats in comparison["factors"].items():
        write(name, stats["unit"], None, None, stats)
    bounds = comparison["phase_averages"]["bounds_s"]
    for quantity, (_, unit) in PHASE_LABELS.items():
        for k, stats in enumerate(comparison["phase_averages"][quantity]):
            write(quantity, unit, bounds[k], bounds[k + 1], stats)
    return buffer.getvalue()


# --- files -----------------------------------------------------------------------------------------------------


def write_comparison(comparison: dict[str, Any], run: RunOutput, campaign: Campaign,
                     out_dir: str | Path) -> list[Path]:
    """comparison.json, comparison.md, comparison.csv, the overlay figures and report.html in ``out_dir``."""
    from rtns.plots.comparison import save_comparison_figures
    from rtns.plots.report import Page, write_page

    out_dir = Path(out_dir)
    text = json.dumps(comparison, indent=2, allow_nan=False) + "\n"
    written = [atomic_write(out_dir / "comparison.json", lambda tmp: tmp.write_text(text))]
    table_csv = csv_text(comparison)
    written.append(atomic_write(out_dir / "comparison.csv", lambda tmp: tmp.write_text(table_csv)))
    figures = save_comparison_figures(comparison, run, campaign, out_dir)
    page = Page(
        title=f"{comparison['simulation']['name']} against {campaign.name}",
        facts=[("simulation", f"{comparison['simulation']['name']} ({comparison['simulation']['stopped']})"
                + (f", {run.run_dir}" if run.run_dir else "")),
               ("flight tests", f"{campaign.name}: {', '.join(campaign.runs)}"
                + (f" ({campaign.path})" if campaign.path else "")),
               ("tracked series", ", ".join(sorted(campaign.series)) or "none")],
        tables=tables(comparison), figures=figures, animation=run.animation(),
        configuration_toml=_configuration_toml(run.configuration),
    )
    written += write_page(page, out_dir / "report.html", out_dir / "comparison.md")
    return written + [f.path for f in figures]


def _configuration_toml(configuration: dict[str, Any]) -> str:
    from rtns.config.loading import validate
    from rtns.config.writing import to_toml

    return to_toml(validate(configuration))
