"""The paper's own simulation, as a campaign: docs/experiments/paper-model-targets.toml holds the numbers the
paper's model gave (its published errors applied to the flight tests). Those numbers are derived, not
measured, so this checks the derivation against flight_tests.json: each factor's pinned value is the same from
either end of the paper's error range, and the file's two "runs" sit at it ± half the tests' spread."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rtns.analysis.campaign import read_campaign

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "flight_tests.json"  # a copy of ../shared/reference's
TARGETS = ROOT / "docs" / "experiments" / "paper-model-targets.toml"
# factor in the campaign → (the tests' name, the paper's error name, how far the two ends may disagree): the
# paper rounds its errors to 0.01 s / 0.01 m / 0.001 s, so the two ends pin one value to about that
FACTORS = {"flight_time_s": ("flight_time_Tf_s", "Tf_s", 0.03),
           "apex_m": ("apex_Ymax_m", "Ymax_m", 0.01),
           "range_m": ("range_Xmax_m", "Xmax_m", 0.01),
           "first_bar_release_s": ("first_bar_pullout_time_tw_s", "t_w_s", 0.001)}


@pytest.mark.parametrize("factor", sorted(FACTORS))
def test_paper_model_targets_follow_from_the_tests_and_the_papers_errors(factor):
    raw = json.loads(REFERENCE.read_text())
    test_name, error_name, agree = FACTORS[factor]
    tests = raw["flight_tests"][test_name]
    low_error, high_error = raw["paper_simulation_errors_vs_tests"][error_name]
    # simulation − test spans [low_error, high_error] over the runs: the lowest error is against the highest
    # test, the highest against the lowest
    from_top, from_bottom = max(tests) + low_error, min(tests) + high_error
    assert abs(from_top - from_bottom) <= agree + 1e-9
    values = list(read_campaign(TARGETS).factors[factor].values())
    assert len(values) == 2
    centre, half_width = sum(values) / 2, abs(values[1] - values[0]) / 2
    assert abs(centre - (from_top + from_bottom) / 2) <= agree / 2 + 1e-9
    assert half_width == pytest.approx((max(tests) - min(tests)) / 2, abs=1e-9)
