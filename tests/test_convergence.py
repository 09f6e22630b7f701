"""The convergence study: its comparison logic, and on a reduced prototype the early events converge."""

from __future__ import annotations

import pytest

import rtns
from rtns.analysis.convergence import compare, convergence_study, halved, section_halved, variants
from rtns.cli import main


def test_compare_uses_relative_and_time_tolerances():
    base = {"flight_time_s": 2.0, "range_m": 40.0, "apex_m": 10.0, "first_bar_release_s": 0.2}
    runs = {"a": {"flight_time_s": 2.004, "range_m": 40.3, "apex_m": 10.06, "first_bar_release_s": None}}
    verdict = {c.key: c.passed for c in compare(base, runs)}
    # 4 ms < 5 ms; 0.75 % > 0.5 %; 0.6 % > 0.5 %; a bar that no longer releases fails
    assert verdict == {"flight_time_s": True, "range_m": False, "apex_m": False, "first_bar_release_s": False}


def test_variants_refine_and_perturb():
    config = rtns.load_config(preset="prototype")
    named = variants(config, base_dt=4e-5, refinements=2)
    assert named["dt/2"][0].numerics.dt_s == pytest.approx(2e-5)
    for name, factor, reference in (("segment/2", 2, "base"), ("segment/4", 4, "segment/2")):
        refined, compared_with = named[name]
        assert compared_with == reference  # each halving against the mesh before it
        assert refined.mesh.segment_length_m == pytest.approx(config.mesh.segment_length_m / factor)
        assert refined.section("wire_rope").segment_length_m == pytest.approx(
            config.section("wire_rope").segment_length_m / factor
        )
        assert refined.mesh.bar_grading_levels == config.mesh.bar_grading_levels
    moved, compared_with = named["launcher +1 mm y"]
    assert moved.rocket.centroid_y_m == pytest.approx(config.rocket.centroid_y_m + 1e-3)
    assert compared_with == "base"


def test_each_section_is_halved_on_its_own():
    config = rtns.load_config(preset="prototype")
    named = variants(config, base_dt=4e-5, each_section=True)
    for section in config.sections:
        refined, compared_with = named[f"{section.name} segment/2"]
        assert compared_with == "base"
        own = section.segment_length_m or config.mesh.segment_length_m
        for other in config.sections:  # only that section's segments change
            got = refined.section(other.name).segment_length_m
            if other.name == section.name:
                assert got == pytest.approx(own / 2)
            else:
                assert got == other.segment_length_m
        assert refined.mesh.segment_length_m == config.mesh.segment_length_m
    assert not any(name.endswith(" segment/2") for name in variants(config, base_dt=4e-5))


def test_compare_takes_each_refinement_against_the_mesh_before_it():
    base = {"flight_time_s": 2.0, "range_m": 40.0, "apex_m": 10.0, "first_bar_release_s": 0.2}
    half = dict(base, flight_time_s=2.010)  # 10 ms from the base: fails
    quarter = dict(base, flight_time_s=2.012)  # 2 ms from the half, 12 ms from the base: passes
    runs = {"segment/2": half, "segment/4": quarter}
    verdict = {(c.variant, c.key): c.passed for c in compare(base, runs, references={"segment/4": "segment/2"})}
    assert verdict[("segment/2", "flight_time_s")] is False
    assert verdict[("segment/4 vs segment/2", "flight_time_s")] is True


def test_common_step_runs_every_mesh_at_the_finest_meshs_step():
    config = rtns.load_config(preset="prototype")
    asked, ran = [], []

    def step_of(c):  # a step proportional to the mesh, as the stable-step rule gives
        asked.append(c.mesh.segment_length_m)
        return 4e-4 * c.mesh.segment_length_m

    class Run:
        def __init__(self, c):
            ran.append(c)

        def summary(self):
            return {"dt_s": ran[-1].numerics.dt_s, "flight_time_s": 1.0, "range_m": 30.0, "apex_m": 5.0,
                    "first_bar_release_s": 0.2}

    convergence_study(config, Run, refinements=2, step_of=step_of)
    assert asked == [pytest.approx(config.mesh.segment_length_m / 4)]  # only the finest mesh sets it
    common = 4e-4 * config.mesh.segment_length_m / 4
    steps = sorted(c.numerics.dt_s for c in ran)
    assert steps[0] == pytest.approx(common / 2)  # dt/2 halves the common step
    assert steps[1:] == [pytest.approx(common)] * (len(ran) - 1)  # base, both halvings, launcher shifts
    assert config.numerics.dt_s is None  # the caller's configuration is left as it was


