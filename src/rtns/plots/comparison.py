"""Figures of a comparison with flight tests: the ballistic curve with the runs' tracks and landings (the paper's
Figure 15), each tracked quantity against time with the phases marked (Figures 16–19), and the relative error
range of every factor."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.figure import Figure as MplFigure

from rtns.analysis.campaign import Campaign
from rtns.analysis.compare import SERIES_VARIABLES, RunOutput
from rtns.plots.figures import ROCKET_COLOUR, save_png, draw_ballistic
from rtns.plots.report import Figure

QUANTITY_LABELS = {
    "x_m": "x (m)",
    "y_m": "y (m)",
    "speed_mps": "resultant speed (m/s)",
    "vx_mps": "v_x (m/s)",
    "vy_mps": "v_y (m/s)",
    "pitch_deg": "pitch θ (°)",
}
RUN_STYLE = {"linewidth": 0.9, "alpha": 0.8}


def ballistic_overlay(run: RunOutput, campaign: Campaign) -> MplFigure:
    fig = MplFigure(figsize=(9, 4.8), layout="constrained")
    ax = fig.add_subplot()
    landings = campaign.factors.get("range_m", {})
    apexes = campaign.factors.get("apex_m", {})
    draw_ballistic(ax, run.dataset, run.summary, run.summary.get("name", "simulation"),
                   {"range_Xmax_m": list(landings.values()), "apex_Ymax_m": list(apexes.values())})
    for name, series in campaign.series.items():
        if {"x_m", "y_m"} <= series.values.keys():
            ax.plot(series.values["x_m"], series.values["y_m"], label=f"run {name}", **RUN_STYLE)
    ax.legend(fontsize="small")
    return fig


def quantity_overlay(run: RunOutput, campaign: Campaign, quantity: str, bounds: list) -> MplFigure:
    """One quantity against time: the simulation, every run that tracked it, the phase bounds."""
    fig = MplFigure(figsize=(9, 4.2), layout="constrained")
    ax = fig.add_subplot()
    ds = run.dataset
    ax.plot(ds.time, ds[SERIES_VARIABLES[quantity]], color=ROCKET_COLOUR, linewidth=1.6, label="simulation")
    for name, series in campaign.series.items():
        if quantity in series.values:
            ax.plot(series.t_s, series.values[quantity], label=f"run {name}", **RUN_STYLE)
    for k, bound in enumerate(b for b in bounds if b is not None):
        ax.axvline(bound, color="0.4", linestyle=":", linewidth=0.9, label="phase bounds" if k == 0 else None)
    label = QUANTITY_LABELS[quantity]
    name = label.split(" (")[0]
    ax.set(xlabel="time (s)", ylabel=label,
           title=f"{name[0].upper()}{name[1:]} of the rocket centroid: simulation and flight tests")
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize="small", ncol=2)
    return fig


def factor_errors(comparison: dict[str, Any]) -> MplFigure:
    """Each factor's relative error range over the runs (simulation − run, over the run's value), and the
    reference model's error range over the runs' mean where the campaign gives one."""
    rows = [(name, r) for name, r in comparison["factors"].items() if r["relative_error_min"] is not None]
    fig = MplFigure(figsize=(9, 0.9 + 0.45 * max(len(rows), 1)), layout="constrained")
    ax = fig.add_subplot()
    reference_label = "reference model (over the runs' mean)"
    for k, (name, r) in enumerate(rows):
        lo, hi = 100 * r["relative_error_min"], 100 * r["relative_error_max"]
        ax.plot([lo, hi], [k, k], color=ROCKET_COLOUR, linewidth=6, solid_capstyle="butt",
                label="this simulation" if k == 0 else None)
        ax.plot([lo, hi], [k, k], "|", color="k", markersize=10)
        if "reference_error_min" in r and r["mean"]:
            ref = [100 * r[f"reference_error_{e}"] / abs(r["mean"]) for e in ("min", "max")]
            ax.plot(ref, [k + 0.25, k + 0.25], color="tab:gray", linewidth=3, label=reference_label)
            reference_label = None
    ax.axvline(0.0, color="0.3", linewidth=0.8)
    ax.set_yticks(range(len(rows)), [name for name, _ in rows])
    ax.invert_yaxis()
    ax.set(xlabel="relative error, simulation − run (%)", title="Error range against the flight tests")
    ax.grid(True, axis="x", alpha=0.4)
    if rows:
        ax.legend(fontsize="small")
    return fig


def save_comparison_figures(comparison: dict[str, Any], run: RunOutput, campaign: Campaign,
                            out_dir: Path) -> list[Figure]:
    """Write the comparison's PNGs; returns them with their captions, in the report's order."""
    bounds = comparison["phase_averages"]["bounds_s"]
    made = [("compare_ballistic", ballistic_overlay(run, campaign),
             "Ballistic curve: simulation, runs' tracks, landings and the band of the runs' apexes"),
            ("compare_factors", factor_errors(comparison), "Relative error range of each factor over the runs")]
    tracked = {q for series in campaign.series.values() for q in series.values}
    for quantity in QUANTITY_LABELS:
        if quantity in tracked:
            made.append((f"compare_{quantity.rsplit('_', 1)[0]}", quantity_overlay(run, campaign, quantity, bounds),
                         f"{QUANTITY_LABELS[quantity]} against time, phases marked"))
    return [Figure(save_png(fig, out_dir / f"{name}.png"), caption) for name, fig, caption in made]
