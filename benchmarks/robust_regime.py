"""Robust regime: does a preset's scatter under launch tolerances stay within the flight tests' scatter?

Prints measured figures (not a test). For the preset (default prototype) and variants of it with another wire-rope
length (default 3, 4 and 6 m; the preset's own length is the preset as shipped, not overridden):
  - an ensemble of --n flights (default 16), each with the thrust scaled by a factor uniform in [0.99, 1.01],
    the launch angle moved by a uniform ±0.2° and the launcher (rocket centroid) by a uniform ±5 mm in x and
    in y; member k draws from numpy's default_rng(SeedSequence(seed, spawn_key=(k,))), so its draws depend
    neither on the order of the runs nor on --n, and every variant gets the same perturbations (paired);
  - the spans (max − min over the ensemble) of flight time, apex and range against the six flight tests' spans,
    and the ensemble means;
  - the nominal flight's change under dt/2 (flight time in ms, range and apex in %) and with every segment
    length halved (rtns.analysis.convergence.halved);
  - the wall time of the variant's runs (summed over them; with --workers > 1 they overlap);
  - what makes each span: a least-squares plane through the ensemble of each quantity against the four draws,
    printed as the change per 1 % of thrust, per 0.1° of launch angle and per mm of launcher x and y, the span
    that draw alone would give over the ensemble, and R² (near 1: the scatter is the draws' smooth effect;
    well below: something else, a regime change or numerical noise, makes it).
A variant PASSES when every flight (ensemble, nominal, dt/2, halved mesh) landed before --t-end without an error,
each of the three spans is within the tests' span, and dt/2 and the halved mesh change the nominal flight within
the convergence study's tolerances (rtns.analysis.convergence: 5 ms on times, 0.5 % on range and apex).

Usage: python benchmarks/robust_regime.py [--n 16] [--seed 1] [--preset prototype] [--variants 3,4,6]
                                          [--t-end 6] [--workers 1] [--set PATH=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import rtns
from rtns.analysis.convergence import compare, halved
from rtns.config.loading import ConfigError
from rtns.simulation import SimulationError

FLIGHT_TESTS = Path(__file__).resolve().parents[1] / "tests" / "data" / "flight_tests.json"  # ../shared/reference's
# the six flight tests' spans (max − min) if the reference file lacks the per-run numbers
TEST_SPANS_FALLBACK = {"flight_time_s": 0.16, "apex_m": 0.86, "range_m": 0.61}
TEST_KEYS = {"flight_time_s": "flight_time_Tf_s", "apex_m": "apex_Ymax_m", "range_m": "range_Xmax_m"}
SPAN_KEYS = ("flight_time_s", "apex_m", "range_m")

THRUST_SCATTER = 0.01     # thrust factor uniform in [1 − 0.01, 1 + 0.01]
ANGLE_SCATTER_DEG = 0.2   # launch angle ± 0.2°
LAUNCHER_SCATTER_M = 0.005  # centroid x and y ± 5 mm


def test_spans() -> tuple[dict[str, float], str]:
    """The flight tests' spans, from the per-run numbers of the reference file when it has them."""
    try:
        tests = json.loads(FLIGHT_TESTS.read_text())["flight_tests"]
        spans = {key: float(max(tests[name]) - min(tests[name])) for key, name in TEST_KEYS.items()}
        runs = len(tests[TEST_KEYS["flight_time_s"]])
        return spans, f"{runs} runs in {FLIGHT_TESTS}"
    except (OSError, KeyError, TypeError, ValueError):
        return dict(TEST_SPANS_FALLBACK), "constants (reference file without per-run numbers)"


def member_draws(seed: int, k: int) -> tuple[float, float, float, float]:
    """Thrust factor, launch-angle change (°), launcher x and y changes (m) of ensemble member k."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(k,)))
    factor = rng.uniform(1 - THRUST_SCATTER, 1 + THRUST_SCATTER)
    d_angle = rng.uniform(-ANGLE_SCATTER_DEG, ANGLE_SCATTER_DEG)
    dx = rng.uniform(-LAUNCHER_SCATTER_M, LAUNCHER_SCATTER_M)
    dy = rng.uniform(-LAUNCHER_SCATTER_M, LAUNCHER_SCATTER_M)
    return float(factor), float(d_angle), float(dx), float(dy)


def fly(config) -> dict:
    """One flight (in a worker process when --workers > 1): the summary, or the error's message."""
    start = time.perf_counter()
    try:
        summary = rtns.simulate(config).summary()
    except (SimulationError, ConfigError) as err:
        return {"error": f"{type(err).__name__}: {err}", "elapsed_s": time.perf_counter() - start}
    summary = {key: summary.get(key) for key in ("flight_time_s", "apex_m", "range_m", "dt_s", "nodes", "stopped")}
    summary["elapsed_s"] = time.perf_counter() - start
    return summary


