"""Thrust curves: constant (Table 1), CSV and RASP .eng tables, one piecewise-linear kernel."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rtns
from rtns.physics.thrust import (
    ThrustFileError, burnout_time, constant_table, read_thrust_file, thrust_at, total_impulse,
)

DATA = Path(__file__).parent / "data"


def test_rasp_eng_file_is_read_with_an_implied_start_at_zero():
    times, forces = read_thrust_file(DATA / "small_motor.eng")
    np.testing.assert_array_equal(times, [0.0, 0.01, 0.05, 0.18, 0.20])
    np.testing.assert_array_equal(forces, [0.0, 800.0, 1000.0, 1000.0, 0.0])
    assert burnout_time(times, forces) == pytest.approx(0.20)
    # trapezoids: 4 + 36 + 130 + 10 N·s
    assert total_impulse(times, forces) == pytest.approx(180.0)


def test_csv_with_header_and_comments(tmp_path):
    path = tmp_path / "motor.csv"
    path.write_text("# measured on the stand\ntime_s,thrust_N\n0.0, 0\n0.1, 500\n0.3, 500  # plateau\n0.4, 0\n")
    times, forces = read_thrust_file(path)
    np.testing.assert_array_equal(times, [0.0, 0.1, 0.3, 0.4])
    assert total_impulse(times, forces) == pytest.approx(25.0 + 100.0 + 25.0)


@pytest.mark.parametrize(
    ("text", "reason"),
    [("0,1\n", "at least two points"), ("0,1\n0.2,-1\n", "must not be negative"),
     ("0,1\n0.2,1\n0.1,1\n", "never decrease"), ("0,1\n0.1,x\n", "expected two numbers 'time_s, thrust_N'")],
)
def test_bad_csv_is_refused_with_the_reason(tmp_path, text, reason):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ThrustFileError, match=reason):
        read_thrust_file(path)


def test_interpolation_is_linear_and_zero_outside_the_table():
    times, forces = np.array([0.0, 0.1, 0.3]), np.array([0.0, 1000.0, 500.0])
    assert thrust_at(0.05, times, forces) == pytest.approx(500.0)
    assert thrust_at(0.2, times, forces) == pytest.approx(750.0)
    assert thrust_at(0.3, times, forces) == pytest.approx(500.0)
    assert thrust_at(0.3000001, times, forces) == 0.0
    assert thrust_at(-1e-9, times, forces) == 0.0
    t, f = constant_table(1176.0, 1.8)
    assert thrust_at(1.7999, t, f) == 1176.0 and thrust_at(1.8001, t, f) == 0.0


def _momentum_after_burn(thrust: dict, t_end: float) -> tuple[float, float]:
    """No gravity, no line: a rocket gains exactly the motor's impulse in momentum (the thrust acts along an
    axis that does not turn). Returns the momentum at t_end and the burnout time."""
    config = rtns.load_config({
        "model": "paper",
        "rocket": {"mass_kg": 2.0, "moment_of_inertia_kg_m2": 0.05, "centroid_to_tail_m": 0.2,
                   "launch_angle_deg": 0.0, "centroid_x_m": 0.0, "centroid_y_m": 1.0},
        "thrust": thrust,
        "environment": {"gravity_mps2": 0.0},
        "chain": {"attach_to_rocket": True,
                  "nodes": [{"mass_kg": 0.01, "x_m": -0.2, "y_m": 1.0}, {"mass_kg": 0.01, "x_m": -0.5, "y_m": 1.0}],
                  "segments": [{"ea_N": 1e4, "rest_length_m": 0.5}]},
        "numerics": {"t_end_s": t_end, "dt_s": 1e-5},
    })
    result = rtns.simulate(config)
    ds = result.dataset
    momentum = 2.0 * ds.rocket_vx.values[-1] + float((ds.node_mass * ds.node_vx.isel(time=-1)).sum())
    return momentum, result.summary()["burnout_s"]


def test_a_table_motor_gives_the_momentum_of_its_impulse():
    momentum, burnout = _momentum_after_burn({"kind": "table", "file": str(DATA / "small_motor.eng"), "scale": 0.5},
                                             0.25)
    assert momentum == pytest.approx(0.5 * 180.0, rel=1e-6)
    assert burnout == pytest.approx(0.20)


@pytest.mark.parametrize(
    ("thrust", "impulse", "burnout"),
    [({"kind": "constant", "thrust_N": 100.0, "burn_time_s": 0.1, "scale": 1.1, "burn_time_scale": 0.9},
      100.0 * 1.1 * 0.1 * 0.9, 0.09),
     ({"kind": "table", "file": str(DATA / "small_motor.eng"), "scale": 0.8, "burn_time_scale": 1.2},
      180.0 * 0.8 * 1.2, 0.24)],
)
def test_thrust_and_burn_time_scales_multiply_the_impulse(thrust, impulse, burnout):
    """The scatter sources of a motor: the impulse is scaled by both factors, the burn by its own."""
    momentum, measured_burnout = _momentum_after_burn(thrust, 0.3)
    # the constant motor's cut-off falls on a step: RK4 weighs its last stage by 1/6 (measured 1.8e-4 N·s),
    # within one step's impulse, 110 N × 1e-5 s
    assert momentum == pytest.approx(impulse, abs=1.1e-3)
    assert measured_burnout == pytest.approx(burnout)
