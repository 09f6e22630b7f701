"""Equations of motion: the contracted multibody equations (eq. 35) of the rocket and the lumped masses.

State vector y = [q, q̇] with q = [θ0, x0, y0, x_0, y_0, …, x_{n-1}, y_{n-1}]: the rocket's pitch and centroid,
then every node of the chain (node 0 is the tow point P; while it is attached its entries are carried along
but its position always follows from the rocket, eq. 10). Plain float arrays only.

The rocket block (eq. 35, with the sign of the last term corrected, see MODEL_NOTES.md):
    (Cqiᵀ M_d Cqi + M_i) q̈_i = F_i + Cqiᵀ (F_d − M_d β)
with q_i = (θ0, x0, y0), Cqi = [[l0 sin θ0, 1, 0], [−l0 cos θ0, 0, 1]], β = θ̇0² l0 [cos θ0, sin θ0] (eq. 27),
F_d the force on P (tension of element 1 plus its weight) and F_i = (M0, thrust + weight of the rocket).
Every other node is diagonal: ẍ = F / m.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from rtns.core.kinds import ATTACHED, FREE
from rtns.physics.tension import tension
from rtns.physics.thrust import thrust_at

ROCKET_DOF = 3

# Constant model data for the kernels; arrays are read-only by convention.
Model = namedtuple(
    "Model",
    [
        "node_mass",  # (n,) kg
        "rest_length",  # (n-1,) m
        "axial_stiffness",  # (n-1,) N: EA
        "law_id",  # (n-1,) int
        "law_params",  # (n-1, k)
        "gravity",  # m/s²
        "has_rocket",  # bool
        "rocket_mass",  # kg
        "rocket_inertia",  # kg m²
        "tail_distance",  # l0, m
        "thrust_times",  # s
        "thrust_forces",  # N
    ],
)


@njit(cache=True, error_model="numpy")
def tow_point(q, qd, l0, pos, vel):
    """P = C − l0·n(θ0) and its velocity (eq. 10), written into node 0."""
    c, s = np.cos(q[0]), np.sin(q[0])
    pos[0, 0] = q[1] - l0 * c
    pos[0, 1] = q[2] - l0 * s
    vel[0, 0] = qd[1] + l0 * s * qd[0]
    vel[0, 1] = qd[2] - l0 * c * qd[0]


@njit(cache=True, error_model="numpy")
def element_forces(model, pos, vel, node_force, element_tension, element_strain):
    """Tension of every element (eq. 40) added to its two nodes, plus each node's weight (eq. 42)."""
    n = pos.shape[0]
    for i in range(n):
        node_force[i, 0] = 0.0
        node_force[i, 1] = -model.node_mass[i] * model.gravity
    for e in range(n - 1):
        dx = pos[e + 1, 0] - pos[e, 0]
        dy = pos[e + 1, 1] - pos[e, 1]
        length = np.sqrt(dx * dx + dy * dy)
        l0 = model.rest_length[e]
        strain = (length - l0) / l0
        element_strain[e] = strain
        if length <= 0.0:
            element_tension[e] = 0.0
            continue
        ux, uy = dx / length, dy / length
        rate = ((vel[e + 1, 0] - vel[e, 0]) * ux + (vel[e + 1, 1] - vel[e, 1]) * uy) / l0
        row = model.law_params
        params = (row[e, 0], row[e, 1], row[e, 2], row[e, 3])
        t = tension(model.law_id[e], params, model.axial_stiffness[e], strain, rate)
        element_tension[e] = t
        node_force[e, 0] += t * ux
        node_force[e, 1] += t * uy
        node_force[e + 1, 0] -= t * ux
        node_force[e + 1, 1] -= t * uy


@njit(cache=True, error_model="numpy")
def rocket_accelerations(model, t, q, qd, force_on_tail, out):
    """Solve the 3×3 rocket block of eq. (35) for (θ̈0, ẍ0, ÿ0)."""
    theta, omega = q[0], qd[0]
    c, s = np.cos(theta), np.sin(theta)
    l0 = model.tail_distance
    md = model.node_mass[0]
    m0 = model.rocket_mass
    thrust = thrust_at(t, model.thrust_times, model.thrust_forces)
    # F_d − M_d β
    fdx = force_on_tail[0] - md * omega * omega * l0 * c
    fdy = force_on_tail[1] - md * omega * omega * l0 * s
    # right-hand side F_i + Cqiᵀ (F_d − M_d β); the wire rope's moment enters only through Cqiᵀ (M0 = 0)
    b0 = l0 * s * fdx - l0 * c * fdy
    b1 = thrust * c + fdx
    b2 = thrust * s - m0 * model.gravity + fdy
    # mass matrix Cqiᵀ M_d Cqi + M_i
    a00 = model.rocket_inertia + md * l0 * l0
    a01 = md * l0 * s
    a02 = -md * l0 * c
    a11 = m0 + md
    # eliminate x0 and y0 (a12 = 0): θ̈ (a00 − a01²/a11 − a02²/a11) = b0 − a01 b1/a11 − a02 b2/a11
    alpha = (b0 - (a01 * b1 + a02 * b2) / a11) / (a00 - (a01 * a01 + a02 * a02) / a11)
    out[0] = alpha
    out[1] = (b1 - a01 * alpha) / a11
    out[2] = (b2 - a02 * alpha) / a11


@njit(cache=True, error_model="numpy")
def derivatives(model, t, y, kind, dy, pos, vel, node_force, element_tension, element_strain):
    """dy/dt for the whole system; fills the work arrays (node positions, forces, tensions) on the way."""
    ndof = y.size // 2
    n = pos.shape[0]
    q = y[:ndof]
    qd = y[ndof:]
    for i in range(n):
        pos[i, 0] = q[ROCKET_DOF + 2 * i]
        pos[i, 1] = q[ROCKET_DOF + 2 * i + 1]
        vel[i, 0] = qd[ROCKET_DOF + 2 * i]
        vel[i, 1] = qd[ROCKET_DOF + 2 * i + 1]
    if model.has_rocket:
        tow_point(q, qd, model.tail_distance, pos, vel)
    element_forces(model, pos, vel, node_force, element_tension, element_strain)
    for k in range(ndof):
        dy[k] = qd[k]
        dy[ndof + k] = 0.0
    if model.has_rocket:
        acc = np.empty(3)
        rocket_accelerations(model, t, q, qd, node_force[0], acc)
        for k in range(ROCKET_DOF):
            dy[ndof + k] = acc[k]
    else:
        for k in range(ROCKET_DOF):
            dy[k] = 0.0
    for i in range(n):
        j = ROCKET_DOF + 2 * i
        if kind[i] == FREE:
            dy[ndof + j] = node_force[i, 0] / model.node_mass[i]
            dy[ndof + j + 1] = node_force[i, 1] / model.node_mass[i]
        elif kind[i] != ATTACHED:
            dy[j] = 0.0
            dy[j + 1] = 0.0
