"""What a dispersion and a sweep share: run the cases, gather them into ``cases.nc``, write the statistics and
the figures, and return it all as one :class:`StudyResult`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
import xarray as xr

import rtns
from rtns.studies.dataset import cases_dataset, statistics, write_dataset, write_statistics
from rtns.studies.engine import Case, run_cases

CASES_FILE = "cases.nc"
STATISTICS_FILE = "statistics.json"


@dataclass
class StudyResult:
    dataset: xr.Dataset  # the cases (rtns.studies.dataset)
    statistics: dict[str, Any]
    written: list[Path] = field(default_factory=list)

    @property
    def failed(self) -> list[int]:
        return self.statistics["failed_cases"]


def run_study(nominal: Mapping[str, Any], cases: list[Case], inputs: Mapping[str, str], attrs: Mapping[str, Any],
              out: str | Path, *, sampled: Callable[[np.ndarray], np.ndarray], nominal_case: int | None = None,
              figures: Callable[[xr.Dataset, Path], list[Path]] | None, plot_files: tuple[str, ...],
              measured: Mapping[str, list[float]] | None = None, tests_source: str | None = None,
              workers: int | None = None, scheduler: str | None = None, progress: bool = False,
              curve_interval_s: float = 0.01) -> StudyResult:
    """``sampled(case numbers)``: the cases the statistics are taken over, ``nominal_case`` the one whose
    outputs they list beside them (a dispersion's case 0); ``figures(dataset, out)`` writes
    the figures (None: none); ``plot_files`` are the names it writes, cleared with the other outputs first
    so that an interrupted run leaves no earlier run's files looking like its own."""
    out = Path(out)
    for stale in (CASES_FILE, STATISTICS_FILE, *plot_files):
        (out / stale).unlink(missing_ok=True)
    records = run_cases(nominal, cases, out, workers=workers, scheduler=scheduler, progress=progress,
                        curve_interval_s=curve_interval_s, label=attrs["study"])
    attrs = {**attrs, "rtns_version": rtns.__version__, "curve_interval_s": curve_interval_s,
             "conventions": "SI units; angles in degrees only in *_deg names; inputs named by their dotted path"}
    ds = cases_dataset(records, inputs, attrs)
    stats = statistics(ds, sampled(ds.case.values), measured, tests_source, nominal_case)
    written = [write_dataset(ds, out / CASES_FILE), write_statistics(stats, out / STATISTICS_FILE)]
    if figures is not None:
        written += figures(ds, out)
    return StudyResult(ds, stats, written)
