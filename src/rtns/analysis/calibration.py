"""Calibration: the values of chosen parameters (by dotted path, within bounds) that make the simulation agree
with a flight-test campaign on chosen targets (factors, with weights).

Misfit. Each target's residual is w·(simulation − the runs' mean)/σ, σ the runs' sample standard deviation
(at least 1 % of the mean's magnitude, which also serves a factor given once): a misfit of 1 is one test
scatter. A run that fails, or a target it does not reach, counts MISSING_RESIDUAL.

Search. A global search (scipy.optimize.differential_evolution over the bounds, each generation simulated in
parallel on the machine's cores), then a local one from its best (scipy.optimize.least_squares, its
finite-difference Jacobian simulated in parallel too). Parameters are searched scaled to [0, 1] over their
bounds.

Every simulation is cached on disk (one JSON line per parameter vector, in a file named after the base
configuration and the parameter paths), so an interrupted calibration (Ctrl-C) keeps the best found so far and
the same command resumes: the searches are seeded, and replay from the cache until they reach new ground.

At the optimum: each target's misfit before (the base configuration's own values) and after, the sensitivities
∂factor/∂parameter, the parameters' standard uncertainty from the local Jacobian J of the residuals,
C = (JᵀJ)⁻¹ (the tests' scatter taken as the measurement error), their correlations, and a warning for a
parameter the targets cannot identify: strongly correlated with another (|r| > 0.95), or flat (moving it
across its whole range changes no residual by more than 0.1 σ).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import signal
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from rtns.analysis.campaign import FACTORS, Campaign
from rtns.config.loading import ConfigError, apply_overrides, field_value, validate
from rtns.config.schema import SystemConfig

MISSING_RESIDUAL = 100.0  # a run that fails or never reaches a target: far worse than any honest miss
SCALE_FLOOR = 0.01  # σ is at least this fraction of the target's magnitude
CORRELATED = 0.95
FLAT = 0.1  # σ moved across a parameter's whole range, below which it is flat
FD_STEP = 0.02  # finite-difference step, as a fraction of each parameter's range: above the runs' event noise


@dataclass(frozen=True)
class Parameter:
    path: str
    low: float
    high: float

    @classmethod
    def parse(cls, text: str) -> "Parameter":
        """``path=low:high``."""
        path, _, bounds = text.partition("=")
        low, _, high = bounds.partition(":")
        try:
            lo, hi = float(low), float(high)
        except ValueError:
            raise ConfigError(f"--vary {text!r}: expected path.to.field=low:high") from None
        if not path.strip() or not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ConfigError(f"--vary {text!r}: expected path.to.field=low:high with finite low < high")
        return cls(path.strip(), lo, hi)

    def override(self, value: float) -> str:
        return f"{self.path}={float(value)!r}"


@dataclass(frozen=True)
class Target:
    name: str
    weight: float = 1.0

    @classmethod
    def parse(cls, text: str) -> "Target":
        """``factor`` or ``factor=weight``."""
        name, _, weight = text.partition("=")
        try:
            w = float(weight) if weight else 1.0
        except ValueError:
            raise ConfigError(f"--target {text!r}: expected factor=weight") from None
        if name not in FACTORS:
            raise ConfigError(f"--target {text!r}: unknown factor; known: {', '.join(FACTORS)}")
        if not (math.isfinite(w) and w > 0):
            raise ConfigError(f"--target {text!r}: the weight must be a positive number")
        return cls(name, w)


def _simulate_factors(config_data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """One evaluation, in a worker process: the summary's factors, or the reason the run failed."""
    from rtns.simulation import SimulationError, simulate

    try:
        summary = simulate(validate(apply_overrides(config_data, overrides))).summary()
    except (SimulationError, ConfigError) as err:
        return {"error": str(err)}
    return {"factors": {name: summary.get(name) for name in FACTORS}}


