"""Dispersion: how far flights scatter when their inputs scatter (motors, launch angle, wind, masses).

``dispersion(config, distributions, n, seed, out)`` flies ``n`` cases: case 0 is the nominal configuration,
cases 1 … n − 1 draw every distributed field from their own generator (:mod:`rtns.studies.distributions`),
so case k is the same whatever ``n`` and however many workers fly it. Output in ``out``: ``cases.nc``,
``statistics.json`` (over cases 1 … n − 1 that did not fail, the nominal case beside them in ``cases.nc``)
and the figures of :mod:`rtns.plots.studies`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

from rtns.config.loading import ConfigError
from rtns.config.schema import SystemConfig
from rtns.plots.studies import DISPERSION_FILES, SPREAD_FILE, save_dispersion_figures
from rtns.studies import distributions as dists
from rtns.studies.engine import Case
from rtns.studies.fields import nominal_data, number_at
from rtns.studies.flight_tests import read_flight_tests
from rtns.studies.study import StudyResult, run_study


def dispersion_cases(nominal: dict, distributions: list[dists.Distribution], n: int, seed: int) -> list[Case]:
    nominal_inputs = {d.path: float(number_at(nominal, d.path)) for d in distributions}
    return [Case(0, nominal_inputs)] + [Case(k, dists.case_values(distributions, seed, k)) for k in range(1, n)]


def dispersion(config: SystemConfig, distributions: Iterable[dists.Distribution | str], n: int, seed: int,
               out: str | Path, *, workers: int | None = None, scheduler: str | None = None,
               tests: str | Path | None = None, plots: bool = True, progress: bool = False,
               curve_interval_s: float = 0.01) -> StudyResult:
    """Fly a dispersion of ``config`` (see the module's note). ``distributions``: :class:`Distribution`
    objects or ``PATH=KIND:ARGS`` strings. ``workers``: processes of a LocalCluster on this machine (default:
    one per core); ``scheduler``: the address of an existing dask cluster instead. ``tests``: a flight-test
    file (rtns.studies.flight_tests) whose measured spread is set beside the predicted one."""
    if not isinstance(n, int) or n < 2:
        raise ConfigError(f"--n: a dispersion needs at least 2 cases (the nominal one and a draw), got {n}")
    if not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"--seed: a non-negative integer, got {seed}")
    nominal = nominal_data(config)
    checked = dists.checked([d if isinstance(d, dists.Distribution) else dists.parse(d) for d in distributions],
                            nominal)
    measured = read_flight_tests(tests) if tests is not None else None
    attrs = {
        "study": "dispersion",
        "title": f"rtns dispersion: {config.name}, {n} cases",
        "seed": seed,
        "distributions_json": json.dumps({d.path: d.spec for d in checked}),
        "configuration_json": config.model_dump_json(),
        "case_0": "the nominal configuration; cases 1..n-1 drawn with SeedSequence(seed, spawn_key=(case,))",
    }

    def figures(ds, folder: Path) -> list[Path]:
        return save_dispersion_figures(ds, folder, measured)

    return run_study(
        nominal, dispersion_cases(nominal, checked, n, seed), {d.path: d.spec for d in checked}, attrs, out,
        sampled=lambda case: case > 0, nominal_case=0, figures=figures if plots else None,
        plot_files=(*DISPERSION_FILES, SPREAD_FILE), measured=measured,
        tests_source=str(tests) if tests is not None else None, workers=workers, scheduler=scheduler,
        progress=progress, curve_interval_s=curve_interval_s,
    )
