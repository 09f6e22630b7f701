"""Run the cases of a study on dask.distributed, each case's record kept on disk as it finishes.

A case is the nominal configuration with some fields set (:mod:`rtns.studies.fields`). Cases run on a
``LocalCluster`` of worker processes on this machine (one thread each: a flight is one numba loop), or on an
existing cluster given by its scheduler's address. The client writes each case's record, one JSON file in
``OUT/cases/``, atomically as its result arrives, so a study that is interrupted resumes where it stopped:
the records on disk are kept, if they belong to the same study (the same nominal configuration, rtns version
and curve sampling, checked against ``OUT/cases/study.json``, and the same inputs case by case).

A case that fails (a configuration the schema refuses, a run that blows up, any error inside the run) is
recorded with its message and the others go on. A worker that dies (killed, out of memory) has its cases
rescheduled by dask on the others; a case that has killed ``distributed.scheduler.allowed-failures``
workers (3 by default) is recorded as lost, and run again when the study is resumed.

Numba caches its compiled kernels on disk (``cache=True``). Before the cases, one worker whose kernels are
not loaded yet flies a few steps of the nominal configuration (compiling them, or loading the cache); the
other cold workers then load what it cached, so a fresh machine compiles once, not once per worker.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np

import rtns
from rtns.config.loading import ConfigError
from rtns.results.files import atomic_write
from rtns.simulation import SimulationError, simulate
from rtns.studies.fields import with_values

CASES_FOLDER = "cases"
# summary entries that are not factors of the flight (wall time differs run to run; the rest is text or
# nested, taken apart below)
NOT_FACTORS = {"name", "model", "integrator", "step_rule", "wall_time_s", "events", "energy", "laid_out",
               "bar_release_times_s"}
SCHEDULER_TIMEOUT_S = 15


@dataclass(frozen=True)
class Case:
    index: int
    inputs: dict[str, float]  # dotted path -> value


def summary_factors(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The scalar results of a flight (None where it has none, e.g. no landing), its energy account as
    ``energy_*``, and how it stopped."""
    factors = {key: value for key, value in summary.items()
               if key not in NOT_FACTORS and (value is None or isinstance(value, (int, float)))}
    factors.update({f"energy_{key}": value for key, value in summary["energy"].items()})
    return factors


def ballistic_curve(dataset, interval_s: float) -> dict[str, list[float]] | None:
    """The rocket centroid every ``interval_s`` and at the end of the run (the landing, interpolated)."""
    if "rocket_x" not in dataset:
        return None
    t = dataset.time.values
    times = np.append(interval_s * np.arange(int(np.ceil(t[-1] / interval_s))), t[-1])
    return {"time_s": times.tolist(), "x_m": np.interp(times, t, dataset.rocket_x.values).tolist(),
            "y_m": np.interp(times, t, dataset.rocket_y.values).tolist()}


def fly(nominal: Mapping[str, Any], case: Case, curve_interval_s: float) -> dict[str, Any]:
    """One case, on a worker: its record (inputs, status, message, summary factors, ballistic curve)."""
    started = time.perf_counter()
    record: dict[str, Any] = {"case": case.index, "inputs": case.inputs}
    try:
        result = simulate(with_values(nominal, case.inputs))
    except (ConfigError, SimulationError) as err:
        return record | {"status": "failed", "message": str(err), "elapsed_s": time.perf_counter() - started}
    except Exception as err:  # noqa: BLE001 - an error in one case of thousands is that case's result
        return record | {"status": "failed", "message": f"{type(err).__name__}: {err}",
                         "elapsed_s": time.perf_counter() - started}
    summary = result.summary()
    return record | {
        "status": "ok",
        "message": "",
        "summary": summary_factors(summary),
        "bar_release_times_s": summary["bar_release_times_s"],
        "curve": ballistic_curve(result.dataset, curve_interval_s),
        "elapsed_s": time.perf_counter() - started,
    }


def warm_up(nominal: Mapping[str, Any]) -> str:
    """Compile (or load from numba's cache) the kernels in this process: a few steps of the nominal
    configuration. Returns the version of rtns this process runs."""
    with contextlib.suppress(ConfigError, SimulationError):  # the kernels are loaded before a run can fail
        config = with_values(nominal, {})
        simulate(with_values(nominal, {"numerics.t_end_s": config.numerics.output_interval_s}))
    return rtns.__version__


def kernels_loaded() -> bool:
    from rtns.core import integrators

    return bool(integrators.advance.signatures)