def _ignore_interrupts() -> None:
    """Workers leave Ctrl-C to the main process, which stops the search and keeps what it found."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Evaluator:
    """Simulates parameter vectors, in parallel, each once: every evaluation is appended to a cache on disk
    keyed by the vector (a line cut short by an interruption is skipped when read back)."""

    def __init__(self, base: SystemConfig, parameters: Sequence[Parameter], cache_dir: Path, workers: int,
                 progress: Callable[[int], None] | None = None):
        self.base = base.model_dump(mode="json")
        self.parameters = list(parameters)
        identity = json.dumps([self.base, [p.path for p in self.parameters]], sort_keys=True)
        cache_dir.mkdir(parents=True, exist_ok=True)
        self.cache_path = cache_dir / f"evaluations-{hashlib.sha256(identity.encode()).hexdigest()[:12]}.jsonl"
        self.cache: dict[tuple, dict[str, Any]] = {}
        if self.cache_path.is_file():
            for line in self.cache_path.read_text().splitlines():
                try:
                    entry = json.loads(line)
                    self.cache[self.key(entry["values"])] = entry
                except (json.JSONDecodeError, KeyError, TypeError):
                    continue
        self.resumed = len(self.cache)
        self.simulated = 0
        self.workers = workers
        self.progress = progress
        self._pool: ProcessPoolExecutor | None = None

    @staticmethod
    def key(values: Sequence[float]) -> tuple:
        return tuple(float(f"{v:.12g}") for v in values)

    def _store(self, values: Sequence[float], outcome: dict[str, Any]) -> None:
        entry = {"values": list(self.key(values)), **outcome}
        self.cache[self.key(values)] = entry
        with self.cache_path.open("a") as handle:
            handle.write(json.dumps(entry) + "\n")
        self.simulated += 1
        if self.progress is not None:
            self.progress(1)

    def overrides(self, values: Sequence[float]) -> list[str]:
        return [p.override(v) for p, v in zip(self.parameters, values)]

    def evaluate_many(self, vectors: Sequence[Sequence[float]]) -> list[dict[str, Any]]:
        missing = list({self.key(v): v for v in vectors if self.key(v) not in self.cache}.values())
        if len(missing) == 1 or (missing and self.workers == 1):
            for v in missing:
                self._store(v, _simulate_factors(self.base, self.overrides(v)))
        elif missing:
            if self._pool is None:  # spawned: a fresh interpreter per worker, whatever numba holds here
                self._pool = ProcessPoolExecutor(self.workers, mp_context=get_context("spawn"),
                                                 initializer=_ignore_interrupts)
            futures = [(v, self._pool.submit(_simulate_factors, self.base, self.overrides(v))) for v in missing]
            for v, future in futures:
                self._store(v, future.result())
        return [self.cache[self.key(v)] for v in vectors]

    def evaluate(self, values: Sequence[float]) -> dict[str, Any]:
        return self.evaluate_many([values])[0]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None


class Misfit:
    """Residuals of a run's factors against the campaign's targets, in units of the tests' scatter."""

    def __init__(self, campaign: Campaign, targets: Sequence[Target]):
        self.targets = list(targets)
        self.means, self.scales = [], []
        for target in self.targets:
            values = list(campaign.factors.get(target.name, {}).values())
            if not values:
                raise ConfigError(f"--target {target.name}: the campaign gives no value for it "
                                  f"(it gives {', '.join(campaign.factors) or 'none'})")
            mean = float(np.mean(values))
            spread = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
            self.means.append(mean)
            self.scales.append(max(spread, SCALE_FLOOR * abs(mean), 1e-12))

    def residuals(self, outcome: dict[str, Any]) -> np.ndarray:
        factors = outcome.get("factors") or {}
        out = []
        for target, mean, scale in zip(self.targets, self.means, self.scales):
            value = factors.get(target.name)
            out.append(MISSING_RESIDUAL if value is None else target.weight * (value - mean) / scale)
        return np.array(out)

    def value(self, outcome: dict[str, Any]) -> float:
        return float(np.sum(self.residuals(outcome) ** 2))