@pytest.mark.slow
def test_reduced_prototype_first_bar_release_converges():
    """The pick-up of the first bar is the early event every refinement must agree on (MODEL_NOTES: payout
    made it converge to < 1 ms); the run stops at 0.3 s, after it."""
    config = rtns.load_config(
        preset="prototype", overrides=["numerics.t_end_s=0.3", "numerics.stop_at_landing=false"]
    )
    base, runs, comparisons = convergence_study(config, rtns.simulate)
    bar = [c for c in comparisons if c.key == "first_bar_release_s"]
    assert len(bar) == 4  # dt/2, segment/2, launcher ±1 mm
    for c in bar:
        assert c.passed, f"{c.variant}: first bar moved {c.change} s"
    assert 0.15 < base["first_bar_release_s"] < 0.25


def test_cli_convergence_reports(capsys):
    code = main(["convergence", "--preset", "prototype", "--set", "numerics.t_end_s=0.05",
                 "--set", "numerics.stop_at_landing=false"])
    out = capsys.readouterr().out
    assert "dt/2" in out and "segment/2" in out and "within tolerance" in out
    # no landing and no bar release within 0.05 s: missing in every run, so nothing to disagree on
    assert code == 0


def test_cli_convergence_at_a_common_step(capsys):
    code = main(["convergence", "--preset", "prototype", "--common-step", "--refinements", "1",
                 "--set", "numerics.t_end_s=0.02", "--set", "numerics.stop_at_landing=false"])
    out = capsys.readouterr().out
    steps = {line.split(":")[0]: line.split("dt ")[1].split(" s")[0] for line in out.splitlines()
             if ", wall " in line}
    assert steps["base"] == steps["segment/2"] == steps["launcher +1 mm x"] != steps["dt/2"]
    assert code == 0


@pytest.mark.slow
def test_prototype_flight_converges_in_the_time_step():
    """A whole prototype flight at the stable-step rule and at half that step: flight time and first bar
    within 5 ms, range and apex within 0.5 % (measured: −0.67 ms, −0.02 ms, 0.05 %, 0.05 %; with two model
    evaluations a step, the twelfth session, −0.42 ms, −0.02 ms, 0.04 %, 0.04 %)."""
    config = rtns.load_config(preset="prototype")
    base = rtns.simulate(config).summary()
    half = rtns.simulate(
        rtns.load_config(preset="prototype", overrides=[f"numerics.dt_s={base['dt_s'] / 2!r}"])
    ).summary()
    comparisons = compare(base, {"dt/2": half})
    assert all(c.passed for c in comparisons), [(c.key, c.change) for c in comparisons if not c.passed]


@pytest.mark.slow
def test_prototype_flight_converges_in_the_mesh():
    """A whole prototype flight and the same with every segment halved: flight time and first bar within
    5 ms, range and apex within 0.5 % (measured: −3.87 ms, +0.01 ms, 0.26 %, 0.03 %; −3.47 ms with two model
    evaluations a step; the eleventh session's
    +4.86 ms sat on the tolerance, with a bar's snatch starting up to a step late and the front transition at
    0.125 m, docs/modelling-log.md, twelfth session). It fails with the bars' grading off (−5.3 ms) and with
    the bars on rails (1.2 s), as it did with Kelvin-Voigt damping (docs/modelling-log.md, 2026-12-15)."""
    config = rtns.load_config(preset="prototype")
    base = rtns.simulate(config).summary()
    refined = rtns.simulate(halved(config)).summary()
    comparisons = compare(base, {"segment/2": refined})
    assert all(c.passed for c in comparisons), [(c.key, c.change) for c in comparisons if not c.passed]


@pytest.mark.slow
def test_the_front_transition_is_meshed_past_the_step_in_its_flight_time():
    """The front transition's own series steps between 0.11 and 0.09 m segments (1.552-1.555 s above, 1.562-1.565
    s below; docs/modelling-log.md, twelfth session): at the shipped 0.0625 m its halving moves the flight by
    +1.6 ms (+1.9 ms with two model evaluations a step), at 0.125 m by +10.5 ms, which the whole mesh's halving
    then hid behind the net's opposite error."""
    config = rtns.load_config(preset="prototype")
    index = [s.name for s in config.sections].index("front_transition")
    base = rtns.simulate(config).summary()["flight_time_s"]
    refined = rtns.simulate(section_halved(config, index)).summary()["flight_time_s"]
    assert abs(refined - base) < 3e-3
