"""Figures of a study's ``cases.nc`` (rtns.studies.dataset): the landing footprint, histograms of the key
factors and the envelope of the ballistic curves of a dispersion, each beside the flight tests when given;
the outputs of a sweep against each parameter.

Cases that failed are left out; case 0 of a dispersion (the nominal configuration) is drawn on its own.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse

from rtns.config.loading import ConfigError
from rtns.plots.figures import ROCKET_COLOUR, save_png

DISPERSION_FILES = ("landing_footprint.png", "histograms.png", "ballistic_envelope.png")
SPREAD_FILE = "spread.png"  # with flight tests only
KEY_FACTORS = ("flight_time_s", "range_m", "apex_m", "first_bar_release_s", "max_wire_rope_tension_N",
               "max_wire_rope_tension_time_s")
LABELS = {
    "flight_time_s": "flight time (s)",
    "range_m": "range (m)",
    "apex_m": "apex (m)",
    "first_bar_release_s": "first bar released (s)",
    "max_wire_rope_tension_N": "peak wire-rope tension (N)",
    "max_wire_rope_tension_time_s": "time of the peak wire-rope tension (s)",
}
NOMINAL_COLOUR = "tab:red"
CASE_COLOUR = "tab:blue"
TEST_COLOUR = "black"
CHI2_2DOF_95 = 5.991  # the 95 % quantile of χ² with 2 degrees of freedom: the 95 % ellipse of a 2-D normal
ENVELOPE_BINS = 150

Measured = Mapping[str, Sequence[float]] | None


def _label(name: str) -> str:
    return LABELS.get(name, name)


def _flown(ds: xr.Dataset) -> np.ndarray:
    return ds.failed.values == 0


def _parts(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the drawn cases (flown, not the nominal one) and of the nominal case (dispersions only)."""
    flown = _flown(ds)
    nominal = (ds.case.values == 0) & flown if ds.attrs.get("study") == "dispersion" else np.zeros_like(flown)
    return flown & ~nominal, nominal


def landing_footprint(ds: xr.Dataset, measured: Measured = None) -> Figure:
    """Range against flight time of every case that landed, the 95 % ellipse of the drawn ones, the nominal
    case and the flight tests."""
    fig = Figure(figsize=(7, 5), layout="constrained")
    ax = fig.add_subplot()
    drawn, nominal = _parts(ds)
    x, y = ds.range_m.values if "range_m" in ds else None, ds.flight_time_s.values if "flight_time_s" in ds else None
    if x is None or y is None or not np.any(np.isfinite(x)):
        ax.text(0.5, 0.5, "no case landed", ha="center", va="center", transform=ax.transAxes)
    else:
        ax.plot(x[drawn], y[drawn], "o", color=CASE_COLOUR, alpha=0.6, markersize=4,
                label=f"cases ({np.isfinite(x[drawn]).sum()} landed)")
        ax.plot(x[nominal], y[nominal], "*", color=NOMINAL_COLOUR, markersize=12, label="nominal")
        _ellipse(ax, x[drawn], y[drawn])
    if measured and "range_m" in measured and "flight_time_s" in measured:
        ax.plot(measured["range_m"], measured["flight_time_s"], "x", color=TEST_COLOUR, markersize=8,
                label="flight tests")
    ax.set(xlabel="landing point: range (m)", ylabel="flight time (s)",
           title=f"Landing footprint — {ds.sizes['case']} cases")
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize="small")
    return fig


def _ellipse(ax, x: np.ndarray, y: np.ndarray) -> None:
    keep = np.isfinite(x) & np.isfinite(y)
    if keep.sum() < 3:
        return
    cov = np.cov(x[keep], y[keep])
    values, vectors = np.linalg.eigh(cov)
    if values[0] <= 0:
        return
    angle = np.degrees(np.arctan2(vectors[1, 1], vectors[0, 1]))
    width, height = 2 * np.sqrt(CHI2_2DOF_95 * values[::-1])
    ax.add_patch(Ellipse((x[keep].mean(), y[keep].mean()), width, height, angle=angle, fill=False,
                         color=CASE_COLOUR, linestyle="--", label="95 % ellipse of the cases"))