def run_all(configs: list, pool: ProcessPoolExecutor | None) -> list[dict]:
    """Fly every configuration (a config, or an error dict for one that could not be built), in order."""
    todo = [i for i, c in enumerate(configs) if not isinstance(c, dict)]
    out: list[dict] = [c if isinstance(c, dict) else {} for c in configs]
    flown = pool.map(fly, [configs[i] for i in todo]) if pool is not None else map(fly, (configs[i] for i in todo))
    for i, result in zip(todo, flown):
        out[i] = result
    return out


def load(preset: str, overrides: list[str]):
    try:
        return rtns.load_config(preset=preset, overrides=overrides)
    except ConfigError as err:
        return {"error": f"ConfigError: {err}", "elapsed_s": 0.0}


def landed(s: dict) -> bool:
    return "error" not in s and s.get("flight_time_s") is not None


def span(values: list[float]) -> float | None:
    return max(values) - min(values) if values else None


def fmt(value: float | None, width: int, spec: str) -> str:
    return f"{format(value, spec):>{width}}" if value is not None and math.isfinite(value) else f"{'n/a':>{width}}"


def changes(base: dict, other: dict) -> tuple[float | None, float | None, float | None]:
    """Flight time (ms), range (%), apex (%) of ``other`` against ``base``; None where either lacks it."""
    def get(s: dict, key: str) -> float | None:
        return None if "error" in s else s.get(key)

    def relative(key: str) -> float | None:
        b, v = get(base, key), get(other, key)
        return 100 * (v - b) / abs(b) if b and v is not None else None

    t0, t1 = get(base, "flight_time_s"), get(other, "flight_time_s")
    return (1e3 * (t1 - t0) if t0 is not None and t1 is not None else None), relative("range_m"), relative("apex_m")


DRAW_UNITS = (("thrust", 0.01, "1 %"), ("angle", 0.1, "0.1°"), ("x", 1e-3, "mm"), ("y", 1e-3, "mm"))


def sensitivities(draws: list[tuple[float, ...]], ensemble: list[dict]) -> list[str]:
    """Lines describing the least-squares plane of each spanned quantity against the landed members' draws."""
    members = [k for k, s in enumerate(ensemble) if landed(s)]
    if len(members) < len(DRAW_UNITS) + 2:
        return [f"    too few landed members ({len(members)}) to fit the draws' effects"]
    inputs = np.array([draws[k] for k in members]) - np.array([1.0, 0.0, 0.0, 0.0])
    design = np.column_stack([np.ones(len(members)), inputs])
    reach = inputs.max(axis=0) - inputs.min(axis=0)
    lines = []
    for key in SPAN_KEYS:
        values = np.array([ensemble[k][key] for k in members], dtype=float)
        coefficients, *_ = np.linalg.lstsq(design, values, rcond=None)
        residual = values - design @ coefficients
        spread = np.sum((values - values.mean()) ** 2)
        r2 = 1.0 - np.sum(residual**2) / spread if spread > 0 else float("nan")
        parts = [f"{name} {c * unit:+.4f} per {label} (alone {abs(c) * r:.3f})"
                 for (name, unit, label), c, r in zip(DRAW_UNITS, coefficients[1:], reach)]
        lines.append(f"    {key:<14} " + ", ".join(parts) + f"; R² {r2:.3f}")
    return lines


