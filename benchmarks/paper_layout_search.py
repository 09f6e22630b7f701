"""Is there a layout under which the paper's model (`paper-prototype`) does what the paper reports for it?

Prints measured figures (not a test). The paper gives no geometry; this samples the layout it leaves open
(a Latin hypercube over the ranges in SPACE, each a container a person could build), flies every layout once
with the paper's model unchanged, and reports:
  - how many layouts the statics refuse, how many flights turn past the vertical (pitch above 90° or below
    −90° at some time), how many land behind the launcher;
  - the flight time, apex, range and first-bar release t_w of every flight against what the paper's own
    simulation gave (docs/experiments/paper-model-targets.toml: the paper's published errors applied to the
    six tests of flight_tests.json, ± half the tests' spread), and how many flights fall inside each band;
  - after burnout (1.85 s to the retaining rope's snatch or the landing) the rocket's pitch-rate rms: the
    paper's model "reaches a stable gliding state without any oscillation", i.e. a small rms;
  - the --best layouts by misfit (rms of (value − target)/band over the four numbers), each rerun with dt/2,
    every segment halved (rtns.analysis.convergence.halved) and the launcher 1 mm further forward: the
    change of each number against its band says whether the hit is the layout's or the step's.

Usage: python benchmarks/paper_layout_search.py [--n 140] [--seed 1] [--best 3] [--out FILE.jsonl]
Cost: about 2 s per flight on the shared 2-core machine (n + 3·best flights, the halved mesh ~4×).
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.stats import qmc

import rtns
from rtns.analysis.campaign import read_campaign
from rtns.analysis.convergence import halved

# What the paper's own simulation gave (its published errors applied to the six tests of flight_tests.json),
# as a campaign of two "runs" at that number ± half the tests' spread: TARGET is their mean, BAND their half
# difference. A simulation within BAND has errors against the tests that overlap the paper's by at least half.
TARGETS_FILE = Path(__file__).resolve().parents[1] / "docs" / "experiments" / "paper-model-targets.toml"
_pairs = {k: sorted(v.values()) for k, v in read_campaign(TARGETS_FILE).factors.items()}
TARGET = {k: (lo + hi) / 2 for k, (lo, hi) in _pairs.items()}
BAND = {k: (hi - lo) / 2 for k, (lo, hi) in _pairs.items()}
GLIDE_START_S = 1.85  # just after burnout (1.8 s)

# (name, dotted path, low, high); "dy" is the launcher's centroid height above the rails.
SPACE = [
    ("cx", "rocket.centroid_x_m", 0.3, 4.0),              # launcher 0.3–4 m in front of the first bar
    ("dy", None, -1.0, 1.5),                               # centroid 1 m below to 1.5 m above the rails
    ("rail", "container.rail_height_m", 1.5, 3.0),         # rails on a tractor bed or a stand
    ("sp", "container.bar_spacing_m", 0.2, 1.0),
    ("wire", "sections.wire_rope.length_m", 1.0, 8.0),
    ("ft", "sections.front_transition.length_m", 0.5, 2.0),
    ("bt", "sections.back_transition.length_m", 0.5, 2.0),
    ("unit", "sections.net.length_m", 3.6, 6.0),           # 24 transverse belts at a 0.15–0.25 m mesh
    ("ret", "sections.retaining_rope.length_m", 5.0, 20.0),
    ("fix", "fixing_point.x_m", -15.0, -2.0),
    ("l0", "rocket.centroid_to_tail_m", 0.15, 0.35),       # radius of gyration √(J0/m) = 0.144 m
    ("mu", "release.rail_friction_coefficient", 0.0, 0.5),  # bare "> 0" rule to a dry steel-on-steel friction
]


def overrides(p: dict[str, float]) -> list[str]:
    items = [f"{path}={p[name]!r}" for name, path, _, _ in SPACE if path]
    return items + [f"rocket.centroid_y_m={p['rail'] + p['dy']!r}"]


def measure(config) -> dict:
    """The four numbers, the peak wire-rope tension and its largest value within 30 ms before to 60 ms after
    t_w, the pitch extremes and the post-burnout pitch-rate rms; or the reason the layout failed."""
    try:
        result = rtns.simulate(config)
    except (rtns.SimulationError, rtns.ConfigError) as err:
        return {"error": str(err).splitlines()[0][:120]}
    s, ds = result.summary(), result.dataset
    t = ds.time.values
    out = {k: s[k] for k in (*TARGET, "max_wire_rope_tension_N", "retaining_rope_taut_s", "dt_s")}
    pitch, rate, tow = ds.rocket_pitch_deg.values, ds.rocket_pitch_rate_deg_per_s.values, ds.tension.values[:, 0]
    out["pitch_min"], out["pitch_max"] = float(pitch.min()), float(pitch.max())
    tw = s["first_bar_release_s"]
    near = (t > tw - 0.03) & (t < tw + 0.06) if tw is not None else np.zeros(t.size, bool)
    out["tension_near_tw_N"] = float(tow[near].max()) if near.any() else None
    end = min(v for v in (s["retaining_rope_taut_s"], s["flight_time_s"], t[-1]) if v is not None)
    glide = (t > GLIDE_START_S) & (t < end)
    out["glide_rate_rms"] = float(np.sqrt(np.mean(rate[glide] ** 2))) if glide.sum() > 20 else None
    return out


def misfit(m: dict) -> float:
    if "error" in m or any(m.get(k) is None for k in TARGET):
        return math.inf
    return math.sqrt(sum(((m[k] - v) / BAND[k]) ** 2 for k, v in TARGET.items()) / len(TARGET))


def line(m: dict) -> str:
    if "error" in m:
        return m["error"]
    f = lambda v, d=2: "–" if v is None else f"{v:.{d}f}"
    return (f"T {f(m['flight_time_s'])} s, apex {f(m['apex_m'])} m, range {f(m['range_m'], 1)} m, "
            f"t_w {f(m['first_bar_release_s'], 3)} s, tension max {m['max_wire_rope_tension_N'] / 1e3:.0f} kN "
            f"(near t_w {(m['tension_near_tw_N'] or 0) / 1e3:.0f} kN), pitch {m['pitch_min']:.0f}…"
            f"{m['pitch_max']:.0f}°, glide rate rms {f(m['glide_rate_rms'], 0)} °/s, misfit {misfit(m):.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=140)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--best", type=int, default=3)
    ap.add_argument("--out", default=None, help="also write every flight as a JSON line here")
    args = ap.parse_args()
    warnings.simplefilter("ignore", rtns.RunWarning)
    base = rtns.load_config(preset="paper-prototype")
    print("paper-prototype as shipped:", line(measure(base)), flush=True)

    flights, t0 = [], time.time()
    for row in qmc.LatinHypercube(d=len(SPACE), seed=args.seed).random(args.n):
        p = {name: float(lo + u * (hi - lo)) for (name, _, lo, hi), u in zip(SPACE, row)}
        try:
            m = measure(rtns.load_config(preset="paper-prototype", overrides=overrides(p)))
        except rtns.ConfigError as err:
            m = {"error": str(err).splitlines()[-1][:120]}
        flights.append((p, m))
    if args.out:
        with open(args.out, "w") as f:
            f.writelines(json.dumps({"layout": p, "measured": m}) + "\n" for p, m in flights)
    flown = [m for _, m in flights if "error" not in m]
    print(f"\n{args.n} layouts (Latin hypercube, seed {args.seed}) in {time.time() - t0:.0f} s: "
          f"{args.n - len(flown)} refused by the statics, {len(flown)} flown")
    col = lambda k: np.array([np.nan if m.get(k) is None else m[k] for m in flown], float)
    flip = (col("pitch_max") > 90) | (col("pitch_min") < -90)
    print(f"turned past the vertical: {flip.sum()}; landed behind the launcher: {(col('range_m') < 0).sum()}")
    g = col("glide_rate_rms")
    print(f"pitch-rate rms after burnout ({(~np.isnan(g)).sum()} flights still flying at 1.85 s): "
          f"min {np.nanmin(g):.0f}, median {np.nanmedian(g):.0f} °/s")
    inside = np.ones(len(flown), bool)
    for k, v in TARGET.items():
        x = col(k)
        ok = np.abs(x - v) <= BAND[k]
        inside &= ok
        print(f"  {k:22s} target {v:7.3f} ± {BAND[k]:.3f}: flights {np.nanmin(x):8.3f} … {np.nanmax(x):8.3f} "
              f"(median {np.nanmedian(x):.3f}), inside the band {ok.sum()}")
    print(f"inside all four bands: {inside.sum()}")

    ranked = sorted((misfit(m), i) for i, (_, m) in enumerate(flights) if "error" not in m)[: args.best]
    for rank, (_, i) in enumerate(ranked, 1):
        p, m = flights[i]
        print(f"\nbest {rank}: " + ", ".join(f"{k} {v:.3f}" for k, v in p.items()))
        print("  base       ", line(m))
        layout = lambda extra=(): rtns.load_config(preset="paper-prototype", overrides=overrides(p) + list(extra))
        checks = {  # a later override of the same path wins
            "dt/2       ": layout([f"numerics.dt_s={m['dt_s'] / 2!r}"]),  # half the step the rule chose
            "mesh halved": halved(layout()),
            "x + 1 mm   ": layout([f"rocket.centroid_x_m={p['cx'] + 1e-3!r}"]),
        }
        for name, variant in checks.items():
            v = measure(variant)
            moved = ", ".join(f"{k} {v[k] - m[k]:+.3f} ({abs(v[k] - m[k]) / BAND[k]:.1f} bands)"
                              for k in TARGET if v.get(k) is not None and m.get(k) is not None)
            print(f"  {name}", line(v), "\n              moved:", moved or "–")


if __name__ == "__main__":
    main()
