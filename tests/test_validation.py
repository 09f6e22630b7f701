"""Full flights of the shipped presets (slow tier): the CLI writes complete, self-describing results, and the
prototype's energy account closes."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

import rtns
from rtns.cli import main

FLIGHT_TESTS_TW = (0.197, 0.218)  # first-bar pull-out times of the six flight tests (flight_tests.json)


@pytest.mark.slow
def test_cli_writes_results_plots_and_summary(tmp_path):
    out = tmp_path / "run"
    assert main(["simulate", "--preset", "prototype", "--out", str(out), "--quiet"]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"result.nc", "summary.json", "ballistic_curve.png", "rocket_states.png", "wire_rope_tension.png",
            "deployment.png"} <= names
    assert not any(n.endswith(".partial") for n in names)
    summary = json.loads((out / "summary.json").read_text())
    for key in ("flight_time_s", "range_m", "apex_m", "bar_release_times_s", "first_bar_release_s", "burnout_s",
                "retaining_rope_taut_s", "max_speed_mps", "max_speed_time_s", "max_vx_mps", "max_vy_mps",
                "max_wire_rope_tension_N", "max_wire_rope_tension_time_s", "integrator", "dt_s", "nodes",
                "wall_time_s", "energy"):
        assert key in summary
    assert len(summary["bar_release_times_s"]) == 7
    with xr.open_dataset(out / "result.nc") as ds:
        assert ds.rocket_x.attrs["units"] == "m" and ds.tension.attrs["units"] == "N"
        assert ds.node_x.dims == ("time", "node") and ds.tension.dims == ("time", "element")
        assert np.all(np.diff(ds.time.values) > 0)
        # the sampled flight ends at the landing: the last rocket height is at or just below the ground
        assert ds.rocket_y.values[-1] <= 0.0 < ds.rocket_y.values[-2]
        # the summary's extremes are taken every step, so they bound the 1 ms samples
        assert summary["max_speed_mps"] >= float(ds.rocket_speed.max()) - 1e-9


@pytest.fixture(scope="module")
def prototype_run():
    return rtns.simulate(rtns.load_config(preset="prototype"))


@pytest.mark.slow
def test_prototype_energy_account_closes(prototype_run):
    energy = prototype_run.summary()["energy"]
    assert abs(energy["residual_fraction_of_thrust_work"]) < 0.01
    for term in ("hysteresis_dissipated_J", "damping_dissipated_J", "aerodynamic_dissipated_J",
                 "payout_dissipated_J", "ground_dissipated_J"):
        assert energy[term] >= 0.0, term
    # the motor's work is F·(distance along the axis) ≈ 1176 N × the burn's path, tens of kJ
    assert 1e4 < energy["thrust_work_J"] < 1176.0 * 60


@pytest.mark.slow
def test_prototype_reports_one_pull_along_the_light_end_of_the_wire_rope(prototype_run):
    """The rope's first nodes weigh 35 g each and change speed by a few m/s over a second, so on average
    they pass the strap's pull on unchanged: the first elements' mean tensions must agree. Verlet sub-steps the
    steel, whose first element rings locked to the strap's slow kicks at each step's ends; its value at a
    step's start read 903 N against 1177 N further down until the output took the mean over the step. The
    means of the 1 kHz samples scatter with the steel's ringing they catch: with the slow forces extrapolated
    and 0.075 m segments 1177.3, 1176.5, 1177.1, 1179.4 N for elements 0-3, and after a rebuild that changed
    only the order of floating-point operations (the eleventh session's kernels) 1179.3, 1176.3, 1172.7,
    1171.8 N (with impulses 1178.3-1178.4 N, plain Verlet on the steel at 1e-5 s 1178.2-1178.4 N). Part of
    that scatter is a zig-zag of the rope's mean strain that the step leaves, beyond the samples' noise:
    elements 0 and 2 read 0.66 % below 1 and 3 with two evaluations a step (1170.7, 1177.8, 1169.2, 1178.5 N)
    and 1.07 % with one (1165.6, 1177.8, 1167.6, 1178.2 N), against block standard errors of 0.15 %; at dt/2
    it is gone with either (elements 0-5 within 1177.5-1177.7 N): the steel, at 0.79 of its shortest period a
    step, rings locked to the step (docs/modelling-log.md, thirteenth session). 2 % clears it; the 23 % error
    would not."""
    ds = prototype_run.dataset
    t = ds.time.values
    window = (t > 0.4) & (t < 1.4)  # after the first bar's snatch, before the landing
    mean = ds.tension.values[window, :4].mean(axis=0)
    np.testing.assert_allclose(mean, mean[3], rtol=2e-2)


@pytest.mark.slow
def test_prototype_flies_at_its_shipped_step_as_at_a_quarter_of_it(prototype_run):
    """The shipped step's error in flight time and range. Measured: 0.34 ms and 0.03 % against dt/4 (1.6 ms
    from plain Verlet with the steel not sub-stepped, at 5e-6 s; 0.5 ms from RK4 at 1e-6 s). With the sub-stepped transitions' viscoelastic
    branches held over each step and relaxed at its end, as before the ninth session, it was 2.95 ms and 0.17 %
    (4.2 ms short of RK4): their branches then took out of modes ringing within the step what depended on
    ω·dt; with the slow forces as impulses and 0.15 m steel segments (ninth session) 1.15 ms and 0.055 %."""
    base = prototype_run.summary()
    fine = rtns.simulate(rtns.load_config(preset="prototype", overrides=[f"numerics.dt_s={base['dt_s'] / 4!r}"]))
    fine = fine.summary()
    assert abs(base["flight_time_s"] - fine["flight_time_s"]) < 1.5e-3
    assert abs(base["range_m"] / fine["range_m"] - 1.0) < 1e-3


def _flight_time(config) -> float:
    return rtns.simulate(config).summary()["flight_time_s"]


@pytest.mark.slow
def test_the_4_m_wire_rope_variant_passes_one_mesh_halving():
    """The tow's slack re-snatch after the first bar's snatch depends on the wire rope's shape at the scale of
    a segment: at 0.15 m segments one halving of every segment (and so of the rule's step) moved the 4 m
    variant's flight by -18.7 ms; at the shipped 0.075 m by -0.8 ms (benchmarks/robust_regime.py checks 5 ms).
    The step's own error there is of first order at best: dt/2 moves it by +3.4 ms at the shipped half of the
    net's limit (then +2.7, +1.4 ms), by +5.5 ms at 0.7 of it (docs/modelling-log.md, tenth and twelfth
    sessions). The check guards the halving as the robust regime runs it."""
    from rtns.analysis.convergence import halved

    config = rtns.load_config(preset="prototype", overrides=["sections.wire_rope.length_m=4.0"])
    assert abs(_flight_time(halved(config)) - _flight_time(config)) < 2.5e-3


@pytest.mark.slow
def test_the_6_m_wire_rope_variant_converges_in_the_step():
    """Impulses at the step's ends (r-RESPA) rang the steel's light nodes with the payout's hold-back and the
    strap's pull: dt/2 moved the 6 m variant's flight by +5.2 ms at 0.075 m segments (+3.3 ms at 0.15 m);
    with the slow forces extrapolated through the sub-steps, by -0.2 ms (-1.7 ms at the twelfth session's
    shorter step and finer front transition)."""
    config = rtns.load_config(preset="prototype", overrides=["sections.wire_rope.length_m=6.0"])
    base = rtns.simulate(config).summary()
    half = rtns.load_config(preset="prototype", overrides=["sections.wire_rope.length_m=6.0",
                                                           f"numerics.dt_s={base['dt_s'] / 2!r}"])
    assert abs(_flight_time(half) - base["flight_time_s"]) < 2.5e-3


@pytest.mark.slow
def test_paper_prototype_flies_and_releases_every_bar():
    summary = rtns.simulate(rtns.load_config(preset="paper-prototype")).summary()
    assert summary["stopped"] == "landed"
    assert all(t is not None for t in summary["bar_release_times_s"])
    assert np.all(np.diff(summary["bar_release_times_s"]) > 0)
    assert summary["burnout_s"] == pytest.approx(1.8)
    # the first bar moves once the 4 m of wire rope and transition are straight: the tests' 0.197-0.218 s
    # within 40 ms (the paper's own model was 3-24 ms early)
    assert FLIGHT_TESTS_TW[0] - 0.04 < summary["first_bar_release_s"] < FLIGHT_TESTS_TW[1] + 0.04