@dataclass
class Calibration:
    parameters: list[Parameter]
    targets: list[Target]
    misfit: Misfit
    base_values: list[float | None]  # the base configuration's own values (None: unset there)
    best: list[float]
    before: dict[str, Any]  # the base configuration's outcome
    after: dict[str, Any]  # the best's outcome
    jacobian: np.ndarray | None  # ∂residual/∂parameter at the best, physical units
    interrupted: bool
    stage: str  # how far the search got: "global", "local" or "done"
    evaluations: int
    simulated: int
    resumed: int
    warnings: list[str] = field(default_factory=list)

    def numbers(self) -> dict[str, Any]:
        """Every number of the report, JSON-ready (calibration.json)."""
        before_r, after_r = self.misfit.residuals(self.before), self.misfit.residuals(self.after)
        targets = {}
        for k, t in enumerate(self.targets):
            targets[t.name] = {
                "weight": t.weight, "tests_mean": self.misfit.means[k], "tests_scale": self.misfit.scales[k],
                "before": (self.before.get("factors") or {}).get(t.name),
                "after": (self.after.get("factors") or {}).get(t.name),
                "residual_before": float(before_r[k]), "residual_after": float(after_r[k]),
            }
        out: dict[str, Any] = {
            "parameters": {p.path: v for p, v in zip(self.parameters, self.best)},
            "bounds": {p.path: [p.low, p.high] for p in self.parameters},
            "base_values": {p.path: v for p, v in zip(self.parameters, self.base_values)},
            "targets": targets,
            "misfit_before": float(np.sum(before_r ** 2)),
            "misfit_after": float(np.sum(after_r ** 2)),
            "interrupted": self.interrupted, "stage": self.stage,
            "evaluations": self.evaluations, "simulated": self.simulated, "from_cache": self.resumed,
            "warnings": self.warnings,
        }
        out.update(self.local_analysis())
        return out

    def local_analysis(self) -> dict[str, Any]:
        """Sensitivities, uncertainties and correlations from the Jacobian at the best."""
        if self.jacobian is None:
            return {"sensitivities": None, "uncertainty": None, "correlation": None}
        J = self.jacobian
        weights = np.array([t.weight for t in self.targets]) / np.array(self.misfit.scales)
        sensitivities = {t.name: {p.path: float(J[i, j] / weights[i]) for j, p in enumerate(self.parameters)}
                         for i, t in enumerate(self.targets)}
        covariance = np.linalg.pinv(J.T @ J)
        sd = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = covariance / np.outer(sd, sd)
        names = [p.path for p in self.parameters]
        return {
            "sensitivities": sensitivities,
            "uncertainty": {name: float(s) for name, s in zip(names, sd)},
            "correlation": {a: {b: (float(corr[i, j]) if math.isfinite(corr[i, j]) else None)
                                for j, b in enumerate(names)} for i, a in enumerate(names)},
        }


def identifiability_warnings(parameters: Sequence[Parameter], jacobian: np.ndarray) -> list[str]:
    """Parameters the targets cannot tell apart or do not feel (see the module's docstring)."""
    out = []
    spans = np.array([p.high - p.low for p in parameters])
    reach = np.max(np.abs(jacobian), axis=0) * spans  # largest residual change across each whole range
    for p, r in zip(parameters, reach):
        if r < FLAT:
            out.append(f"{p.path} is not identifiable: flat, across {p.low:g}…{p.high:g} no target moves by "
                       f"more than {r:.2g} of the tests' scatter")
    if len(parameters) > jacobian.shape[0]:
        out.append(f"{len(parameters)} parameters from {jacobian.shape[0]} targets: not all identifiable")
    covariance = np.linalg.pinv(jacobian.T @ jacobian)
    sd = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    for i in range(len(parameters)):
        for j in range(i + 1, len(parameters)):
            if sd[i] > 0 and sd[j] > 0 and abs(covariance[i, j] / (sd[i] * sd[j])) > CORRELATED:
                r = covariance[i, j] / (sd[i] * sd[j])
                out.append(f"{parameters[i].path} and {parameters[j].path} are not identifiable apart: "
                           f"correlated, r = {r:+.3f}")
    return out


def _current_values(base: SystemConfig, parameters: Sequence[Parameter]) -> list[float | None]:
    data = base.model_dump(mode="json")
    values = [field_value(data, p.path) for p in parameters]
    return [float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None for v in values]


def check_parameters(base: SystemConfig, parameters: Sequence[Parameter]) -> None:
    """Each path names a field that takes both its bounds (a configuration error otherwise)."""
    data = base.model_dump(mode="json")
    for p in parameters:
        for value in (p.low, p.high):
            try:
                validate(apply_overrides(data, [p.override(value)]))
            except ConfigError as err:
                raise ConfigError(f"--vary {p.path}={p.low:g}:{p.high:g}: at {value:g}: {err}") from None


