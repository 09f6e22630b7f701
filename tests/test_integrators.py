"""Theory tier: the integrators' order of accuracy on a smooth case.

A taut chain (1 % prestrain, so no element ever goes slack and the linear law is smooth) between two fixed
supports, laid straight with gravity on and given a small velocity in the shape of its first transverse
mode: it sags and swings. The error at t_end against an RK4 run at dt = 1e-5 falls like dt⁴ for RK4 and
like dt for symplectic Euler.
"""

from __future__ import annotations

import numpy as np
import pytest

import rtns
from chains import config, numerics, straight, uniform_chain

DENSITY, EA, LENGTH, SEGMENTS, PRESTRAIN = 1.0, 1.0e4, 2.0, 10, 0.01
T_END = 0.2  # about half a period of the first transverse mode (ω1 ≈ 16 rad/s); ω_max ≈ 1000 rad/s


def final_positions(integrator: str, dt: float) -> np.ndarray:
    points = straight(SEGMENTS, LENGTH * (1 + PRESTRAIN))
    velocity = np.zeros_like(points)
    velocity[:, 1] = 0.2 * np.sin(np.pi * np.linspace(0.0, 1.0, SEGMENTS + 1))
    nodes, segments = uniform_chain(points, density=DENSITY, ea=EA, rest_length=LENGTH / SEGMENTS,
                                    velocities=velocity, fixed=(0, -1))
    # output_interval = T_END / 4 is a whole number of every dt below, so dt is used exactly as given
    result = rtns.simulate(config(nodes, segments, num=numerics(T_END, dt=dt, output_interval=T_END / 4,
                                                                integrator=integrator)))
    ds = result.dataset
    assert result.info.dt_s == pytest.approx(dt, rel=1e-12)
    assert float(ds.time[-1]) == pytest.approx(T_END, rel=1e-12)
    assert np.all(ds.tension.values > 0)  # smooth: never slack
    return np.concatenate((ds.node_x.values[-1], ds.node_y.values[-1]))


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    return final_positions("rk4", 1e-5)  # its own error ~1e-17 m, below round-off


def errors(integrator, steps, reference):
    return np.array([np.max(np.abs(final_positions(integrator, dt) - reference)) for dt in steps])


def test_rk4_is_fourth_order(reference):
    # ω_max·dt = 1, 0.5, 0.25: coarse enough to stay far above round-off (errors 1.4e-9 … 5e-12 m; at
    # dt = 6e-5 the error is 2e-14, where round-off starts to blur the ratio)
    err = errors("rk4", (1e-3, 5e-4, 2.5e-4), reference)
    ratio = err[:-1] / err[1:]
    # 2⁴ = 16 per halving; the O(dt⁵) terms at ω_max·dt = 1 raise the first ratio (measured 17.4, 16.7)
    assert np.all((ratio > 12) & (ratio < 20)), (err, ratio)
    assert err[-1] < 1e-10


def test_symplectic_euler_is_first_order(reference):
    err = errors("symplectic_euler", (2e-4, 1e-4, 5e-5), reference)
    ratio = err[:-1] / err[1:]
    # 2¹ per halving (measured 2.000, 2.000). Started from rest off equilibrium: semi-implicit Euler is
    # Störmer–Verlet with a half-step velocity offset ½·dt·a(0), which gives the O(dt) error; started at a
    # static equilibrium (a(0) = 0) the same scheme shows second order (measured ratio 3.9–4.0).
    assert np.all((ratio > 1.8) & (ratio < 2.2)), (err, ratio)
