"""Dispersion and design studies (rtns.studies): the distribution grammar, draws, designs, the cases'
Dataset and statistics, refused input; then studies on dask: the same cases with 1 and 2 workers, a worker
killed mid-run, the command interrupted and resumed, the nominal case against a bare rtns.simulate."""

from __future__ import annotations

import filecmp
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from scipy.stats import truncnorm

import rtns
from rtns.cli import main
from rtns.studies import dispersion
from rtns.studies import distributions as dists
from rtns.studies.dataset import cases_dataset, statistics
from rtns.studies.dispersion import dispersion_cases
from rtns.studies.engine import Case, CaseStore, local_cluster
from rtns.studies.fields import nominal_data
from rtns.studies.flight_tests import read_flight_tests
from rtns.studies.sweep import design_cases, parse_parameter

REPO = Path(__file__).resolve().parents[1]
FLIGHT_TESTS = REPO / "tests" / "data" / "flight_tests.json"  # a copy of ../shared/reference's
# prototype on a coarse mesh: a whole flight to landing in ~0.25 s
COARSE = ["mesh.segment_length_m=0.5", "mesh.bar_grading_levels=1", "sections.wire_rope.segment_length_m=0.5"]
SCATTER = ["thrust.scale=normal:1:0.01", "thrust.burn_time_scale=uniform:0.98:1.02",
           "rocket.launch_angle_deg=truncnormal:15:0.3:14.5:15.5", "environment.wind_speed_mps=normal:0:1",
           "environment.wind_direction_deg=uniform:-180:180", "environment.wind_gust_mps=uniform:0:1",
           "sections.net.supporting_bar_mass_kg=normal:1.21:0.02"]
N_CASES, SEED = 8, 5


@pytest.fixture(scope="module")
def nominal():
    return nominal_data(rtns.load_config(preset="prototype"))


# --- the grammar, draws and designs -----------------------------------------------------------------------


def test_command_line_and_toml_declare_the_same_distributions(tmp_path):
    path = tmp_path / "scatter.toml"
    path.write_text('[distributions]\n"thrust.scale" = "normal:1:0.01"\n'
                    'rocket.launch_angle_deg = { kind = "truncnormal", mean = 15, std = 0.3, lo = 14.5, hi = 15.5 }\n'
                    '[distributions.environment]\nwind_speed_mps = "uniform:-2:2"\n')
    from_file = dists.read(path)
    from_line = [dists.parse(text) for text in ("thrust.scale=normal:1:0.01",
                                                "rocket.launch_angle_deg=truncnormal:15:0.3:14.5:15.5",
                                                "environment.wind_speed_mps=uniform:-2:2")]
    assert from_file == from_line
    assert from_line[1].named == {"mean": 15.0, "std": 0.3, "lo": 14.5, "hi": 15.5}


def test_truncated_normal_draws_stay_in_bounds_with_the_truncated_mean_and_std():
    dist = dists.parse("x=truncnormal:1:2:0:1.5")
    draws = np.array([dists.case_values([dist], 11, k)["x"] for k in range(1, 4001)])
    a, b = (0 - 1) / 2, (1.5 - 1) / 2
    mean, std = truncnorm.mean(a, b, loc=1, scale=2), truncnorm.std(a, b, loc=1, scale=2)
    assert draws.min() >= 0 and draws.max() <= 1.5
    assert abs(draws.mean() - mean) < 4 * std / np.sqrt(draws.size)  # 4 standard errors
    assert draws.std(ddof=1) == pytest.approx(std, rel=0.05)


def test_a_case_draws_the_same_whatever_the_number_of_cases(nominal):
    scatter = dists.checked([dists.parse(text) for text in SCATTER], nominal)
    short, long = dispersion_cases(nominal, scatter, 3, SEED), dispersion_cases(nominal, scatter, 6, SEED)
    assert long[:3] == short
    assert short[0].inputs["rocket.launch_angle_deg"] == 15.0 and short[0].inputs["thrust.scale"] == 1.0
    assert len({case.inputs["thrust.scale"] for case in long}) == 6  # every case draws its own


def test_full_factorial_design_is_every_combination_first_parameter_slowest():
    cases = design_cases([parse_parameter("a.x=1,2"), parse_parameter("b.y=0:1:3")], "factorial", None, 0)
    assert [tuple(c.inputs.values()) for c in cases] == [(1, 0), (1, 0.5), (1, 1), (2, 0), (2, 0.5), (2, 1)]


