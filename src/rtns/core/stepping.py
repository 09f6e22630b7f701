"""The stable time step, computed from the stiffest element so that a user never guesses dt.

The chain's highest angular frequency is bounded by Gershgorin's theorem on M⁻¹K: for every moving node i,

    ω_max² ≤ max_i 2·Σ_e k_e / m_i,     k_e = EA_e / l0_e over the elements e at node i,

(tension-only elements are at most this stiff along the line, and their transverse stiffness T/l is far
smaller). The attached tow point moves with the rocket, so its mass there is M_d plus the rocket's effective
mass at the tail across the axis, 1 / (1/m0 + l0²/J0). An explicit integrator is stable for ω·dt below its
limit on the imaginary axis (classical RK4: 2√2 ≈ 2.83; symplectic Euler: 2); the step is

    dt = safety_factor · limit / ω_max        (safety_factor 0.5 by default)

and then shortened so that the output interval is a whole number of steps.
"""

from __future__ import annotations

import math

import numpy as np

from rtns.core.kinds import ATTACHED, FREE, HELD

STABILITY_LIMIT = {"rk4": 2.0 * math.sqrt(2.0), "symplectic_euler": 2.0}


def highest_frequency(node_mass, node_kind, rest_length, axial_stiffness, rocket=None) -> float:
    """Gershgorin bound on the chain's highest angular frequency (rad/s)."""
    k = axial_stiffness / rest_length
    node_stiffness = np.zeros(node_mass.size)
    node_stiffness[:-1] += k
    node_stiffness[1:] += k
    mass = node_mass.astype(float).copy()
    if rocket is not None and node_kind[0] == ATTACHED:
        mass[0] += 1.0 / (1.0 / rocket.mass + rocket.tail_distance**2 / rocket.inertia)
    moving = np.isin(node_kind, (FREE, HELD, ATTACHED)) & (mass > 0)
    if not np.any(moving):
        return 0.0
    return float(np.sqrt(np.max(2.0 * node_stiffness[moving] / mass[moving])))


def stable_step(integrator: str, safety_factor: float, omega_max: float) -> float:
    if omega_max <= 0.0:
        return math.inf
    return safety_factor * STABILITY_LIMIT[integrator] / omega_max


def align_to_output(dt: float, output_interval: float) -> tuple[float, int]:
    """Largest dt' ≤ dt with output_interval = n·dt'; returns (dt', n)."""
    n = max(1, math.ceil(output_interval / dt * (1.0 - 1e-12)))
    return output_interval / n, n
