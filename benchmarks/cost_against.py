"""What a change costs: a preset's flight timed in this tree and in another commit, alternated.

Wall times on a shared machine wander by ±25 % from minute to minute, and a figure measured before a commit
says nothing about it (the thirteenth session's last commit made a flight three times dearer, unseen for a
session: docs/modelling-log.md, fourteenth session). This script checks the other commit out into a
temporary git worktree, gives each tree its own numba cache, compiles both, then alternates them for
--rounds rounds of --flights flights each, every round in a fresh process per tree. It prints each tree's
wall times (the integration only, as `rtns simulate` reports it), their minima and medians, the ratio of
the minima, and the flight time each tree flew, so that a change meant to be numerically neutral shows
whether it was. Prints measured figures; not a test.

Usage: python benchmarks/cost_against.py REV [--preset NAME] [--set PATH=VALUE ...] [--rounds 3] [--flights 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# run in a fresh interpreter against one tree's sources: flies the preset and prints its walls as JSON
FLIGHTS = """
import json, sys
import rtns
config = rtns.load_config(preset=sys.argv[1], overrides=json.loads(sys.argv[2]))
walls, flight = [], None
for _ in range(int(sys.argv[3])):
    summary = rtns.simulate(config).summary()
    walls.append(summary["wall_time_s"])
    flight = summary["flight_time_s"]
print(json.dumps({"walls": walls, "flight_time_s": flight}))
"""


def fly(tree: Path, cache: Path, preset: str, overrides: list[str], flights: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree / "src"), NUMBA_CACHE_DIR=str(cache))
    done = subprocess.run([sys.executable, "-c", FLIGHTS, preset, json.dumps(overrides), str(flights)],
                          cwd=tree, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"error: the flights in {tree} failed:\n{done.stderr.strip()}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rev", help="the commit to time against (anything git rev-parse takes)")
    parser.add_argument("--preset", default="prototype")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                        help="override a field of the preset in both trees, as rtns simulate --set (repeatable)")
    parser.add_argument("--rounds", type=int, default=3, help="alternations (default 3)")
    parser.add_argument("--flights", type=int, default=3, help="flights per tree per round (default 3)")
    args = parser.parse_args()
    if args.rounds < 1 or args.flights < 1:
        raise SystemExit("error: --rounds and --flights must be at least 1")
    found = subprocess.run(["git", "rev-parse", "--verify", f"{args.rev}^{{commit}}"], cwd=ROOT,
                           capture_output=True, text=True)
    if found.returncode != 0:
        raise SystemExit(f"error: {args.rev!r} is not a commit of {ROOT}")
    commit = found.stdout.strip()

    with tempfile.TemporaryDirectory(prefix="rtns-cost-") as scratch:
        other = Path(scratch) / "tree"
        subprocess.run(["git", "worktree", "add", "--detach", "--quiet", str(other), commit], cwd=ROOT, check=True)
        try:
            trees = {"this tree": (ROOT, Path(scratch) / "cache-this"),
                     commit[:10]: (other, Path(scratch) / "cache-other")}
            for tree, cache in trees.values():  # compile both before any clock runs
                fly(tree, cache, args.preset, args.overrides, 1)
            walls = {name: [] for name in trees}
            flight = {}
            for k in range(args.rounds):
                for name, (tree, cache) in trees.items():
                    run = fly(tree, cache, args.preset, args.overrides, args.flights)
                    walls[name] += run["walls"]
                    flight[name] = run["flight_time_s"]
                    print(f"round {k + 1}: {name:<10} " + " ".join(f"{w:.3f}" for w in run["walls"]) + " s",
                          flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(other)], cwd=ROOT, check=False)

    print(f"\n{args.preset}{' with ' + ' '.join(args.overrides) if args.overrides else ''}: "
          f"{args.rounds} rounds of {args.flights} flights, alternated")
    for name in trees:
        print(f"  {name:<10} min {min(walls[name]):.3f} s, median {statistics.median(walls[name]):.3f} s, "
              f"flight time {flight[name]!r} s")
    this, that = (min(walls[name]) for name in trees)
    print(f"  ratio of the minima, this tree / {commit[:10]}: {this / that:.3f}")


if __name__ == "__main__":
    main()