def test_latin_hypercube_puts_one_case_in_every_stratum_of_every_parameter():
    n = 7
    cases = design_cases([parse_parameter("a.x=2:9"), parse_parameter("b.y=-1:1")], "lhs", n, 4)
    x = np.array([c.inputs["a.x"] for c in cases])
    y = np.array([c.inputs["b.y"] for c in cases])
    assert sorted(np.floor((x - 2) / 7 * n).astype(int)) == list(range(n))
    assert sorted(np.floor((y + 1) / 2 * n).astype(int)) == list(range(n))


# --- the Dataset and statistics ------------------------------------------------------------------------------


def _record(case, value, failed=False):
    base = {"case": case, "inputs": {"thrust.scale": 1.0 + case / 100}}
    if failed:
        return base | {"status": "failed", "message": "rocket.mass_kg: Input should be greater than 0"}
    return base | {"status": "ok", "message": "", "summary": {"range_m": value, "flight_time_s": None,
                                                              "stopped": "landed"},
                   "bar_release_times_s": [0.19, None], "curve": {"time_s": [0, 0.01], "x_m": [0, 1], "y_m": [2, 3]}}


def test_dataset_marks_failures_and_statistics_skip_them():
    records = [_record(0, 10.0), _record(1, 1.0), _record(2, 2.0), _record(3, None, failed=True), _record(4, 3.0)]
    ds = cases_dataset(records, {"thrust.scale": "normal:1:0.01"}, {"study": "dispersion"})
    assert ds.failed.values.tolist() == [0, 0, 0, 1, 0]
    assert ds.message.values[3].startswith("rocket.mass_kg")
    assert np.isnan(ds.range_m.values[3]) and np.all(np.isnan(ds.flight_time_s.values))
    assert np.isnan(ds.bar_release_time_s.values[0, 1]) and ds.bar_release_time_s.values[0, 0] == 0.19
    stats = statistics(ds, ds.case.values > 0, nominal_case=0)
    assert stats["failed_cases"] == [3]
    assert stats["nominal"] == {"range_m": 10.0, "flight_time_s": None}
    assert stats["outputs"]["range_m"] == pytest.approx(
        {"count": 3, "mean": 2.0, "std": 1.0, "min": 1.0, "max": 3.0, "span": 2.0,
         "p5": 1.1, "p25": 1.5, "p50": 2.0, "p75": 2.5, "p95": 2.9})
    assert stats["inputs"]["thrust.scale"]["mean"] == pytest.approx(1.0 + (1 + 2 + 4) / 300)


def test_a_case_folder_of_another_study_is_refused(tmp_path):
    store = CaseStore(tmp_path, {"configuration": {"a": 1}})
    store.write({"case": 0, "inputs": {"x": 1.0}, "status": "ok"})
    assert list(store.finished([Case(0, {"x": 1.0})])) == [0]
    with pytest.raises(rtns.ConfigError, match="inputs differ"):
        store.finished([Case(0, {"x": 2.0})])
    with pytest.raises(rtns.ConfigError, match="another study"):
        CaseStore(tmp_path, {"configuration": {"a": 2}})


def test_flight_tests_are_read_as_the_factors_they_measure(tmp_path):
    measured = read_flight_tests(FLIGHT_TESTS)
    assert set(measured) == {"flight_time_s", "apex_m", "range_m", "first_bar_release_s"}  # run labels skipped
    assert measured["range_m"] == json.loads(FLIGHT_TESTS.read_text())["flight_tests"]["range_Xmax_m"]
    bad = tmp_path / "bad.json"
    for text, reason in (('{"runs": [1]}', "flight_tests"), ('{"flight_tests": {"runs": ["#1"]}}', "no list"),
                         ("{", "not readable JSON")):
        bad.write_text(text)
        with pytest.raises(rtns.ConfigError, match=reason):
            read_flight_tests(bad)