def calibrate(base: SystemConfig, campaign: Campaign, parameters: Sequence[Parameter], targets: Sequence[Target],
              cache_dir: Path, *, workers: int | None = None, popsize: int = 8, maxiter: int = 10,
              local_evaluations: int = 20, seed: int = 1, progress: bool = True) -> Calibration:
    """Global then local search; Ctrl-C stops it with the best found so far (``interrupted``)."""
    from scipy.optimize import differential_evolution, least_squares

    parameters, targets = list(parameters), list(targets)
    if not parameters or not targets:
        raise ConfigError("calibration needs at least one --vary and one --target")
    check_parameters(base, parameters)
    misfit = Misfit(campaign, targets)
    lows = np.array([p.low for p in parameters])
    spans = np.array([p.high - p.low for p in parameters])
    n = len(parameters)
    budget = popsize * n * (maxiter + 1) + local_evaluations * (n + 1) + 1
    bar = _progress_bar(progress, budget)
    evaluator = Evaluator(base, parameters, cache_dir, workers or os.cpu_count() or 1,
                          bar.update if bar is not None else None)
    physical = (lambda u: lows + spans * np.clip(np.asarray(u, dtype=float), 0.0, 1.0))
    best_seen = [math.inf]

    def objective(u) -> float:
        value = misfit.value(evaluator.evaluate(physical(u)))
        best_seen[0] = min(best_seen[0], value)
        if bar is not None:
            bar.set_postfix(best=f"{best_seen[0]:.4g}", refresh=False)
        return value

    def population_map(func, population):
        evaluator.evaluate_many([physical(u) for u in population])  # in parallel; func then reads the cache
        return list(map(func, population))

    def residuals(u) -> np.ndarray:
        return misfit.residuals(evaluator.evaluate(physical(u)))

    def jacobian_unit(u) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        steps = [FD_STEP if u[j] + FD_STEP <= 1.0 else -FD_STEP for j in range(n)]
        shifted = [u + steps[j] * np.eye(n)[j] for j in range(n)]
        outcomes = evaluator.evaluate_many([physical(v) for v in [u, *shifted]])
        r0 = misfit.residuals(outcomes[0])
        return np.column_stack([(misfit.residuals(o) - r0) / steps[j] for j, o in enumerate(outcomes[1:])])

    base_values = _current_values(base, parameters)
    x0 = None
    if all(v is not None and p.low <= v <= p.high for v, p in zip(base_values, parameters)):
        x0 = (np.array(base_values) - lows) / spans
    stage, interrupted, jacobian = "global", False, None
    before: dict[str, Any] = {"error": "not evaluated"}
    try:
        before = (evaluator.evaluate(base_values) if None not in base_values
                  else _simulate_factors(evaluator.base, []))
        found = differential_evolution(objective, [(0.0, 1.0)] * n, popsize=popsize, maxiter=maxiter, tol=1e-3,
                                       polish=False, updating="deferred", workers=population_map, rng=seed,
                                       x0=x0)
        stage = "local"
        local = least_squares(residuals, found.x, jac=jacobian_unit, bounds=(0.0, 1.0), x_scale=1.0,
                              max_nfev=local_evaluations, method="trf")
        best_u = local.x if 2.0 * local.cost <= found.fun else found.x
        jacobian = jacobian_unit(best_u) / spans
        stage = "done"
    except KeyboardInterrupt:
        interrupted = True
    finally:
        evaluator.close()
        if bar is not None:
            bar.close()
    best = _best_inside(evaluator, misfit, parameters) if interrupted else list(physical(best_u))
    after = evaluator.cache.get(evaluator.key(best), {"error": "not evaluated"})
    warnings = identifiability_warnings(parameters, jacobian) if jacobian is not None else [
        "interrupted before the local search ended: no sensitivities or uncertainties; rerun to resume"]
    return Calibration(parameters, targets, misfit, base_values, [float(v) for v in best], before, after,
                       jacobian, interrupted, stage, len(evaluator.cache), evaluator.simulated, evaluator.resumed,
                       warnings)


def _best_inside(evaluator: Evaluator, misfit: Misfit, parameters: Sequence[Parameter]) -> list[float]:
    """The best evaluation within the bounds in the cache: what an interrupted search keeps."""
    inside = [e for e in evaluator.cache.values()
              if all(p.low <= v <= p.high for p, v in zip(parameters, e["values"]))]
    if not inside:
        raise KeyboardInterrupt  # interrupted before anything was found: nothing to keep
    return list(min(inside, key=misfit.value)["values"])


