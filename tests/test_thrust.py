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


def test_a_table_motor_gives_the_momentum_of_its_impulse():
    """No gravity, no line: a rocket on a table motor gains exactly the motor's impulse in momentum (the
    thrust acts along an axis that does not turn)."""
    config = rtns.load_config({
        "model": "paper",
        "rocket": {"mass_kg": 2.0, "moment_of_inertia_kg_m2": 0.05, "centroid_to_tail_m": 0.2,
                   "launch_angle_deg": 0.0, "centroid_x_m": 0.0, "centroid_y_m": 1.0},
        "thrust": {"kind": "table", "file": str(DATA / "small_motor.eng"), "scale": 0.5},
        "environment": {"gravity_mps2": 0.0},
        "chain": {"attach_to_rocket": True,
                  "nodes": [{"mass_kg": 0.01, "x_m": -0.2, "y_m": 1.0}, {"mass_kg": 0.01, "x_m": -0.5, "y_m": 1.0}],
                  "segments": [{"ea_N": 1e4, "rest_length_m": 0.5}]},
        "numerics": {"t_end_s": 0.25, "dt_s": 1e-5},
    })
    result = rtns.simulate(config)
    ds = result.dataset
    momentum = 2.0 * ds.rocket_vx.values[-1] + float((ds.node_mass * ds.node_vx.isel(time=-1)).sum())
    assert momentum == pytest.approx(0.5 * 180.0, rel=1e-6)
    assert result.summary()["burnout_s"] == pytest.approx(0.20)
