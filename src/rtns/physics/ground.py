"""Ground contact at y = 0: a penalty normal force with damping and regularised Coulomb friction.

The paper has no ground ("a distorted landing phase"); without one, nodes fall through y = 0. A point of
mass m below the ground by δ feels

    N = max(0, m·ω_g²·δ − 2ζ_g·m·ω_g·v_y),     F_t = −μ·N·tanh(v_x / v_reg),

a spring-damper per unit mass (contact frequency ω_g, damping ratio ζ_g), so the static sink g/ω_g² is the
same for every node whatever its mass; the normal force never pulls the point down. The friction is
Coulomb's, smoothed over |v_x| ≲ v_reg so that a sliding node can come to rest without a stick-slip switch.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def ground_force(y, vx, vy, mass, stiffness_per_mass, damping_per_mass, friction, slip_speed):
    """(fx, fy) of the ground on a point of mass ``mass`` at height y with velocity (vx, vy)."""
    if y >= 0.0:
        return 0.0, 0.0
    normal = max(0.0, mass * (-stiffness_per_mass * y - damping_per_mass * vy))
    return -friction * normal * np.tanh(vx / slip_speed), normal
