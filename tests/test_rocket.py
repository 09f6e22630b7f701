"""Theory tier: the rocket block of eq. (35) — conservation laws of the rocket with its attached chain.

Node 0 is the tow point P, carried rigidly at l0 behind the centroid and holding its own mass M_d (half the
first segment plus the tow fitting). The rocket + P is one rigid body, so with no thrust, no aerodynamics and
the far end free (or fixed, for energy), total momentum (gravity off) and energy (gravity on) are exact
invariants of the continuous equations.

The β term. With q̈_d = Cqi·q̈_i + β, β = θ̇0²·l0·(cos θ0, sin θ0), the contracted equation is
(Cqiᵀ M_d Cqi + M_i) q̈_i = F_i + Cqiᵀ (F_d − M_d β). With the paper's printed "+ M_d β" the generalised force
carries an extra 2·Cqiᵀ·M_d·β, i.e. a spurious force 2·M_d·β at P:
  * momentum then changes at the rate 2·M_d·β (test 1 compares the drift with its integral);
  * energy changes at the rate 2·M_d·β·v_P = 2·M_d·θ̇0²·l0·(v_C · axis) (β is along the axis and
    v_P − v_C across it) (test 2 compares the drift with that work).
Both scale with θ̇0², so the cases spin the rocket at several hundred degrees per second.
"""

from __future__ import annotations

import math

import numpy as np

import rtns
from chains import (G, config, elastic_energy, momentum, node_energy, numerics, rocket, rocket_energy, rocket_tail,
                    uniform_chain)

FITTING = 0.3  # kg at P besides half the first segment: a larger M_d makes the β term larger


def along_axis(speed, pitch_deg):
    th = math.radians(pitch_deg)
    return speed * math.cos(th), speed * math.sin(th)