# --- refused input -------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "reason"),
    [(["--dist", "thrust.scale"], "expected PATH=KIND:ARGS"),
     (["--dist", "thrust.scale=gauss:1:0.1"], "unknown distribution 'gauss'"),
     (["--dist", "thrust.scale=normal:1"], "normal takes mean:std"),
     (["--dist", "thrust.scale=normal:1:0"], "standard deviation must be positive"),
     (["--dist", "thrust.scale=uniform:1.1:0.9"], "lower bound 1.1 must be below"),
     (["--dist", "rocket.mas_kg=normal:4:0.1"], "rocket.mas_kg: no such field"),
     (["--dist", "sections.nett.length_m=normal:1:0.1"], "no entry named 'nett'"),
     (["--dist", "rocket.tow=normal:1:1"], "not a number"),
     (["--dist", "sections.net.units=normal:6:1"], "whole number, which a distribution cannot draw"),
     (["--dist", "rocket.mass_kg=uniform:-1:5"], "-1 is not a valid rocket.mass_kg"),
     (["--dist", "rocket.launch_angle_deg=truncnormal:15:1:10:95"], "95 is not a valid rocket.launch_angle_deg"),
     (["--dist", "thrust.scale=normal:1:0.1", "--dist", "thrust.scale=uniform:0.9:1.1"], "is varied twice"),
     ([], "at least one distribution"),
     (["--dist", "thrust.scale=normal:1:0.1", "--tests", "missing.json"], "file not found"),
     (["--dist", "thrust.scale=normal:1:0.1", "--workers", "0"], "--workers: at least 1")],
)
def test_bad_dispersion_input_exits_2_with_one_message_and_no_files(tmp_path, capsys, argv, reason):
    out = tmp_path / "out"
    assert main(["dispersion", "--preset", "prototype", "--n", "3", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert reason in err and "Traceback" not in err and err.count("\n") == 1
    assert not (out / "cases.nc").exists() and not any((out / "cases").glob("case-*.json"))


@pytest.mark.parametrize(
    ("argv", "reason"),
    [(["--vary", "rocket.mass_kg=4:5"], "bounds LO:HI are for --design lhs"),
     (["--vary", "rocket.mass_kg=3,4", "--design", "lhs", "--n", "4"], "takes bounds LO:HI"),
     (["--vary", "rocket.mass_kg=4:5", "--design", "lhs"], "--n: a Latin hypercube needs at least 2"),
     (["--vary", "rocket.mass_kg=4:5:1.5"], "COUNT must be a whole number"),
     (["--vary", "rocket.mass_kg=0,4"], "0 is not a valid rocket.mass_kg"),
     (["--vary", "rocket.nose=1,2"], "rocket.nose: no such field")],
)
def test_bad_sweep_input_exits_2_with_one_message(tmp_path, capsys, argv, reason):
    assert main(["sweep", "--preset", "prototype", "--out", str(tmp_path / "out"), *argv]) == 2
    err = capsys.readouterr().err
    assert reason in err and "Traceback" not in err and err.count("\n") == 1


# --- studies on dask -----------------------------------------------------------------------------------------


def _config(*extra):
    return rtns.load_config(preset="prototype", overrides=COARSE + list(extra))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted dispersion, on two workers, with the flight tests beside it."""
    out = tmp_path_factory.mktemp("reference")
    study = dispersion(_config(), SCATTER, N_CASES, SEED, out, workers=2, tests=FLIGHT_TESTS)
    return out, study


@pytest.mark.slow
def test_one_and_two_workers_write_the_same_cases_bit_for_bit(reference, tmp_path):
    out, study = reference
    dispersion(_config(), SCATTER, N_CASES, SEED, tmp_path, workers=1, plots=False)
    assert filecmp.cmp(out / "cases.nc", tmp_path / "cases.nc", shallow=False)
    ds = study.dataset
    assert ds.sizes["case"] == N_CASES and not study.failed
    assert np.all(np.isfinite(ds.range_m.values)) and len(set(ds.range_m.values)) == N_CASES
    stats = json.loads((out / "statistics.json").read_text())
    assert stats["outputs"]["range_m"]["mean"] == pytest.approx(ds.range_m.values[1:].mean(), rel=1e-12)
    assert stats["flight_tests"]["outputs"]["range_m"]["span"] == pytest.approx(39.96 - 39.35)
    for name in ("landing_footprint", "histograms", "ballistic_envelope", "spread"):
        assert (out / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_the_nominal_case_is_a_bare_simulate_of_the_configuration(reference):
    _, study = reference
    summary = rtns.simulate(_config()).summary()
    nominal = study.dataset.sel(case=0)
    for key in ("flight_time_s", "range_m", "apex_m", "max_wire_rope_tension_N", "first_bar_release_s"):
        assert float(nominal[key]) == summary[key], key
    drawn = study.dataset.sel(case=3)
    config = _config(*(f"{path}={float(drawn[path])!r}" for path in json.loads(study.dataset.distributions_json)))
    assert float(drawn.range_m) == rtns.simulate(config).summary()["range_m"]


@pytest.mark.slow
def test_a_worker_killed_mid_run_has_its_cases_retried(reference, tmp_path):
    from distributed import Client

    out, _ = reference
    with local_cluster(2) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)
        run = threading.Thread(target=dispersion, args=(_config(), SCATTER, N_CASES, SEED, tmp_path),
                               kwargs=dict(scheduler=cluster.scheduler_address, plots=False))
        run.start()
        while not any((tmp_path / "cases").glob("case-*.json")):
            time.sleep(0.02)
        finished_at_kill = len(list((tmp_path / "cases").glob("case-*.json")))
        os.kill(next(iter(pids.values())), signal.SIGKILL)
        run.join(timeout=120)
        assert not run.is_alive()
        assert set(client.run(os.getpid).values()) != set(pids.values())  # a worker died and was replaced
    assert finished_at_kill < N_CASES
    assert filecmp.cmp(out / "cases.nc", tmp_path / "cases.nc", shallow=False)


@pytest.mark.slow
def test_an_interrupted_command_resumes_and_equals_the_uninterrupted_run(reference, tmp_path):
    out, _ = reference
    argv = ["dispersion", "--preset", "prototype", *(f"--set={item}" for item in COARSE), "--n", str(N_CASES),
            "--seed", str(SEED), "--out", str(tmp_path), "--workers", "2", "--no-plots", "--quiet",
            *(f"--dist={item}" for item in SCATTER)]
    code = "import sys; from rtns.cli import main; sys.exit(main())"
    env = os.environ | {"PYTHONPATH": str(REPO / "src")}
    process = subprocess.Popen([sys.executable, "-c", code, *argv], env=env, stderr=subprocess.PIPE, text=True)
    while not any((tmp_path / "cases").glob("case-*.json")) and process.poll() is None:
        time.sleep(0.02)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    kept = len(list((tmp_path / "cases").glob("case-*.json")))
    assert process.returncode == 130 and "rerun the same command to resume" in err, err
    assert 0 < kept < N_CASES and not (tmp_path / "cases.nc").exists()
    assert main(argv) == 0
    assert filecmp.cmp(out / "cases.nc", tmp_path / "cases.nc", shallow=False)


@pytest.mark.slow
def test_failed_cases_are_recorded_with_their_message_and_the_others_fly(tmp_path):
    study = dispersion(_config("numerics.t_end_s=0.05"), ["rocket.mass_kg=normal:1:2"], 8, 2, tmp_path,
                       workers=1, plots=False)
    ds = study.dataset
    negative = ds["rocket.mass_kg"].values <= 0
    assert 0 < negative.sum() < 8  # the seed gives both
    assert ds.failed.values.tolist() == negative.astype(int).tolist()
    assert all("rocket.mass_kg" in message for message in ds.message.values[negative])
    assert np.all(np.isfinite(ds.apex_m.values[~negative])) and np.all(np.isnan(ds.apex_m.values[negative]))


@pytest.mark.slow
def test_sweep_reaches_the_flight_and_plots_outputs_against_parameters(tmp_path):
    assert main(["sweep", "--preset", "prototype", *(f"--set={item}" for item in COARSE), "--t-end", "0.25",
                 "--vary", "thrust.scale=0.95,1,1.05", "--vary", "rocket.launch_angle_deg=14,16",
                 "--plot", "max_speed_mps", "--workers", "1", "--quiet", "--out", str(tmp_path)]) == 0
    ds = xr.load_dataset(tmp_path / "cases.nc")
    assert ds["thrust.scale"].values.tolist() == [0.95, 0.95, 1.0, 1.0, 1.05, 1.05]
    speed = ds.max_speed_mps.values.reshape(3, 2)
    assert np.all(np.diff(speed, axis=0) > 0)  # more thrust, faster, at either angle
    bare = rtns.simulate(_config("numerics.t_end_s=0.25", "rocket.launch_angle_deg=16.0")).summary()
    assert speed[1, 1] == bare["max_speed_mps"]
    assert (tmp_path / "sweep_max_speed_mps.png").read_bytes()[:4] == b"\x89PNG"
