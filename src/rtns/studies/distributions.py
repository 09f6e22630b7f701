"""Distributions of configuration fields for dispersion studies.

A distribution names a field by its dotted path (as ``--set`` does) and how it scatters:

* on the command line, ``PATH=KIND:ARGS``: ``thrust.scale=normal:1:0.01`` (mean, standard deviation),
  ``rocket.launch_angle_deg=uniform:14.8:15.2`` (lower, upper bound),
  ``environment.wind_speed_mps=truncnormal:0:2:-4:4`` (mean, standard deviation, lower, upper bound: the
  normal distribution cut to those bounds);
* in a TOML file beside the configuration, a ``[distributions]`` table whose keys are the paths (quoted, or
  as nested tables) and whose values are the same strings or tables ``{kind = "normal", mean = 1.0,
  std = 0.01}``.

Each case draws its values from its own generator, numpy's ``default_rng(SeedSequence(seed,
spawn_key=(case,)))``, one value per distribution in the order declared, so a case's inputs depend on the
master seed and its number only, not on how many cases or workers there are. The truncated normal is drawn
by its inverse distribution function from one uniform number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
from scipy.stats import truncnorm

from rtns.config.loading import ConfigError, read_toml
from rtns.studies.fields import check_varied

PARAMETERS = {"normal": ("mean", "std"), "uniform": ("lo", "hi"), "truncnormal": ("mean", "std", "lo", "hi")}


@dataclass(frozen=True)
class Distribution:
    path: str
    kind: str
    parameters: tuple[float, ...]  # in the order of PARAMETERS[kind]

    @property
    def spec(self) -> str:
        """The ``KIND:ARGS`` form, as it is written on the command line (every digit kept)."""
        return ":".join([self.kind, *(repr(value) for value in self.parameters)])

    @property
    def named(self) -> dict[str, float]:
        return dict(zip(PARAMETERS[self.kind], self.parameters))

    @property
    def bounds(self) -> tuple[float, float] | None:
        named = self.named
        return (named["lo"], named["hi"]) if "lo" in named else None

    def draw(self, rng: np.random.Generator) -> float:
        p = self.named
        if self.kind == "normal":
            return float(rng.normal(p["mean"], p["std"]))
        if self.kind == "uniform":
            return float(rng.uniform(p["lo"], p["hi"]))
        a, b = (p["lo"] - p["mean"]) / p["std"], (p["hi"] - p["mean"]) / p["std"]
        return float(truncnorm.ppf(rng.uniform(), a, b, loc=p["mean"], scale=p["std"]))


def make(path: str, kind: str, parameters: Iterable[float], where: str) -> Distribution:
    """A checked distribution; ``where`` names its declaration in messages."""
    if not path or not all(path.split(".")):
        raise ConfigError(f"{where}: empty name in the dotted path {path!r}")
    if kind not in PARAMETERS:
        raise ConfigError(f"{where}: unknown distribution {kind!r}; use one of {', '.join(_forms())}")
    values = tuple(parameters)
    if len(values) != len(PARAMETERS[kind]):
        raise ConfigError(f"{where}: {kind} takes {':'.join(PARAMETERS[kind])} ({len(PARAMETERS[kind])} numbers), "
                          f"got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{where}: every parameter must be a finite number")
    named = dict(zip(PARAMETERS[kind], values))
    if named.get("std", 1.0) <= 0:
        raise ConfigError(f"{where}: the standard deviation must be positive, got {named['std']:g}")
    if "lo" in named and not named["lo"] < named["hi"]:
        raise ConfigError(f"{where}: the lower bound {named['lo']:g} must be below the upper bound {named['hi']:g}")
    return Distribution(path, kind, values)


def parse(text: str) -> Distribution:
    """``PATH=KIND:ARGS``, as given to ``--dist``."""
    where = f"--dist {text!r}"
    if "=" not in text:
        raise ConfigError(f"{where}: expected PATH=KIND:ARGS, e.g. thrust.scale=normal:1:0.01")
    path, spec = (part.strip() for part in text.split("=", 1))
    kind, *args = spec.split(":")
    try:
        numbers = [float(arg) for arg in args]
    except ValueError:
        raise ConfigError(f"{where}: the parameters must be numbers, got {':'.join(args)!r}") from None
    return make(path, kind.strip(), numbers, where)


def read(path: str | Path) -> list[Distribution]:
    """The ``[distributions]`` table of a TOML file."""
    data = read_toml(path)
    table = data.get("distributions")
    if not isinstance(table, dict) or not table:
        raise ConfigError(f"{path}: expected a [distributions] table of PATH = \"KIND:ARGS\" entries")
    unknown = set(data) - {"distributions"}
    if unknown:
        raise ConfigError(f"{path}: unknown top-level key(s) {sorted(unknown)}; only [distributions]")
    return [_entry(f"{path}: {key}", key, value) for key, value in _flattened(table)]


def _flattened(table: Mapping[str, Any], prefix: str = ""):
    """(dotted path, declaration) pairs: a nested table is a path unless it declares a kind."""
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and "kind" not in value:
            yield from _flattened(value, f"{path}.")
        else:
            yield path, value


def _entry(where: str, path: str, value: Any) -> Distribution:
    if isinstance(value, str):
        return parse(f"{path}={value}")
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: expected \"KIND:ARGS\" or a table with kind, got {value!r}")
    kind = value.get("kind")
    names = PARAMETERS.get(kind)
    if names is None:
        raise ConfigError(f"{where}: unknown distribution {kind!r}; use one of {', '.join(_forms())}")
    if set(value) != {"kind", *names}:
        raise ConfigError(f"{where}: {kind} takes kind, {', '.join(names)}; got {', '.join(value)}")
    numbers = [value[name] for name in names]
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in numbers):
        raise ConfigError(f"{where}: {', '.join(names)} must be numbers")
    return make(path, kind, [float(v) for v in numbers], where)


def checked(distributions: Iterable[Distribution], nominal: Mapping[str, Any]) -> list[Distribution]:
    """Refuse what cannot be a dispersion: a path twice, a path that is not a number field of the
    configuration, a bound (or a normal's mean) the field refuses."""
    found, varied = list(distributions), set()
    for dist in found:
        bounds = dist.bounds
        values = ((" (lower bound)", bounds[0]), (" (upper bound)", bounds[1])) if bounds else \
            ((" (mean)", dist.named["mean"]),)
        check_varied(nominal, dist.path, values, f"--dist {dist.path}={dist.spec}", varied, continuous=True)
    if not found:
        raise ConfigError("a dispersion needs at least one distribution (--dist PATH=KIND:ARGS or --dists FILE)")
    return found


def case_values(distributions: Iterable[Distribution], seed: int, case: int) -> dict[str, float]:
    """The values case number ``case`` draws (the study keeps case 0 nominal and draws for the others)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(case,)))
    return {dist.path: dist.draw(rng) for dist in distributions}


def _forms() -> list[str]:
    return [f"{kind}:{':'.join(names)}" for kind, names in PARAMETERS.items()]
