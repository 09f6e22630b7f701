"""Design studies: outputs against chosen fields, over a full-factorial grid or a Latin hypercube.

A parameter names a field by its dotted path and what it takes:

* ``PATH=V1,V2,...``: these values; ``PATH=LO:HI:COUNT``: COUNT values evenly spaced from LO to HI (both
  for a full-factorial design: every combination, the first parameter varying slowest);
* ``PATH=LO:HI``: bounds, for a Latin hypercube of ``n`` cases (scipy.stats.qmc.LatinHypercube, its
  generator seeded from ``SeedSequence(seed)``), each parameter's range cut into n strata, one case in each.

Every case is a design point (there is no nominal case); they run on the engine of the dispersions and
gather into the same ``cases.nc`` layout, with figures of each chosen output against each parameter.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
from scipy.stats import qmc

from rtns.config.loading import ConfigError
from rtns.config.schema import SystemConfig
from rtns.plots.studies import save_sweep_figures, sweep_files
from rtns.studies.engine import Case
from rtns.studies.fields import check_varied, nominal_data
from rtns.studies.study import StudyResult, run_study

DESIGNS = ("factorial", "lhs")
DEFAULT_OUTPUTS = ("flight_time_s", "range_m", "apex_m", "max_wire_rope_tension_N", "max_wire_rope_tension_time_s")


@dataclass(frozen=True)
class Parameter:
    path: str
    spec: str  # as given after "="
    values: tuple[float, ...] | None = None  # factorial
    bounds: tuple[float, float] | None = None  # Latin hypercube


def parse_parameter(text: str) -> Parameter:
    """``PATH=V1,V2,...``, ``PATH=LO:HI:COUNT`` or ``PATH=LO:HI``, as given to ``--vary``."""
    where = f"--vary {text!r}"
    if "=" not in text:
        raise ConfigError(f"{where}: expected PATH=V1,V2,... or PATH=LO:HI:COUNT or PATH=LO:HI")
    path, spec = (part.strip() for part in text.split("=", 1))
    if not path or not all(path.split(".")):
        raise ConfigError(f"{where}: empty name in the dotted path {path!r}")
    parts = spec.split(":") if ":" in spec else spec.split(",")
    try:
        numbers = [float(part) for part in parts]
    except ValueError:
        raise ConfigError(f"{where}: the values must be numbers, got {spec!r}") from None
    if not all(math.isfinite(v) for v in numbers):
        raise ConfigError(f"{where}: every value must be a finite number")
    if ":" not in spec:
        if len(set(numbers)) != len(numbers):
            raise ConfigError(f"{where}: a value is given twice")
        return Parameter(path, spec, values=tuple(numbers))
    if len(numbers) not in (2, 3):
        raise ConfigError(f"{where}: expected LO:HI (Latin hypercube) or LO:HI:COUNT (grid), got {spec!r}")
    lo, hi = numbers[:2]
    if not lo < hi:
        raise ConfigError(f"{where}: the lower bound {lo:g} must be below the upper bound {hi:g}")
    if len(numbers) == 2:
        return Parameter(path, spec, bounds=(lo, hi))
    count = numbers[2]
    if not count.is_integer() or count < 2:
        raise ConfigError(f"{where}: COUNT must be a whole number of at least 2, got {count:g}")
    return Parameter(path, spec, values=tuple(np.linspace(lo, hi, int(count)).tolist()))


def design_cases(parameters: Sequence[Parameter], design: str, n: int | None, seed: int) -> list[Case]:
    paths = [p.path for p in parameters]
    if design == "factorial":
        points = itertools.product(*(p.values for p in parameters))
    else:
        sampler = qmc.LatinHypercube(d=len(parameters), rng=np.random.default_rng(np.random.SeedSequence(seed)))
        lo, hi = np.array([p.bounds for p in parameters]).T
        points = qmc.scale(sampler.random(n), lo, hi).tolist()
    return [Case(k, dict(zip(paths, map(float, point)))) for k, point in enumerate(points)]


def _checked(parameters: Iterable[Parameter], nominal: dict, design: str, n: int | None) -> list[Parameter]:
    if design not in DESIGNS:
        raise ConfigError(f"--design: one of {', '.join(DESIGNS)}, got {design!r}")
    found, varied = list(parameters), set()
    for p in found:
        where = f"--vary {p.path}={p.spec}"
        if design == "factorial" and p.values is None:
            raise ConfigError(f"{where}: a full-factorial design takes values (V1,V2,... or LO:HI:COUNT); "
                              "bounds LO:HI are for --design lhs")
        if design == "lhs" and p.bounds is None:
            raise ConfigError(f"{where}: a Latin hypercube takes bounds LO:HI")
        check_varied(nominal, p.path, (("", value) for value in p.values or p.bounds), where, varied)
    if not found:
        raise ConfigError("a sweep needs at least one --vary PATH=VALUES")
    if design == "lhs" and (not isinstance(n, int) or n < 2):
        raise ConfigError(f"--n: a Latin hypercube needs at least 2 cases, got {n}")
    if design == "factorial" and n is not None:
        raise ConfigError("--n: a full-factorial design has as many cases as combinations; --n is for --design lhs")
    return found


def sweep(config: SystemConfig, parameters: Iterable[Parameter | str], out: str | Path, *,
          design: str = "factorial", n: int | None = None, seed: int = 0, outputs: Sequence[str] = DEFAULT_OUTPUTS,
          workers: int | None = None, scheduler: str | None = None, plots: bool = True, progress: bool = False,
          curve_interval_s: float = 0.01) -> StudyResult:
    """Fly a design study of ``config`` (see the module's note): ``parameters`` are :class:`Parameter`
    objects or ``--vary`` strings, ``outputs`` the summary factors plotted against each parameter.
    ``workers``, ``scheduler`` as for :func:`rtns.studies.dispersion`."""
    if not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"--seed: a non-negative integer, got {seed}")
    nominal = nominal_data(config)
    checked = _checked([p if isinstance(p, Parameter) else parse_parameter(p) for p in parameters], nominal,
                       design, n)
    paths, outputs = [p.path for p in checked], list(outputs)
    attrs = {
        "study": "sweep",
        "title": f"rtns sweep ({design}): {config.name}",
        "design": design,
        "seed": seed,
        "parameters_json": json.dumps({p.path: p.spec for p in checked}),
        "configuration_json": config.model_dump_json(),
    }

    def figures(ds, folder: Path) -> list[Path]:
        return save_sweep_figures(ds, folder, paths, outputs)

    return run_study(
        nominal, design_cases(checked, design, n, seed), {p.path: p.spec for p in checked}, attrs, out,
        sampled=lambda case: np.ones(case.shape, bool), figures=figures if plots else None,
        plot_files=sweep_files(outputs), workers=workers, scheduler=scheduler, progress=progress,
        curve_interval_s=curve_interval_s,
    )
