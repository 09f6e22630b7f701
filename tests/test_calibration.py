"""Calibration: the misfit and the identifiability checks by hand, and on a short, coarse prototype flight the
recovery of a thrust and launch angle from synthetic tests the simulator made itself, with noise; the rerun
resumes from the cache, an interruption keeps the best found."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.optimize

import rtns
from rtns.analysis.calibration import (MISSING_RESIDUAL, Misfit, Parameter, Target, calibrate,
                                       identifiability_warnings, write_calibration)
from rtns.analysis.campaign import read_campaign
from rtns.cli import main
from rtns.config.loading import ConfigError

# the first bar leaves at 0.19 s; v_x and v_y peak just before it
SHORT = ["mesh.segment_length_m=0.5", "sections.wire_rope.segment_length_m=0.5", "mesh.bar_grading_levels=1",
         "numerics.t_end_s=0.25"]
TRUTH = {"thrust.thrust_N": 1250.0, "rocket.launch_angle_deg": 16.0}
VARY = [Parameter("thrust.thrust_N", 1100.0, 1400.0), Parameter("rocket.launch_angle_deg", 12.0, 18.0)]
TARGETS = [Target("max_vx_mps"), Target("max_vy_mps")]


def _campaign(tmp_path, values: dict[str, list[float]]):
    runs = [f"r{k}" for k in range(len(next(iter(values.values()))))]
    path = tmp_path / "tests.json"
    path.write_text(json.dumps({"flight_tests": {"runs": runs, **values}}))
    return read_campaign(path)


def test_parse_parameters_and_targets():
    assert Parameter.parse("rocket.mass_kg=3.5:4.5") == Parameter("rocket.mass_kg", 3.5, 4.5)
    assert Target.parse("apex_m=2") == Target("apex_m", 2.0)
    assert Target.parse("range_m") == Target("range_m", 1.0)
    for bad in ("rocket.mass_kg=4.5:3.5", "rocket.mass_kg", "rocket.mass_kg=a:b", "=1:2"):
        with pytest.raises(ConfigError, match="--vary"):
            Parameter.parse(bad)
    for bad in ("apogee_m", "apex_m=-1", "apex_m=x"):
        with pytest.raises(ConfigError, match="--target"):
            Target.parse(bad)


def test_misfit_in_units_of_the_tests_scatter(tmp_path):
    campaign = _campaign(tmp_path, {"apex_m": [1.0, 2.0, 3.0], "range_m": [40.0, 40.0, 40.0]})
    misfit = Misfit(campaign, [Target("apex_m", 2.0), Target("range_m")])
    assert misfit.means == [2.0, 40.0]
    assert misfit.scales == pytest.approx([1.0, 0.4])  # sample σ; 1 % of the mean where the runs agree
    residuals = misfit.residuals({"factors": {"apex_m": 2.5, "range_m": 39.0}})
    assert residuals == pytest.approx([1.0, -2.5])
    assert misfit.residuals({"error": "blew up"}) == pytest.approx([MISSING_RESIDUAL] * 2)
    with pytest.raises(ConfigError, match="gives no value"):
        Misfit(campaign, [Target("flight_time_s")])


def test_identifiability_warnings():
    a, b = Parameter("a", 0.0, 1.0), Parameter("b", 0.0, 10.0)
    assert identifiability_warnings([a, b], np.array([[3.0, 0.0], [0.0, 0.5]])) == []
    flat = identifiability_warnings([a, b], np.array([[3.0, 0.001], [1.0, 0.005]]))
    assert len(flat) == 1 and "b is not identifiable: flat" in flat[0]
    tied = identifiability_warnings([a, b], np.array([[1.0, 0.1], [2.0, 0.2001]]))
    assert any("correlated" in w for w in tied)


@pytest.fixture(scope="module")
def synthetic_tests(tmp_path_factory):
    """Four noisy 'runs' (0.3 %) of the short flight at TRUTH."""
    truth = rtns.simulate(rtns.load_config(
        preset="prototype", overrides=SHORT + [f"{k}={v!r}" for k, v in TRUTH.items()])).summary()
    rng = np.random.default_rng(3)
    values = {name: list(truth[name] * (1 + 0.003 * rng.standard_normal(4))) for name in ("max_vx_mps", "max_vy_mps")}
    return _campaign(tmp_path_factory.mktemp("campaign"), values)


@pytest.mark.slow
def test_recovers_known_parameters_and_resumes(synthetic_tests, tmp_path):
    base = rtns.load_config(preset="prototype", overrides=SHORT)
    options = dict(workers=2, popsize=4, maxiter=3, local_evaluations=8, progress=False)
    found = calibrate(base, synthetic_tests, VARY, TARGETS, tmp_path, **options)
    numbers = found.numbers()
    assert found.stage == "done" and not found.interrupted
    thrust, angle = found.best
    sd = numbers["uncertainty"]
    assert abs(thrust - TRUTH["thrust.thrust_N"]) < max(3 * sd["thrust.thrust_N"], 5.0)
    assert abs(thrust - TRUTH["thrust.thrust_N"]) < 0.02 * TRUTH["thrust.thrust_N"]
    assert abs(angle - TRUTH["rocket.launch_angle_deg"]) < 0.5
    assert numbers["misfit_after"] < 1.0 < numbers["misfit_before"]  # within the scatter, from far off it
    assert numbers["warnings"] == []
    # thrust speeds the rocket along; the angle turns v_x into v_y
    assert numbers["sensitivities"]["max_vx_mps"]["thrust.thrust_N"] > 0
    assert numbers["sensitivities"]["max_vy_mps"]["rocket.launch_angle_deg"] > 0

    written = {p.name for p in write_calibration(found, base, tmp_path / "out", "rtns calibrate ...")}
    assert {"calibrated.toml", "calibration.json", "calibration.md", "report.html"} <= written
    calibrated = rtns.load_config(tmp_path / "out" / "calibrated.toml")
    assert calibrated.thrust.thrust_N == thrust and calibrated.rocket.launch_angle_deg == angle
    saved = json.loads((tmp_path / "out" / "calibration.json").read_text())
    assert saved["parameters"] == {"thrust.thrust_N": thrust, "rocket.launch_angle_deg": angle}

    again = calibrate(base, synthetic_tests, VARY, TARGETS, tmp_path, **options)
    assert again.simulated == 0 and again.resumed == found.evaluations  # all from the cache
    assert again.best == found.best


@pytest.mark.slow
def test_interrupt_keeps_the_best_so_far(synthetic_tests, tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(scipy.optimize, "least_squares", interrupted)
    base = rtns.load_config(preset="prototype", overrides=SHORT)
    found = calibrate(base, synthetic_tests, VARY, TARGETS, tmp_path, workers=2, popsize=3, maxiter=1,
                      local_evaluations=4, progress=False)
    assert found.interrupted and found.stage == "local"
    best = min(found.misfit.value(e) for e in json.loads(f"[{','.join(_lines(tmp_path))}]")
               if all(p.low <= v <= p.high for p, v in zip(VARY, e["values"])))
    assert found.misfit.value(found.after) == best
    assert "rerun to resume" in found.numbers()["warnings"][0]


def _lines(folder):
    return [line for path in folder.glob("evaluations-*.jsonl") for line in path.read_text().splitlines()]


def test_cli_refuses_bad_calibrations(tmp_path, capsys):
    tests = tmp_path / "tests.json"
    tests.write_text(json.dumps({"flight_tests": {"runs": ["a"], "apex_m": [10.0]}}))
    base = ["calibrate", "--preset", "prototype", "--tests", str(tests), "--out", str(tmp_path / "out")]
    assert main(base + ["--vary", "rocket.mass_kg=3:5", "--target", "range_m"]) == 2
    assert "gives no value" in capsys.readouterr().err
    assert main(base + ["--vary", "rocket.mass_grams=3:5", "--target", "apex_m"]) == 2
    assert "mass_grams" in capsys.readouterr().err
    assert main(base + ["--vary", "rocket.mass_kg=-1:5", "--target", "apex_m"]) == 2
    assert "rocket.mass_kg" in capsys.readouterr().err
    assert main(base + ["--target", "apex_m"]) == 2
