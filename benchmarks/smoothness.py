"""How smooth is a flight in its inputs? Flight time, range and apex under small shifts of the launcher.

A flight whose events fall on the steps (a stowed node enters, a bar is released, an element goes slack)
answers a small change of its inputs with a jump wherever an event moves to the next step. This script flies
a preset with the launcher (the rocket's centroid) moved up by k·shift, k = 0 … n, fits a line to each result
against the shift and prints the results, the fit's slope, the rms and largest residual about it, and the
largest jump between neighbouring flights. A smooth response has residuals far below the slope's effect; the
eleventh session's payout (a bar entering up to a step late) jumped by 1.5 ms between two flights 17 µm apart
(docs/modelling-log.md, twelfth session). Prints measured figures; not a test.

Usage: python benchmarks/smoothness.py [--preset NAME] [--set PATH=VALUE ...] [--shift M] [--n N]
"""

from __future__ import annotations

import argparse

import numpy as np

import rtns

KEYS = (("flight_time_s", 1e3, "ms"), ("range_m", 1e3, "mm"), ("apex_m", 1e3, "mm"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="prototype")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                        help="override a field of the preset, as rtns simulate --set (repeatable)")
    parser.add_argument("--shift", type=float, default=1.7e-5, help="launcher shift between flights, m")
    parser.add_argument("--n", type=int, default=12, help="shifted flights besides the base one")
    args = parser.parse_args()

    config = rtns.load_config(preset=args.preset, overrides=args.overrides)
    height = config.rocket.centroid_y_m
    shifts = args.shift * np.arange(args.n + 1)
    rows = []
    for shift in shifts:
        moved = rtns.load_config(preset=args.preset,
                                 overrides=args.overrides + [f"rocket.centroid_y_m={float(height + shift)!r}"])
        summary = rtns.simulate(moved).summary()
        rows.append([summary[key] for key, _, _ in KEYS])
    values = np.array(rows)
    np.set_printoptions(linewidth=200)
    print(f"== {args.preset} {' '.join(args.overrides)}: launcher up by 0 … {shifts[-1] * 1e3:.3g} mm "
          f"in {args.n} steps of {args.shift * 1e6:.3g} µm")
    for column, (key, scale, unit) in enumerate(KEYS):
        change = (values[:, column] - values[0, column]) * scale
        slope, intercept = np.polyfit(shifts, change, 1)
        residual = change - (slope * shifts + intercept)
        print(f"  {key:<14} changes ({unit}) {np.array2string(change, precision=3, separator=', ')}")
        print(f"  {'':<14} slope {slope * 1e-3:+.4g} {unit}/mm, residual rms {residual.std():.3g} {unit}, "
              f"largest {np.abs(residual).max():.3g} {unit}, largest jump between neighbours "
              f"{np.abs(np.diff(change)).max():.3g} {unit}")


if __name__ == "__main__":
    main()