def beta_terms(ds, l0):
    """(time,) pitch θ0, rate θ̇0 and the vector 2·M_d·β of the wrong-sign term, from the dataset."""
    theta = np.radians(ds.rocket_pitch_deg.values)
    omega = np.radians(ds.rocket_pitch_rate_deg_per_s.values)
    md = float(ds.node_mass[0])
    spurious = (2 * md * omega**2 * l0)[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return theta, omega, spurious


def cumulative_integral(t, f):
    """Trapezoidal ∫₀ᵗ f dt along the time axis (axis 0 of f)."""
    dt = np.diff(t).reshape((-1,) + (1,) * (f.ndim - 1))
    return np.concatenate((np.zeros_like(f[:1]), np.cumsum(0.5 * (f[1:] + f[:-1]) * dt, axis=0)))


def test_rocket_and_slack_chain_conserve_momentum_through_the_snap_loads():
    segments_n, seg, density, ea = 20, 0.1, 0.5, 2.0e5  # wave speed 632 m/s
    vx, vy = along_axis(20.0, 30.0)  # flying along its axis at 20 m/s, pitching up at 300 °/s
    r = rocket(pitch_deg=30.0, vx=vx, vy=vy, pitch_rate_deg=300.0, fitting_mass=FITTING)
    tail = rocket_tail(r)
    # the line lies bunched in a tight zigzag behind the tail (consecutive nodes 3.6 cm apart, rest 10 cm):
    # slack, so the rocket picks it up node by node with snap loads
    k = np.arange(segments_n + 1)
    points = np.column_stack((tail[0] - 0.03 * (k % 2), tail[1] - 0.02 * k))
    nodes, segments = uniform_chain(points, density=density, ea=ea, rest_length=seg, extra_mass={0: FITTING})
    dt = 1e-5  # ω_max·dt ≈ 0.13
    result = rtns.simulate(config(nodes, segments, gravity=0.0, rocket_table=r,
                                  num=numerics(0.3, dt=dt, output_interval=1e-4)))
    ds = result.dataset
    assert ds.tension.values.max() > 1e3  # real snap loads (measured 13 kN on a 5.3 kg system)
    assert np.all((ds.tension.values > 0).any(axis=0))  # every element has been snapped taut
    p = momentum(ds, rocket_mass=r["mass_kg"])  # rocket centroid + P (node 0) + every other node
    scale = float(np.hypot(*p[0]))
    drift = np.max(np.hypot(*(p - p[0]).T)) / scale
    # Exact in continuous time. RK4 keeps linear invariants of the state exactly, but P's velocity is a
    # nonlinear function of (θ0, θ̇0, v_C) (eq. 10, re-projected after every step), so the discrete drift
    # is RK4's truncation error: measured 4.6e-10 at dt = 1e-4, 8.5e-13 at 2e-5, 3.3e-14 at this dt = 1e-5.
    assert drift < 1e-12, drift
    # the printed sign of the β term would change the momentum by ∫2·M_d·β dt: 1.5 % of it here, 1e10
    # times the tolerance
    theta, omega, spurious = beta_terms(ds, r["centroid_to_tail_m"])
    wrong = np.hypot(*cumulative_integral(ds.time.values, spurious)[-1]) / scale
    assert wrong > 1e6 * 1e-12
    assert np.ptp(theta) > math.radians(30)  # the rocket really pitched
    # angular momentum about the origin (J θ̇ + Σ r × m v) too: it tests the θ row of eq. (35), the lever of
    # the tow point and M_d·l0² in the inertia. RK4 keeps this quadratic invariant only to its truncation
    # error, largest in the snaps: measured 1.5e-8 at dt = 2e-5 and 9.3e-10 at this dt (fourth order).
    m = ds.node_mass.values
    angular = (r["moment_of_inertia_kg_m2"] * omega
               + r["mass_kg"] * (ds.rocket_x.values * ds.rocket_vy.values - ds.rocket_y.values * ds.rocket_vx.values)
               + (m * (ds.node_x.values * ds.node_vy.values - ds.node_y.values * ds.node_vx.values)).sum(axis=1))
    assert np.max(np.abs(angular - angular[0])) < 1e-8 * abs(angular[0])


def test_rocket_with_hanging_chain_conserves_energy_and_would_not_with_the_printed_sign():
    segments_n, seg, density, ea = 20, 0.2, 0.5, 2.0e3
    vx, vy = along_axis(3.0, 60.0)  # thrown up along its axis at 3 m/s, spinning at 600 °/s
    r = rocket(pitch_deg=60.0, y=3.0, vx=vx, vy=vy, pitch_rate_deg=600.0, fitting_mass=FITTING)
    tail = rocket_tail(r)
    anchor = np.array([tail[0] - 2.0, 0.0])
    # a 4 m line hanging from the tail to a fixed anchor on the ground, draped by the statics (eq. 43),
    # swung by the spinning, rising rocket (it goes partly slack and snaps taut again)
    points = tail + np.outer(np.linspace(0.0, 1.0, segments_n + 1), anchor - tail)
    nodes, segments = uniform_chain(points, density=density, ea=ea, rest_length=seg, fixed=(-1,),
                                    extra_mass={0: FITTING})
    result = rtns.simulate(config(nodes, segments, rocket_table=r, solve_statics=True,
                                  num=numerics(0.3, dt=5e-5, output_interval=1e-4)))
    ds = result.dataset
    energy = rocket_energy(ds, r, G) + node_energy(ds, G) + elastic_energy(ds, ea)
    kinetic0 = float(rocket_energy(ds, r, 0.0)[0])  # ½m v² + ½J θ̇²: 45 J
    drift = np.max(np.abs(energy - energy[0])) / kinetic0
    # RK4 at ω_max·dt ≈ 0.06; the slack/taut switches (a kink in the force) limit the order. Measured drift:
    # 2.8e-7 at dt = 1e-4, 3.8e-8 at this dt = 5e-5.
    assert drift < 1e-6, drift
    # The printed "+ M_d β" would add the work ∫ 2·M_d·θ̇0²·l0·(v_C · axis) dt: computed along this run it
    # reaches 9 % of the initial kinetic energy (its running maximum), ~1e5 times the tolerance.
    theta, omega, spurious = beta_terms(ds, r["centroid_to_tail_m"])
    velocity = np.stack([ds.rocket_vx.values, ds.rocket_vy.values], axis=1)
    wrong_work = cumulative_integral(ds.time.values, (spurious * velocity).sum(axis=1)) / kinetic0
    assert np.max(np.abs(wrong_work)) > 1e4 * 1e-6
    # the case exercises what it should: a fast spin, a swinging (sometimes slack) line
    assert np.max(np.abs(omega)) > math.radians(500)
    assert np.ptp(theta) > math.radians(90)
    assert ds.tension.values.min() == 0.0 and ds.tension.values.max() > 50.0
