"""Bending joints of a line (rtns.physics.bending): the forces are the gradient of the bending energy and
conserve momentum, the dashpot only dissipates, the zig-zag mode has the rate the step rule bounds, and the
kernels apply it in the slow and in the sub-stepped forces alike."""

from __future__ import annotations

import numpy as np
import pytest

import rtns
from rtns.core import kinds
from rtns.core.equations import N_POWER, P_DAMPING, P_ELASTIC, ROCKET_DOF, element_forces, fast_accelerations
from rtns.core.stepping import bending_rates
from rtns.physics import bending
from rtns.simulation import make_model

from test_physics_extensions import payout_config


def _angle(p):
    a, b = p[1] - p[0], p[2] - p[1]
    return np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b)


def _joint(k, c, p, v):
    """joint_force on nodes p (3, 2) moving at v, its segments at their rest lengths (no guard)."""
    a, b = p[1] - p[0], p[2] - p[1]
    rest = (np.hypot(*a), np.hypot(*b))
    va, vb = v[1] - v[0], v[2] - v[1]
    f0x, f0y, f2x, f2y, spring, dashpot, phidot = bending.joint_force(k, c, *rest, *a, *b, *va, *vb)
    force = np.array([[f0x, f0y], [-f0x - f2x, -f0y - f2y], [f2x, f2y]])
    return force, spring, dashpot, phidot


@pytest.mark.parametrize("seed", range(5))
def test_joint_spring_force_is_minus_the_gradient_of_its_energy_and_internal(seed):
    rng = np.random.default_rng(seed)
    p = np.cumsum(rng.uniform(0.3, 1.0, (3, 2)) * [1.0, 0.6], axis=0)
    k = rng.uniform(0.5, 5.0)
    force, spring, _, _ = _joint(k, 0.0, p, np.zeros((3, 2)))
    assert spring == pytest.approx(k * _angle(p), rel=1e-12)
    gradient = np.zeros((3, 2))
    h = 1e-6
    for node in range(3):
        for axis in range(2):
            shift = np.zeros((3, 2))
            shift[node, axis] = h
            gradient[node, axis] = 0.5 * k * (_angle(p + shift) ** 2 - _angle(p - shift) ** 2) / (2 * h)
    np.testing.assert_allclose(force, -gradient, rtol=1e-6, atol=1e-9)
    # internal: no net force, no net moment
    assert np.abs(force.sum(axis=0)).max() < 1e-12 * np.abs(force).max()
    assert abs(np.sum(p[:, 0] * force[:, 1] - p[:, 1] * force[:, 0])) < 1e-12 * np.abs(force).max() * np.abs(p).max()


@pytest.mark.parametrize("seed", range(5))
def test_joint_dashpot_only_dissipates_at_the_rate_of_its_angle(seed):
    rng = np.random.default_rng(seed)
    p = np.cumsum(rng.uniform(0.3, 1.0, (3, 2)) * [1.0, 0.6], axis=0)
    v = rng.normal(0.0, 3.0, (3, 2))
    c = rng.uniform(0.01, 1.0)
    force, _, dashpot, phidot = _joint(0.0, c, p, v)
    h = 1e-7
    assert phidot == pytest.approx((_angle(p + h * v) - _angle(p - h * v)) / (2 * h), rel=1e-6)
    assert dashpot == pytest.approx(c * phidot, rel=1e-12)
    # the power the forces deliver is minus the dashpot's, c·φ̇² ≥ 0
    assert np.sum(force * v) == pytest.approx(-dashpot * phidot, rel=1e-9)
    assert np.abs(force.sum(axis=0)).max() < 1e-12 * np.abs(force).max()


def _straight_rope(c_b=0.0, ei=0.0):
    """payout_config's rope with bending, laid straight along x at its rest lengths, every node free: the
    Model, the System and the kernel arrays for one evaluation."""
    cfg = payout_config()
    rope = cfg.sections[0].model_copy(update={"bending_damping_N_m2_s": c_b, "bending_stiffness_N_m2": ei})
    cfg = cfg.model_copy(update={"sections": [rope, *cfg.sections[1:]]})
    system = rtns.build_system(cfg)
    model = make_model(cfg, system)
    n = system.n_nodes
    pos = np.zeros((n, 2))
    pos[1:, 0] = np.cumsum(system.rest_length)
    return model, system, pos, np.full(n, kinds.FREE, dtype=np.int64)


def _forces(model, pos, vel, kind):
    n = pos.shape[0]
    node_force, tension, strain, power = np.zeros((n, 2)), np.zeros(n - 1), np.zeros(n - 1), np.zeros(N_POWER)
    element_forces(model, pos, vel, kind, np.zeros(n - 1), np.zeros(n - 1), np.zeros(2, dtype=np.int64),
                   node_force, tension, strain, power)
    return node_force, power