def factor_histograms(ds: xr.Dataset, measured: Measured = None, factors: Sequence[str] = KEY_FACTORS) -> Figure:
    """One histogram per factor over the drawn cases, the nominal value, and the flight tests' values with
    their span."""
    present = [f for f in factors if f in ds and np.any(np.isfinite(ds[f].values[_flown(ds)]))]
    columns = 3
    rows = max(1, -(-len(present) // columns))
    fig = Figure(figsize=(4.2 * columns, 3.2 * rows), layout="constrained")
    drawn, nominal = _parts(ds)
    for k, name in enumerate(present):
        ax = fig.add_subplot(rows, columns, k + 1)
        values = ds[name].values[drawn]
        values = values[np.isfinite(values)]
        if values.size:
            ax.hist(values, bins=np.histogram_bin_edges(values, bins="auto"), color=CASE_COLOUR, alpha=0.7,
                    label="cases")
        for value in ds[name].values[nominal]:
            ax.axvline(value, color=NOMINAL_COLOUR, linewidth=1.5, label="nominal")
        tests = (measured or {}).get(name)
        if tests:
            ax.axvspan(min(tests), max(tests), color=TEST_COLOUR, alpha=0.12, label="flight tests' span")
            ax.plot(tests, np.zeros(len(tests)), "|", color=TEST_COLOUR, markersize=14, label="flight tests")
        spread = f"{values.mean():.4g} ± {values.std(ddof=1):.2g}" if values.size > 1 else ""
        ax.set(xlabel=_label(name), ylabel="cases", title=spread)
        ax.grid(True, alpha=0.4)
        if k == 0:
            ax.legend(fontsize="x-small")
    fig.suptitle(f"Key factors over {int(drawn.sum())} drawn cases (mean ± std)")
    return fig


def spread_against_tests(ds: xr.Dataset, measured: Mapping[str, Sequence[float]]) -> Figure:
    """The predicted spread beside the measured one: each factor's deviations from its own mean, over the
    drawn cases and over the flight tests (the means are written below: the model's may be far off)."""
    drawn, _ = _parts(ds)
    names = [f for f in KEY_FACTORS if f in measured and f in ds and np.any(np.isfinite(ds[f].values[drawn]))]
    fig = Figure(figsize=(3.2 * max(1, len(names)), 4.0), layout="constrained")
    for k, name in enumerate(names):
        ax = fig.add_subplot(1, len(names), k + 1)
        cases = ds[name].values[drawn]
        cases = cases[np.isfinite(cases)]
        tests = np.asarray(measured[name], float)
        parts = ax.boxplot([cases - cases.mean(), tests - tests.mean()], whis=(0, 100), widths=0.5,
                           patch_artist=True)
        for patch, colour in zip(parts["boxes"], (CASE_COLOUR, "0.6")):
            patch.set_facecolor(colour)
            patch.set_alpha(0.6)
        ax.set_xticks([1, 2], [f"cases\n{cases.mean():.4g}", f"tests\n{tests.mean():.4g}"])
        ax.set(ylabel=f"{_label(name)}: from the mean",
               title=f"span: cases {np.ptp(cases):.3g}\ntests {np.ptp(tests):.3g}")
        ax.grid(True, axis="y", alpha=0.4)
    fig.suptitle("Predicted and measured spread (whiskers: min to max; below each box: its mean)")
    return fig


def ballistic_envelope(ds: xr.Dataset, measured: Measured = None) -> Figure:
    """Every case's ballistic curve, the band they sweep (highest and lowest point in each slice of range),
    the nominal curve; the flight tests' landings and the band of their apexes."""
    fig = Figure(figsize=(9, 4.5), layout="constrained")
    ax = fig.add_subplot()
    drawn, nominal = _parts(ds)
    if "curve_x" in ds:
        x, y = ds.curve_x.values, ds.curve_y.values
        for i in np.nonzero(drawn)[0]:
            ax.plot(x[i], y[i], color="0.55", linewidth=0.5, alpha=0.5)
        centres, low, high = _envelope(x[drawn | nominal], y[drawn | nominal])
        ax.fill_between(centres, low, high, color=CASE_COLOUR, alpha=0.2, label="envelope of the cases")
        for i in np.nonzero(nominal)[0]:
            ax.plot(x[i], y[i], color=ROCKET_COLOUR, linewidth=1.8, label="nominal")
    if measured:
        if "range_m" in measured:
            ax.plot(measured["range_m"], np.zeros(len(measured["range_m"])), "x", color=TEST_COLOUR,
                    label="flight tests: landing")
        if "apex_m" in measured:
            ax.axhspan(min(measured["apex_m"]), max(measured["apex_m"]), color=NOMINAL_COLOUR, alpha=0.12,
                       label="flight tests: apex range")
    ax.axhline(0.0, color="0.3", linewidth=0.8)
    ax.set(xlabel="x (m)", ylabel="y (m)",
           title=f"Ballistic curves of the rocket centroid — {ds.sizes['case']} cases")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize="small")
    return fig


def _envelope(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lowest and highest height in each of ENVELOPE_BINS slices of x, over every curve's samples: a curve
    need not be monotonic in x."""
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    edges = np.linspace(x.min(), x.max(), ENVELOPE_BINS + 1)
    slot = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, ENVELOPE_BINS - 1)
    low, high = np.full(ENVELOPE_BINS, np.inf), np.full(ENVELOPE_BINS, -np.inf)
    np.minimum.at(low, slot, y)
    np.maximum.at(high, slot, y)
    filled = np.isfinite(low)
    return 0.5 * (edges[:-1] + edges[1:])[filled], low[filled], high[filled]


def outputs_against_parameters(ds: xr.Dataset, parameters: Sequence[str], output: str) -> Figure:
    """One panel per parameter: the output of every case against it; on a full-factorial grid, a line
    through the cases that share the other parameters' values."""
    fig = Figure(figsize=(4.5 * len(parameters), 3.6), layout="constrained")
    flown = _flown(ds)
    factorial = ds.attrs.get("design") == "factorial"
    for k, path in enumerate(parameters):
        ax = fig.add_subplot(1, len(parameters), k + 1)
        x, y = ds[path].values, ds[output].values
        others = [p for p in parameters if p != path]
        if factorial:
            groups = {tuple(ds[p].values[i] for p in others) for i in np.nonzero(flown)[0]}
            for group in sorted(groups):
                member = flown & np.all([ds[p].values == v for p, v in zip(others, group)], axis=0)
                order = np.argsort(x[member])
                label = ", ".join(f"{'.'.join(p.split('.')[-2:])}={v:g}" for p, v in zip(others, group)) or None
                ax.plot(x[member][order], y[member][order], "o-", markersize=4, label=label)
            if others and len(groups) <= 8:
                ax.legend(fontsize="x-small")
        else:
            ax.plot(x[flown], y[flown], "o", color=CASE_COLOUR, markersize=4)
        ax.set(xlabel=f"{path} ({ds[path].attrs.get('units', '1')})", ylabel=_label(output))
        ax.grid(True, alpha=0.4)
    fig.suptitle(f"{_label(output)} — {int(flown.sum())} cases")
    return fig


def save_dispersion_figures(ds: xr.Dataset, out: str | Path, measured: Measured = None) -> list[Path]:
    out = Path(out)
    builders = (landing_footprint, factor_histograms, ballistic_envelope)
    written = [save_png(build(ds, measured), out / name) for name, build in zip(DISPERSION_FILES, builders)]
    if measured:
        written.append(save_png(spread_against_tests(ds, measured), out / SPREAD_FILE))
    return written


def sweep_files(outputs: Sequence[str]) -> tuple[str, ...]:
    return tuple(f"sweep_{output}.png" for output in outputs)


def save_sweep_figures(ds: xr.Dataset, out: str | Path, parameters: Sequence[str],
                       outputs: Sequence[str]) -> list[Path]:
    """``sweep_OUTPUT.png`` for each output; an output the cases lack is an error naming those they have."""
    have = [name for name, var in ds.data_vars.items()
            if var.attrs.get("role") == "output" and var.dtype.kind == "f" and var.dims == ("case",)]
    missing = [o for o in outputs if o not in have]
    if missing:
        raise ConfigError(f"--plot {', '.join(missing)}: not an output of these cases (they have: {', '.join(have)}); "
                          "the cases are kept: rerun with other --plot names to draw them")
    out = Path(out)
    return [save_png(outputs_against_parameters(ds, parameters, output), out / name)
            for output, name in zip(outputs, sweep_files(outputs))]
