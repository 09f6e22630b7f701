"""Cost of one full flight: the paper's numerics against the default step rule, and growth with the mesh.

Prints measured figures (not a test):
  - wall time of one flight with --paper-numerics (RK4, dt = 1e-6 s) and with the default, and their ratio;
  - cost per node per step;
  - key results of each run against a reference at a quarter of the default step (accuracy of each);
  - wall time and cost per node per step at three segment lengths.

Usage: python benchmarks/flight_cost.py [--preset NAME ...] [--skip-paper]   (default: both shipped presets)
"""

from __future__ import annotations

import argparse

import rtns

KEYS = ("flight_time_s", "range_m", "apex_m", "first_bar_release_s", "max_speed_mps")


def run(preset: str, overrides: list[str]):
    result = rtns.simulate(rtns.load_config(preset=preset, overrides=overrides))
    s = result.summary()
    s["cost_ns_per_node_step"] = 1e9 * s["wall_time_s"] / (s["steps"] * s["nodes"])
    return s


def describe(label: str, s: dict, reference: dict | None = None) -> None:
    print(f"{label}: dt {s['dt_s']:.3g} s, {s['steps']} steps, {s['nodes']} nodes, wall {s['wall_time_s']:.3f} s, "
          f"{s['cost_ns_per_node_step']:.1f} ns per node per step")
    for key in KEYS:
        value = s.get(key)
        if value is None:
            continue
        line = f"    {key:<22} {value:10.5g}"
        if reference is not None and reference.get(key) is not None:
            line += f"   vs dt/4 reference: {value - reference[key]:+.3g}"
        print(line)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", action="append", help="repeatable; default: prototype and paper-prototype")
    parser.add_argument("--skip-paper", action="store_true", help="skip the slow dt = 1e-6 s runs")
    args = parser.parse_args()
    for preset in args.preset or ["prototype", "paper-prototype"]:
        benchmark(preset, args.skip_paper)


def benchmark(preset: str, skip_paper: bool) -> None:
    default = run(preset, [])
    reference = run(preset, [f"numerics.dt_s={default['dt_s'] / 4!r}"])
    print(f"== preset {preset}")
    describe("default (stable-step rule)", default, reference)
    describe("reference (dt/4)", reference)
    if not skip_paper:
        paper = run(preset, ["numerics.dt_s=1e-6"])
        describe("paper numerics (RK4, dt = 1e-6 s)", paper, reference)
        print(f"wall-time ratio paper / default: {paper['wall_time_s'] / default['wall_time_s']:.1f}")
    print("mesh growth (default step rule; sections with their own segment length keep it):")
    for ds in (0.25, 0.125, 0.0625):
        s = run(preset, [f"mesh.segment_length_m={ds}"])
        print(f"    ds {ds:6.4f} m: {s['nodes']:4d} nodes, dt {s['dt_s']:.3g} s, wall {s['wall_time_s']:7.3f} s, "
              f"{s['cost_ns_per_node_step']:.1f} ns per node per step")


if __name__ == "__main__":
    main()