def describe_failure(label: str, s: dict) -> str | None:
    if "error" in s:
        return f"    {label}: {s['error']}"
    if s.get("flight_time_s") is None:
        return f"    {label}: did not land (stopped: {s.get('stopped')})"
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=16, help="ensemble size per variant (default 16)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the ensemble draws (default 1)")
    parser.add_argument("--preset", default="prototype", help="preset (default prototype)")
    parser.add_argument("--variants", default="3,4,6",
                        help="wire-rope lengths in m, comma-separated (default 3,4,6); the preset's own length "
                             "is the preset as shipped")
    parser.add_argument("--t-end", type=float, default=6.0, help="end of each run in s (default 6)")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1: in this process)")
    parser.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                        help="override a field of the preset for every variant, as rtns simulate --set (repeatable)")
    args = parser.parse_args()
    if args.n < 1 or args.workers < 1:
        parser.error("--n and --workers must be at least 1")
    try:
        lengths = [float(v) for v in args.variants.split(",") if v.strip()]
    except ValueError:
        parser.error(f"--variants {args.variants!r}: expected comma-separated lengths in m")
    if not lengths:
        parser.error("--variants: no lengths given")

    t_end = [f"numerics.t_end_s={args.t_end!r}", *args.set]
    try:
        shipped = rtns.load_config(preset=args.preset, overrides=t_end)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    if shipped.thrust.kind != "constant" or shipped.rocket is None:
        print(f"error: preset {args.preset!r} needs a rocket with constant thrust (thrust.kind = "
              f"{shipped.thrust.kind!r}) to scale its thrust", file=sys.stderr)
        sys.exit(2)
    rope = next((s for s in shipped.sections or [] if s.name == "wire_rope"), None)
    if rope is None:
        print(f"error: preset {args.preset!r} has no section named 'wire_rope' to vary", file=sys.stderr)
        sys.exit(2)
    shipped_length = rope.length_m

    spans_ref, spans_source = test_spans()
    draws = [member_draws(args.seed, k) for k in range(args.n)]
    print(f"== preset {args.preset}: wire rope as shipped {shipped_length:g} m; ensemble of {args.n} "
          f"(seed {args.seed}): thrust × U[{1 - THRUST_SCATTER:g}, {1 + THRUST_SCATTER:g}], "
          f"launch angle ±{ANGLE_SCATTER_DEG:g}°, launcher ±{LAUNCHER_SCATTER_M * 1e3:g} mm in x and y; "
          f"t_end {args.t_end:g} s; {args.workers} worker(s)" + (f"; with {' '.join(args.set)}" if args.set else ""))
    print(f"flight tests' spans ({spans_source}): flight time {spans_ref['flight_time_s']:.2f} s, "
          f"apex {spans_ref['apex_m']:.2f} m, range {spans_ref['range_m']:.2f} m")

    # each variant: its overrides and its nominal configuration
    cases = []
    for length in lengths:
        as_shipped = math.isclose(length, shipped_length, rel_tol=0, abs_tol=1e-9)
        overrides = list(t_end) if as_shipped else t_end + [f"sections.wire_rope.length_m={length!r}"]
        label = f"{length:g} m" + (" (shipped)" if as_shipped and not args.set else "")
        cases.append((label, overrides, load(args.preset, overrides)))

    started = time.perf_counter()
    pool = ProcessPoolExecutor(max_workers=args.workers) if args.workers > 1 else None
    try:
        # 1. the nominal flights (their step sets dt/2)
        nominals = run_all([config for _, _, config in cases], pool)
        # 2. every ensemble member, the dt/2 and the halved-mesh run of every variant, in one ordered batch
        batch = []
        for (label, overrides, config), nominal in zip(cases, nominals):
            if isinstance(config, dict):  # the variant itself could not be built: its error everywhere
                batch += [config] * (args.n + 2)
                continue
            nominal_thrust = config.thrust.thrust_N
            angle, x0, y0 = config.rocket.launch_angle_deg, config.rocket.centroid_x_m, config.rocket.centroid_y_m
            for factor, d_angle, dx, dy in draws:
                batch.append(load(args.preset, overrides + [
                    f"thrust.thrust_N={nominal_thrust * factor!r}",
                    f"rocket.launch_angle_deg={angle + d_angle!r}",
                    f"rocket.centroid_x_m={x0 + dx!r}",
                    f"rocket.centroid_y_m={y0 + dy!r}",
                ]))
            if "error" in nominal:
                batch += [{"error": "not run: the nominal flight failed", "elapsed_s": 0.0}] * 2
                continue
            batch.append(load(args.preset, overrides + [f"numerics.dt_s={nominal['dt_s'] / 2!r}"]))
            try:
                batch.append(halved(config))
            except ConfigError as err:
                batch.append({"error": f"ConfigError: {err}", "elapsed_s": 0.0})
        flown = run_all(batch, pool)
    finally:
        if pool is not None:
            pool.shutdown()
    elapsed = time.perf_counter() - started

    header = (f"{'variant':<14} {'landed':>7} | {'Tf span s':>9} {'ok':>3} {'apex span m':>11} {'ok':>3} "
              f"{'range span m':>12} {'ok':>3} | {'mean Tf s':>9} {'mean apex m':>11} {'mean range m':>12} | "
              f"{'dt/2: Tf ms':>11} {'range %':>8} {'apex %':>8} | {'seg/2: Tf ms':>12} {'range %':>8} "
              f"{'apex %':>8} | {'wall s':>7}")
    rows, verdicts, failures, effects = [], [], [], []
    per_case = args.n + 2
    for i, ((label, _, _), nominal) in enumerate(zip(cases, nominals)):
        runs = flown[i * per_case:(i + 1) * per_case]
        ensemble, half_dt, half_mesh = runs[:args.n], runs[args.n], runs[args.n + 1]
        for name, s in ([(f"member {k + 1}", s) for k, s in enumerate(ensemble)]
                        + [("nominal", nominal), ("dt/2", half_dt), ("segment/2", half_mesh)]):
            line = describe_failure(f"{label} {name}", s)
            if line is not None:
                failures.append(line)
        good = [s for s in ensemble if landed(s)]
        effects += [f"  {label}:"] + sensitivities(draws, ensemble)
        values = {key: [s[key] for s in good if s.get(key) is not None] for key in SPAN_KEYS}
        spans = {key: span(values[key]) for key in SPAN_KEYS}
        within = {key: spans[key] is not None and spans[key] <= spans_ref[key] for key in SPAN_KEYS}
        means = {key: float(np.mean(values[key])) if values[key] else None for key in SPAN_KEYS}
        all_landed = all(landed(s) for s in runs + [nominal])
        # the convergence study's tolerances: 5 ms on times, 0.5 % on range and apex
        checks = compare(nominal, {"dt/2": half_dt, "segment/2": half_mesh})
        converged = all_landed and all(c.passed for c in checks)
        verdicts.append(f"{label}: {'PASS' if converged and all(within.values()) else 'FAIL'}")
        dt_change, mesh_change = changes(nominal, half_dt), changes(nominal, half_mesh)
        wall = sum(s.get("elapsed_s", 0.0) for s in runs + [nominal])
        ok = {key: ("yes" if within[key] else "NO") for key in SPAN_KEYS}
        rows.append(
            f"{label:<14} {len(good):>3}/{args.n:<3} | "
            f"{fmt(spans['flight_time_s'], 9, '.3f')} {ok['flight_time_s']:>3} "
            f"{fmt(spans['apex_m'], 11, '.3f')} {ok['apex_m']:>3} "
            f"{fmt(spans['range_m'], 12, '.3f')} {ok['range_m']:>3} | "
            f"{fmt(means['flight_time_s'], 9, '.3f')} {fmt(means['apex_m'], 11, '.3f')} "
            f"{fmt(means['range_m'], 12, '.3f')} | "
            f"{fmt(dt_change[0], 11, '+.1f')} {fmt(dt_change[1], 8, '+.3f')} {fmt(dt_change[2], 8, '+.3f')} | "
            f"{fmt(mesh_change[0], 12, '+.1f')} {fmt(mesh_change[1], 8, '+.3f')} {fmt(mesh_change[2], 8, '+.3f')} | "
            f"{wall:7.1f}")
    if failures:
        print("flights that failed or did not land:")
        print("\n".join(failures))
    print(header)
    print("\n".join(rows))
    print("what makes the spans (least-squares plane over the ensemble; 'alone': the span that draw alone gives):")
    print("\n".join(effects))
    print(f"total elapsed {elapsed:.1f} s ({len(batch) + len(nominals)} runs, {args.workers} worker(s))")
    print("  ".join(verdicts))


if __name__ == "__main__":
    main()