class CaseStore:
    """The records of a study's cases, ``OUT/cases/case-000017.json``, beside ``study.json``."""

    def __init__(self, out: Path, study: Mapping[str, Any]):
        self.folder = Path(out) / CASES_FOLDER
        marker = self.folder / "study.json"
        text = json.dumps(study, sort_keys=True, indent=1) + "\n"
        if marker.exists():
            if json.dumps(json.loads(marker.read_text()), sort_keys=True, indent=1) + "\n" != text:
                raise ConfigError(
                    f"{self.folder} holds the cases of another study (another configuration, rtns version or "
                    f"curve sampling): give another --out, or delete {self.folder} to start afresh"
                )
        else:
            atomic_write(marker, lambda tmp: tmp.write_text(text))

    def path(self, index: int) -> Path:
        return self.folder / f"case-{index:06d}.json"

    def finished(self, cases: list[Case]) -> dict[int, dict[str, Any]]:
        """Records already on disk for these cases (lost ones excepted: they run again)."""
        found = {}
        for case in cases:
            path = self.path(case.index)
            if not path.exists():
                continue
            record = json.loads(path.read_text())
            if record["inputs"] != case.inputs:
                raise ConfigError(
                    f"{path} holds case {case.index} of another study (its inputs differ): give another --out, "
                    f"or delete {self.folder} to start afresh"
                )
            if record["status"] != "lost":
                found[case.index] = record
        return found

    def write(self, record: Mapping[str, Any]) -> None:
        text = json.dumps(record) + "\n"
        atomic_write(self.path(record["case"]), lambda tmp: tmp.write_text(text))


def run_cases(nominal: Mapping[str, Any], cases: list[Case], out: Path, *, workers: int | None = None,
              scheduler: str | None = None, curve_interval_s: float = 0.01, progress: bool = False,
              label: str = "cases") -> list[dict[str, Any]]:
    """Every case's record, in case order: those on disk from an earlier, interrupted run of the same study,
    the others flown on the cluster."""
    study = {"configuration": nominal, "rtns_version": rtns.__version__, "curve_interval_s": curve_interval_s}
    store = CaseStore(out, study)
    records = store.finished(cases)
    todo = [case for case in cases if case.index not in records]
    if todo:
        from distributed import KilledWorker, as_completed
        from tqdm import tqdm

        with _client(workers, scheduler) as client:
            warm_up_workers(client, nominal)
            futures = {client.submit(fly, nominal, case, curve_interval_s, pure=False): case for case in todo}
            with tqdm(total=len(cases), initial=len(cases) - len(todo), unit="case", desc=label,
                      disable=not progress) as bar:
                for future in as_completed(futures):
                    case = futures[future]
                    try:
                        record = future.result()
                    except KilledWorker as err:
                        record = {"case": case.index, "inputs": case.inputs, "status": "lost",
                                  "message": f"the case killed its worker too many times: {err}"}
                    store.write(record)
                    records[case.index] = record
                    if record["status"] != "ok" and progress:
                        bar.write(f"case {case.index} {record['status']}: {record['message']}")
                    bar.update()
    return [records[case.index] for case in cases]


def default_workers() -> int:
    return len(os.sched_getaffinity(0))


@contextlib.contextmanager
def _client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    from distributed import Client

    if scheduler is not None and workers is not None:
        raise ConfigError("--workers starts a cluster on this machine, --scheduler uses another: give one")
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
        except OSError as err:
            raise ConfigError(f"--scheduler {scheduler}: cannot reach the scheduler: {err}") from None
        with client:
            yield client
        return
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers: at least 1, got {workers}")
    with local_cluster(workers or default_workers()) as cluster, Client(cluster) as client:
        yield client


# Dask's defaults for a local cluster that flies cases, measured on prototype with two shared cores:
LOCAL_CLUSTER_CONFIG = {
    # the nanny's MALLOC_TRIM_THRESHOLD_=65536 hands freed memory back at once: a flight allocates and frees
    # tens of MB, and the page faults cost it 8-10 % more CPU (5.7 against 5.2 s for three flights)
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    # the monitors (event-loop tick, system and memory sampling, the task profiler every 10 ms) and work
    # stealing, which the scheduler's queuing makes needless for tasks that all cost alike: an idle
    # 2-worker cluster took 13 % of a core, 2.4 % without them
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.worker.profile.enabled": False,
    "distributed.scheduler.work-stealing": False,
}


def local_cluster(workers: int):
    """Worker processes on this machine, one thread each, quiet, no dashboard, dask tuned as
    LOCAL_CLUSTER_CONFIG says; the scheduler's HTTP endpoint on a free port (another study may hold 8787)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                            scheduler_kwargs={"dashboard_address": ":0"}, silence_logs=logging.ERROR)


def warm_up_workers(client, nominal: Mapping[str, Any]) -> None:
    """Load the kernels on every worker, compiling them once (see the module's note)."""
    loaded = client.run(kernels_loaded)
    cold = [address for address, ready in loaded.items() if not ready]
    if not cold:
        return
    try:
        versions = [client.submit(warm_up, nominal, workers=cold[:1], allow_other_workers=False,
                                  pure=False).result()]
        versions += client.gather([client.submit(warm_up, nominal, workers=[address], allow_other_workers=False,
                                                 pure=False) for address in cold[1:]])
    except ImportError as err:
        raise ConfigError(f"the workers cannot run rtns: {err}") from None
    if set(versions) != {rtns.__version__}:
        raise ConfigError(f"the workers run rtns {', '.join(sorted(set(versions)))}, this client "
                          f"{rtns.__version__}: install the same version on both")