def _progress_bar(enabled: bool, total: int):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", desc="calibrating")


# --- files -----------------------------------------------------------------------------------------------------


def calibrated_config(base: SystemConfig, calibration: Calibration) -> SystemConfig:
    data = base.model_dump(mode="json")
    return validate(apply_overrides(data, [p.override(v) for p, v in zip(calibration.parameters, calibration.best)]))


def _tables(numbers: dict[str, Any]):
    from rtns.plots.report import Cell, Table

    unc = numbers["uncertainty"] or {}
    params = [[Cell(path, "text"), Cell(numbers["base_values"][path], key=f"base_values.{path}"),
               Cell(lo, key=f"bounds.{path}.0"), Cell(hi, key=f"bounds.{path}.1"),
               Cell(value, key=f"parameters.{path}"), Cell(unc.get(path), key=f"uncertainty.{path}")]
              for (path, value), (lo, hi) in zip(numbers["parameters"].items(), numbers["bounds"].values())]
    out = [Table("Parameters", ["parameter", "base", "low", "high", "calibrated", "± 1 σ"], params,
                 "σ from the local Jacobian, the tests' scatter taken as the measurement error")]
    targets = [[Cell(name, "text")] + [Cell(t[k], key=f"targets.{name}.{k}") for k in
                                       ("weight", "tests_mean", "tests_scale", "before", "after", "residual_before",
                                        "residual_after")] for name, t in numbers["targets"].items()]
    out.append(Table("Misfit per target", ["target", "weight", "tests' mean", "σ (tests' scatter)", "before",
                                          "after", "residual before", "residual after"], targets,
                     f"residual = weight·(simulation − mean)/σ; misfit (sum of squares) "
                     f"{numbers['misfit_before']:.4g} before, {numbers['misfit_after']:.4g} after"))
    if numbers["sensitivities"]:
        paths = list(numbers["parameters"])
        out.append(Table("Sensitivities ∂target/∂parameter", ["target", *paths],
                         [[Cell(name, "text")] + [Cell(row[p], key=f"sensitivities.{name}.{p}") for p in paths]
                          for name, row in numbers["sensitivities"].items()]))
        out.append(Table("Parameter correlations", ["parameter", *paths],
                         [[Cell(a, "text")] + [Cell(row[b], key=f"correlation.{a}.{b}") for b in paths]
                          for a, row in numbers["correlation"].items()]))
    return out


def write_calibration(calibration: Calibration, base: SystemConfig, out_dir: str | Path,
                      command: str = "") -> list[Path]:
    """calibrated.toml (runs with rtns simulate as it is), calibration.json (every number), calibration.md
    and report.html."""
    from rtns.config.writing import to_toml
    from rtns.plots.report import Page, write_page
    from rtns.results.files import atomic_write

    out_dir = Path(out_dir)
    numbers = calibration.numbers()
    header = [f"calibrated by rtns calibrate{' (interrupted: the best found so far)' if calibration.interrupted else ''}",
              *([f"command: {command}"] if command else []),
              *(f"{p} = {v!r} (bounds {lo:g}…{hi:g}, ± {(numbers['uncertainty'] or {}).get(p, float('nan')):.3g})"
                for (p, v), (lo, hi) in zip(numbers["parameters"].items(), numbers["bounds"].values())),
              f"misfit {numbers['misfit_before']:.4g} before, {numbers['misfit_after']:.4g} after",
              *numbers["warnings"]]
    toml = to_toml(calibrated_config(base, calibration), "\n".join(header))
    text = json.dumps(numbers, indent=2, allow_nan=False) + "\n"
    written = [atomic_write(out_dir / "calibrated.toml", lambda tmp: tmp.write_text(toml)),
               atomic_write(out_dir / "calibration.json", lambda tmp: tmp.write_text(text))]
    facts = [("command", command or "(API)"), ("stage reached", numbers["stage"]),
             ("evaluations", f"{numbers['evaluations']} ({numbers['simulated']} simulated now, "
                             f"{numbers['from_cache']} from the cache)"),
             *(("warning", w) for w in numbers["warnings"])]
    page = Page(f"Calibration of {base.name}", facts, _tables(numbers), configuration_toml=toml,
                show_animation=False)
    return written + write_page(page, out_dir / "report.html", out_dir / "calibration.md")
