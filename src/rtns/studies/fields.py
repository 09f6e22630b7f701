"""Configuration fields a study varies: found by their dotted path (the paths of ``--set``), checked to be
numbers, set case by case, and their units read from their names.

A study keeps its nominal configuration as the validated model dumped to a plain dictionary (defaults filled
in, a thrust file's path made absolute), so every case is that dictionary with some fields set, validated
again: a value the schema refuses fails that case with the schema's message.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping

from rtns.config.loading import ConfigError, apply_overrides, field_value, validate
from rtns.config.schema import SystemConfig

# the unit of a field or summary factor, from the end of its name (longest first)
UNIT_SUFFIXES = (
    ("_kg_per_m", "kg/m"), ("_kg_m2", "kg m2"), ("_deg_per_s", "degree/s"), ("_N_per_m", "N/m"),
    ("_kg_m3", "kg/m3"), ("_mps2", "m/s2"), ("_per_s", "1/s"), ("_mm2", "mm2"), ("_m2", "m2"), ("_mps", "m/s"),
    ("_GPa", "GPa"), ("_deg", "degree"), ("_hz", "Hz"), ("_kg", "kg"), ("_N", "N"), ("_J", "J"), ("_m", "m"),
    ("_s", "s"),
)


def units(name: str) -> str:
    """SI unit read from a name's suffix (``launch_angle_deg`` → degree); "1" for a plain number."""
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return "1"


def nominal_data(config: SystemConfig) -> dict[str, Any]:
    """The dictionary every case starts from."""
    return config.model_dump(mode="json")


def number_at(data: Mapping[str, Any], path: str) -> int | float:
    """The nominal value of a numeric field (an int for a whole-number field such as ``sections.net.units``);
    a path that is not a number field is an error naming it."""
    value = field_value(dict(data), path)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        shown = "a table" if isinstance(value, dict) else "a list" if isinstance(value, list) else repr(value)
        raise ConfigError(f"{path}: is {shown}, not a number a study can vary")
    return value


def with_values(data: Mapping[str, Any], values: Mapping[str, float]) -> SystemConfig:
    """The nominal configuration with fields set, validated. A float's ``repr`` reads back bit for bit, and an
    integer field takes a whole float (``sections.net.units``)."""
    return validate(apply_overrides(dict(data), [f"{path}={float(value)!r}" for path, value in values.items()]))


def check_value(data: Mapping[str, Any], path: str, value: float, what: str) -> None:
    """Refuse a value the schema refuses for this field alone (``what`` says where the value came from)."""
    try:
        with_values(data, {path: value})
    except ConfigError as err:
        reason = str(err).removeprefix("invalid configuration:\n  ").replace("\n  ", "; ")
        raise ConfigError(f"{what}: {value:g} is not a valid {path}: {reason}") from None


def check_varied(data: Mapping[str, Any], path: str, values: Iterable[tuple[str, float]], where: str,
                 varied: set[str], continuous: bool = False) -> None:
    """A field a study varies: named once (``varied`` collects the paths seen), a number field of the
    configuration (not a whole-number one when ``continuous``: a distribution would draw fractions), and every
    (label, value) given for it (bounds, a mean, grid values) valid alone."""
    if path in varied:
        raise ConfigError(f"{where}: {path} is varied twice")
    try:
        nominal = number_at(data, path)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None
    if continuous and isinstance(nominal, int):
        raise ConfigError(f"{where}: {path} is a whole number, which a distribution cannot draw; vary it with "
                          "rtns sweep --vary PATH=V1,V2,...")
    for label, value in values:
        check_value(data, path, value, f"{where}{label}")
    varied.add(path)
