"""Aerodynamic forces relative to the air: wind, the rocket's axial and normal force, line and bar drag.

The paper neglects aerodynamics (Section 2.2, assumption 2) and names it as a fault (Sections 6–7). Here:

* Wind: horizontal, constant or a power law with height, u(y) = u_ref·(y / y_ref)^α (α = 0: constant),
  zero at and below the ground.
* Rocket: axial force −½ρ S C_A |v| v_a along the axis through the centroid; normal force
  −½ρ S C_Nα |v| v_n across the axis at the centre of pressure, a distance x_cp behind the centroid, using the
  air velocity *at the centre of pressure*, so that the pitch rate changes the fins' angle of attack and damps
  pitch (the fins' own pitch damping); C_mq adds the body's damping moment ¼ρ|v| S d² C_mq θ̇. With
  |v|·v_n = |v|²·sin α this is the usual C_N = C_Nα·α for small α, bounded for large α.
* Lines and nets: per element, normal drag −½ρ (C_n w) l |v_n| v_n and tangential drag
  −½ρ (C_t w) l |v_t| v_t on the relative velocity of the element's midpoint, half to each node; w is the
  section's characteristic width (a flat belt's face, a rope's diameter).
* Bars: a point drag −½ρ (C_d A) |v| v on the bar's node.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def wind_at(height, wind_speed, reference_height, exponent):
    """Horizontal wind speed (m/s) at a height (m)."""
    if height <= 0.0 or wind_speed == 0.0:
        return 0.0
    if exponent == 0.0:
        return wind_speed
    return wind_speed * (height / reference_height) ** exponent


@njit(cache=True, inline="always")
def quadratic_drag(half_rho_area, rvx, rvy):
    """−½ρ·(C A)·|v|·v for a relative air velocity (rvx, rvy)."""
    speed = np.sqrt(rvx * rvx + rvy * rvy)
    return -half_rho_area * speed * rvx, -half_rho_area * speed * rvy


@njit(cache=True, inline="always")
def line_drag(ux, uy, length, rvx, rvy, half_rho, normal_width, tangential_width):
    """Drag on a straight element with unit tangent (ux, uy) in a relative air velocity (rvx, rvy)."""
    vt = rvx * ux + rvy * uy
    nx, ny = rvx - vt * ux, rvy - vt * uy
    vn = np.sqrt(nx * nx + ny * ny)
    fn = -half_rho * normal_width * length * vn
    ft = -half_rho * tangential_width * length * abs(vt) * vt
    return fn * nx + ft * ux, fn * ny + ft * uy


@njit(cache=True, inline="always")
def rocket_aerodynamics(theta, omega, vx, vy, wind, half_rho, area, diameter, c_axial, c_normal_slope,
                        cp_distance, c_mq):
    """(fx, fy, moment about the centroid) of the rocket's aerodynamics."""
    c, s = np.cos(theta), np.sin(theta)
    # air velocity relative to the centroid, and to the centre of pressure at −x_cp along the axis
    rx, ry = vx - wind, vy
    speed = np.sqrt(rx * rx + ry * ry)
    px, py = rx + cp_distance * omega * s, ry - cp_distance * omega * c
    cp_speed = np.sqrt(px * px + py * py)
    v_axial = rx * c + ry * s
    v_normal_cp = -px * s + py * c  # component along the axis' normal (−sin θ, cos θ)
    f_axial = -half_rho * area * c_axial * speed * v_axial
    f_normal = -half_rho * area * c_normal_slope * cp_speed * v_normal_cp
    fx = f_axial * c - f_normal * s
    fy = f_axial * s + f_normal * c
    # r_cp × F_normal with r_cp = −x_cp·(cos θ, sin θ), plus the body's pitch damping
    moment = -cp_distance * f_normal + 0.5 * half_rho * speed * area * diameter * diameter * c_mq * omega
    return fx, fy, moment
