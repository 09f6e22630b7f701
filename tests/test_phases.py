"""Characteristic times and phase averages: hand-computed averages, and in a short run the averages of v_x
that the rocket's own displacement fixes."""

from __future__ import annotations

import numpy as np
import pytest

import rtns
from rtns.results.events import first_unit_out
from rtns.results.phases import phase_averages, time_average

# a coarse, short prototype: the first two bars leave the container by 0.45 s
SHORT_PROTOTYPE = ["mesh.segment_length_m=0.5", "sections.wire_rope.segment_length_m=0.5",
                   "mesh.bar_grading_levels=1", "numerics.t_end_s=0.6", "numerics.output_interval_s=2.5e-4"]


def test_linear_quantity_averages_to_its_midpoint_value():
    t = np.array([0.0, 0.13, 0.4, 0.77, 1.2, 1.65, 2.0])  # uneven samples; bounds fall between them
    out = phase_averages(t, {"v": 2.0 * t + 1.0}, [0.0, 0.5, 1.8])
    assert out["bounds_s"] == [0.0, 0.5, 1.8]
    # mean of 2t + 1 over [a, b] is a + b + 1
    assert out["v"] == pytest.approx([1.5, 3.3], rel=1e-12)


def test_triangle_between_samples_by_hand():
    t, v = np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0, 0.0])
    assert time_average(t, v, 0.0, 2.0) == pytest.approx(1.0)
    # f(0.5) = 1, f(1) = 2, f(1.5) = 1: two trapezoids of area 0.75 over 1 s
    assert time_average(t, v, 0.5, 1.5) == pytest.approx(1.5)


def test_phase_not_covered_or_unbounded_has_no_average():
    t = np.linspace(0.0, 1.0, 11)
    out = phase_averages(t, {"v": t}, [0.0, 0.5, None, 2.0])
    assert out["v"][0] == pytest.approx(0.25)
    assert out["v"][1:] == [None, None]
    assert time_average(t, t, 0.5, 1.5) is None  # past the last sample
    assert time_average(t, t, 0.6, 0.6) is None  # empty phase


def test_first_unit_out_is_the_second_bar():
    assert first_unit_out([0.2, 0.41, None]) == 0.41
    assert first_unit_out([0.2]) is None
    assert first_unit_out([]) is None
    assert first_unit_out([0.2, None]) is None


@pytest.fixture(scope="module")
def short_flight():
    return rtns.simulate(rtns.load_config(preset="prototype", overrides=SHORT_PROTOTYPE))


def test_summary_carries_t1_and_the_phases(short_flight):
    s = short_flight.summary()
    releases = s["bar_release_times_s"]
    assert s["first_unit_out_s"] == releases[1]
    assert s["first_bar_release_s"] < s["first_unit_out_s"] < 0.6
    assert {"event": "first net unit out of the container", "time_s": releases[1]} in s["events"]
    phases = s["phase_averages"]
    assert phases["bounds_s"] == [0.0, releases[1], 1.8, None]  # burnout and t3 beyond this short run
    for name in ("speed_mps", "vx_mps", "vy_mps", "pitch_deg"):
        assert phases[name][0] is not None and phases[name][1:] == [None, None]


def test_mean_vx_is_the_displacement_over_the_time(short_flight):
    ds = short_flight.dataset
    bounds = [0.0, 0.25, 0.5]
    out = short_flight.phase_averages(bounds)
    x = np.interp(bounds, ds.time.values, ds.rocket_x.values)
    expected = np.diff(x) / np.diff(bounds)
    # the samples' straight lines against the exact integral: off by the sampling of v_x, which the strap rings
    # at ~250 Hz (measured: 4.6e-5 at these 0.25 ms samples, 1.8e-4 at 1 ms)
    assert out["vx_mps"] == pytest.approx(expected.tolist(), rel=1e-4)
    assert out["speed_mps"][0] >= out["vx_mps"][0]