def test_zig_zag_of_a_straight_rope_decays_and_springs_back_at_the_rates_the_step_rule_bounds():
    """A transverse zig-zag u_i = (−1)^i·u on a straight rope of segment l and line density μ: each interior
    node takes −16·c_b/(μ·l⁴)·m·u̇ from the dashpots and −16·EI/(μ·l⁴)·m·u from the springs (φ_i = ∓4u/l),
    the highest rates of the line's bending, which stepping.bending_rates bounds."""
    c_b, ei = 0.02, 3.0
    model, system, pos, kind = _straight_rope(c_b=c_b)
    n = pos.shape[0]
    rope = np.flatnonzero(np.asarray(system.node_section) == "rope")
    interior = rope[2:-2]  # joints i-1, i, i+1 all inside the rope
    seg, density = float(system.rest_length[rope[0]]), payout_config().sections[0].linear_density_kg_per_m
    vel = np.zeros((n, 2))
    vel[:, 1] = 0.1 * (-1.0) ** np.arange(n)
    force, power = _forces(model, pos, vel, kind)
    gamma = 16 * c_b / (density * seg**4)
    np.testing.assert_allclose(force[interior, 1] / (system.node_mass[interior] * vel[interior, 1]), -gamma,
                               rtol=1e-9)
    assert power[P_DAMPING] < 0 and power[P_ELASTIC] == 0  # tension-free, the spring absent: only loss
    _, gamma_bound = bending_rates(system)
    assert gamma_bound[interior].max() == pytest.approx(gamma, rel=1e-9)

    model, system, pos, kind = _straight_rope(ei=ei)
    shape = pos.copy()
    shape[:, 1] = 1e-7 * (-1.0) ** np.arange(n)
    force, _ = _forces(model, shape, np.zeros((n, 2)), kind)
    omega2 = 16 * ei / (density * seg**4)
    np.testing.assert_allclose(force[interior, 1] / (system.node_mass[interior] * shape[interior, 1]), -omega2,
                               rtol=1e-6)
    omega2_bound, _ = bending_rates(system)
    assert omega2_bound[interior].max() == pytest.approx(omega2, rel=1e-9)


def test_sub_stepped_bending_is_the_same_force():
    """fast_accelerations carries the joints between two sub-stepped elements: with every element
    sub-stepped and no tension, it gives the accelerations the whole model's forces give."""
    model, system, pos, kind = _straight_rope(c_b=0.02, ei=3.0)
    n = pos.shape[0]
    rng = np.random.default_rng(1)
    pos = pos + rng.normal(0.0, 1e-3, pos.shape) * [0.0, 1.0]
    vel = rng.normal(0.0, 1.0, (n, 2))
    slack = model._replace(rest_length=model.rest_length * 1.5)  # every element slack: bending alone
    force, _ = _forces(slack, pos, vel, kind)
    ndof = ROCKET_DOF + 2 * n
    y = np.zeros(2 * ndof)
    y[ROCKET_DOF:ndof], y[ndof + ROCKET_DOF:] = pos.ravel(), vel.ravel()
    out = np.zeros_like(y)
    fast_accelerations(slack._replace(sub_stepped=np.ones(n - 1, dtype=bool)), y, kind, np.zeros(n - 1), out,
                       np.zeros((n, 2)))
    np.testing.assert_allclose(out[ndof + ROCKET_DOF:].reshape(n, 2), force / system.node_mass[:, None],
                               rtol=1e-12, atol=1e-12 * np.abs(force).max())


def test_a_stiff_dashpot_shortens_the_step_and_a_run_with_bending_closes_its_energy_account():
    cfg = payout_config()  # with gravity, so that the paid-out rope sags and bends
    cfg = cfg.model_copy(update={"environment": cfg.environment.model_copy(update={"gravity_mps2": 9.80665})})
    slow = rtns.simulation.assemble(cfg)[2].dt
    rope = cfg.sections[0].model_copy(update={"bending_damping_N_m2_s": 3.0, "bending_stiffness_N_m2": 5.0})
    bent = cfg.model_copy(update={"sections": [rope, *cfg.sections[1:]]})
    system, _, step = rtns.simulation.assemble(bent)
    omega2, gamma = bending_rates(system)
    assert step.dt < slow
    assert step.dt * (np.sqrt(omega2 + 2 * system.axial_stiffness.max() / system.node_mass.min()) + gamma).max() \
        <= 2.0 * bent.numerics.safety_factor * (1 + 1e-9)
    run = rtns.simulate(bent)
    energy = run.summary()["energy"]
    plain = rtns.simulate(cfg).summary()["energy"]
    assert energy["damping_dissipated_J"] > plain["damping_dissipated_J"] == 0.0  # the dashpot alone damps
    assert abs(energy["residual_J"]) < 1e-3 * energy["payout_dissipated_J"]
