"""Dispersion throughput: flights per minute of `rtns.studies.dispersion` on 1 and 2 dask workers, and its
overhead against a bare loop of `rtns.simulate` over the same cases.

Prints measured figures (not a test). Each round flies the same --n cases (case 0 nominal, the others with
thrust.scale ~ N(1, 0.01) and the launch angle ~ N(15°, 0.2°)) three ways, interleaved so that a change in
the machine's load hits all three alike:
  - bare: `rtns.simulate(...).summary()` on each case's configuration in a loop, in this process;
  - 1 worker and 2 workers: `dispersion(..., scheduler=ADDRESS)` on a LocalCluster of that many worker
    processes, started before the rounds and warmed (kernels loaded from numba's cache), into a fresh folder
    each time (no resuming): the client's connection, the per-case records, cases.nc and statistics.json are
    counted, the cluster's start and the first compilation are not.
Figures: the median over the rounds of each way's wall time; flights per minute; the 2-worker speed-up over
1 worker (aim ≥ 1.8); the overhead of 1 worker over the bare loop (aim < 10 %). The load average (`uptime`)
is printed before, after and with every round: on a shared machine other work takes cores from the workers.
So each way's CPU time is printed too (this process's, which holds the scheduler, plus every worker
process's): the overhead in CPU seconds does not depend on what else the machine runs, and CPU over wall
time says how many cores a way got (2 workers on an idle machine: close to 2).

Usage: python benchmarks/dispersion_throughput.py [--preset prototype] [--n 8] [--rounds 2] [--set PATH=VALUE]
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import tempfile
import time

import rtns
from rtns.studies import dispersion
from rtns.studies.distributions import checked, parse
from rtns.studies.dispersion import dispersion_cases
from rtns.studies.engine import local_cluster, warm_up, warm_up_workers
from rtns.studies.fields import nominal_data, with_values

SCATTER = ["thrust.scale=normal:1:0.01", "rocket.launch_angle_deg=normal:15:0.2"]
SEED = 1


def load() -> str:
    return "load average " + ", ".join(f"{value:.2f}" for value in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="prototype")
    parser.add_argument("--n", type=int, default=8, help="cases per measurement (default 8)")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved rounds (default 2)")
    parser.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    args = parser.parse_args()
    from distributed import Client

    logging.getLogger("distributed").setLevel(logging.ERROR)  # the clusters' closing chatter

    config = rtns.load_config(preset=args.preset, overrides=args.set)
    nominal = nominal_data(config)
    cases = dispersion_cases(nominal, checked([parse(text) for text in SCATTER], nominal), args.n, SEED)
    print(f"== {args.preset}, {args.n} cases per measurement, {args.rounds} rounds; {os.cpu_count()} cores; "
          f"{load()} before")
    warm_up(nominal)
    clusters = {workers: local_cluster(workers) for workers in (1, 2)}
    clients = {workers: Client(cluster) for workers, cluster in clusters.items()}
    try:
        for workers, client in clients.items():
            warm_up_workers(client, nominal)
        times: dict[str, list[float]] = {"bare loop": [], "1 worker": [], "2 workers": []}
        cpu: dict[str, list[float]] = {way: [] for way in times}
        for round_ in range(args.rounds):
            started, cpu_started = time.perf_counter(), time.process_time()
            for case in cases:
                rtns.simulate(with_values(nominal, case.inputs)).summary()
            times["bare loop"].append(time.perf_counter() - started)
            cpu["bare loop"].append(time.process_time() - cpu_started)
            for workers, cluster in clusters.items():
                way = f"{workers} worker{'s' if workers > 1 else ''}"
                with tempfile.TemporaryDirectory() as out:
                    workers_cpu = sum(clients[workers].run(time.process_time).values())
                    started, cpu_started = time.perf_counter(), time.process_time()
                    dispersion(config, SCATTER, args.n, SEED, out, scheduler=cluster.scheduler_address, plots=False)
                    times[way].append(time.perf_counter() - started)
                    cpu[way].append(time.process_time() - cpu_started
                                    + sum(clients[workers].run(time.process_time).values()) - workers_cpu)
            print(f"round {round_ + 1}: " + ", ".join(f"{way} {values[-1]:.1f} s (CPU {cpu[way][-1]:.1f} s)"
                                                        for way, values in times.items()) + f"; {load()}")
    finally:
        for workers in clusters:
            clients[workers].close()
            clusters[workers].close()
    median = {way: statistics.median(values) for way, values in times.items()}
    median_cpu = {way: statistics.median(values) for way, values in cpu.items()}
    for way, wall in median.items():
        print(f"{way:<10} {wall:7.2f} s  {60 * args.n / wall:6.1f} flights/min  CPU {median_cpu[way]:6.2f} s, "
              f"{median_cpu[way] / wall:.2f} cores busy")
    print(f"2 workers / 1 worker speed-up: {median['1 worker'] / median['2 workers']:.2f} (aim >= 1.8)")
    print(f"overhead of 1 worker against the bare loop: "
          f"{100 * (median['1 worker'] / median['bare loop'] - 1):+.1f} % wall (aim < 10 %), "
          f"{100 * (median_cpu['1 worker'] / median_cpu['bare loop'] - 1):+.1f} % CPU; 2 workers "
          f"{100 * (median_cpu['2 workers'] / median_cpu['bare loop'] - 1):+.1f} % CPU")
    print(f"{load()} after")


if __name__ == "__main__":
    main()
