"""Do a configuration's answers converge? Rerun it with dt/2, with the segment length halved (once, or
repeatedly: default → half → quarter …), optionally with each section's segments halved on its own, and with
the launcher moved by 1 mm, and compare the key results: each halving against the mesh before it,
everything else against the base run. Halving one section at a time finds a section whose refinement moves
the answer where halving everything together happens to cancel (`prototype`'s wire rope: a slack tow's
re-snatch, docs/modelling-log.md).

A result passes when it changes by less than ``rel_tol`` (0.5 %) of its value; times (flight time, first
bar release) by less than ``time_tol_s`` (5 ms) instead. A result present in one run and missing in the
other fails.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rtns.config.loading import apply_overrides, validate
from rtns.config.schema import SystemConfig

KEY_RESULTS = ("flight_time_s", "range_m", "apex_m", "first_bar_release_s")
TIME_RESULTS = {"flight_time_s", "first_bar_release_s"}


@dataclass(frozen=True)
class Comparison:
    variant: str
    key: str
    base: float | None
    value: float | None
    tolerance: float

    @property
    def change(self) -> float | None:
        if self.base is None or self.value is None:
            return None
        return self.value - self.base

    @property
    def relative(self) -> float | None:
        if self.change is None or self.base == 0:
            return None
        return self.change / abs(self.base)

    @property
    def passed(self) -> bool:
        if self.base is None and self.value is None:
            return True
        return self.change is not None and abs(self.change) <= self.tolerance


def _overridden(config: SystemConfig, items: list[str]) -> SystemConfig:
    """``config`` with the dotted overrides ``items`` applied, validated again."""
    return validate(apply_overrides(config.model_dump(mode="json"), items))


def halved(config: SystemConfig) -> SystemConfig:
    """The configuration with every segment length halved (the mesh's and each section's own); the bars'
    grading keeps its number of halvings, so its finest segments halve too."""
    items = [f"mesh.segment_length_m={config.mesh.segment_length_m / 2!r}"]
    for i, section in enumerate(config.sections or []):
        if section.segment_length_m is not None:
            items.append(f"sections.{i}.segment_length_m={section.segment_length_m / 2!r}")
    return _overridden(config, items)


def section_halved(config: SystemConfig, index: int) -> SystemConfig:
    """The configuration with section ``index``'s segments alone halved (its own length, or the mesh's)."""
    section = config.sections[index]
    length = section.segment_length_m if section.segment_length_m is not None else config.mesh.segment_length_m
    return _overridden(config, [f"sections.{index}.segment_length_m={length / 2!r}"])


def at_common_step(config: SystemConfig, step_of, refinements: int) -> SystemConfig:
    """``config`` with its step fixed at the one its finest mesh takes (``step_of(config) -> dt``, halved
    ``refinements`` times), so that every mesh of the series runs at one step and each halving measures the
    mesh alone. Under the stable-step rule the step halves with the mesh and ω·dt of the finest modes stays
    the same, which hides the part of the error that depends on it (docs/modelling-log.md, fourth session)."""
    finest = config
    for _ in range(refinements):
        finest = halved(finest)
    return _overridden(config, [f"numerics.dt_s={step_of(finest)!r}"])


def variants(config: SystemConfig, base_dt: float, shift_m: float = 1e-3, refinements: int = 1,
             each_section: bool = False) -> dict[str, tuple[SystemConfig, str]]:
    """The refined and perturbed configurations, named, each with the name of the run it is compared with
    ("base", or the mesh one halving coarser)."""
    out = {"dt/2": (_overridden(config, [f"numerics.dt_s={base_dt / 2!r}"]), "base")}
    mesh, reference = config, "base"
    for level in range(1, refinements + 1):
        mesh = halved(mesh)
        name = f"segment/{2**level}"
        out[name] = (mesh, reference)
        reference = name
    if each_section:
        for i, section in enumerate(config.sections or []):
            out[f"{section.name} segment/2"] = (section_halved(config, i), "base")
    rocket = config.rocket
    if rocket is not None:
        for axis, field in (("x", "centroid_x_m"), ("y", "centroid_y_m")):
            moved = [f"rocket.{field}={getattr(rocket, field) + shift_m!r}"]
            out[f"launcher +{shift_m * 1e3:g} mm {axis}"] = (_overridden(config, moved), "base")
    return out


def compare(base: dict[str, Any], runs: dict[str, dict[str, Any]], rel_tol=0.005, time_tol_s=0.005,
            references: dict[str, str] | None = None):
    """Comparisons of every key result of every variant against its reference run's summary (``references``:
    variant → run name; by default, and for "base", the base summary)."""
    out = []
    for name, summary in runs.items():
        ref = (references or {}).get(name, "base")
        reference = base if ref == "base" else runs[ref]
        for key in KEY_RESULTS:
            b, v = reference.get(key), summary.get(key)
            tol = time_tol_s if key in TIME_RESULTS else rel_tol * abs(b) if b is not None else 0.0
            out.append(Comparison(name if ref == "base" else f"{name} vs {ref}", key, b, v, tol))
    return out


def convergence_study(config: SystemConfig, simulate, rel_tol=0.005, time_tol_s=0.005, progress=None,
                      refinements: int = 1, each_section: bool = False, step_of=None):
    """Run the base and every variant with ``simulate(config) -> Result``; returns (base summary, runs,
    comparisons). With ``step_of`` (config → the step its run takes), every run but dt/2 takes the finest
    mesh's step (:func:`at_common_step`)."""
    if step_of is not None:
        config = at_common_step(config, step_of, refinements)
    base = simulate(config).summary()
    runs, references = {}, {}
    named = variants(config, base["dt_s"], refinements=refinements, each_section=each_section)
    for name, (variant, reference) in named.items():
        if progress is not None:
            progress(name)
        runs[name] = simulate(variant).summary()
        references[name] = reference
    return base, runs, compare(base, runs, rel_tol, time_tol_s, references)


def report(base: dict[str, Any], runs: dict[str, dict[str, Any]], comparisons: list[Comparison]) -> str:
    lines = [f"base: dt {base['dt_s']:.3g} s, {base['nodes']} nodes, wall {base['wall_time_s']:.2f} s"]
    for name, s in runs.items():
        lines.append(f"{name}: dt {s['dt_s']:.3g} s, {s['nodes']} nodes, wall {s['wall_time_s']:.2f} s")
    lines.append(f"{'variant':<26} {'result':<22} {'base':>10} {'variant':>10} {'change':>10} {'%':>8} {'tol':>9}  ok")
    for c in comparisons:
        fmt = (lambda v: f"{v:10.5g}" if v is not None else f"{'none':>10}")
        rel = f"{100 * c.relative:8.3f}" if c.relative is not None else f"{'':>8}"
        change = f"{c.change:+10.4g}" if c.change is not None else f"{'':>10}"
        lines.append(f"{c.variant:<26} {c.key:<22} {fmt(c.base)} {fmt(c.value)} {change} {rel} {c.tolerance:9.3g}  "
                     f"{'yes' if c.passed else 'NO'}")
    return "\n".join(lines)
