"""Material damping integrated implicitly: a backward-Euler step for the dashpots along the chain.

Stiffness-proportional damping (T_d = β·EA·dε/dt, rtns.physics.tension) grows with frequency, so the
chain's shortest mesh modes are overdamped and, integrated explicitly, their fast root ω(ζ + √(ζ² − 1)) ≈ βω²
sets a step that falls like the segment length squared. Here the dashpots are split off the explicit step
(Lie splitting): after each step of the integrator the node velocities solve

    (M + h·C) v⁺ = M v,        C = Σ_e c_e · (u_e u_eᵀ between nodes e and e + 1),  c_e = β_e·EA_e / l0_e,

for every element that is taut at the end of the step, u_e its direction. C is block tridiagonal along the
chain (2 × 2 blocks), so the solve is one block-Thomas sweep, O(n). Backward Euler is L-stable: an
overdamped mode is damped in one step instead of limiting it, and a slow mode's damping is right to first
order in h. Nodes that do not move freely (held, fixed, stowed) keep their velocity; the element at an
attached tow point is left to the explicit step, whose reaction on the rocket it needs. The kinetic energy
the solve removes, −h·v⁺ᵀCv⁺ − ½(v − v⁺)ᵀM(v − v⁺) ≤ 0, is booked as damping in the energy account.

Unlike the explicit dashpot, which never pushes (the total tension stays ≥ 0), the implicit one acts on an
element taut at the end of the step whatever the sign of its force: a taut element that shortens fast is
resisted by up to β·EA·dε/dt more than its elastic tension.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rtns.core.equations import FAST_MATH, P_DAMPING, ROCKET_DOF
from rtns.core.kinds import ATTACHED, FREE, STOWED


@njit(cache=True, fastmath=FAST_MATH)
def damp_velocities(model, y, kind, h, energy, diag, upper, lower, rhs):
    """Backward-Euler step of length h of the elements' dashpots, in place on the node velocities of y.

    ``diag`` (n, 2, 2), ``upper`` and ``lower`` (n − 1, 2, 2) and ``rhs`` (n, 2) are work arrays: row i of the
    block system has diag[i] at column i, upper[i] at column i + 1 and lower[i − 1] at column i − 1."""
    n = model.node_mass.size
    ndof = y.size // 2
    for i in range(n):
        j = ROCKET_DOF + 2 * i
        m = model.node_mass[i] if kind[i] == FREE else 1.0
        diag[i, 0, 0], diag[i, 0, 1], diag[i, 1, 0], diag[i, 1, 1] = m, 0.0, 0.0, m
        rhs[i, 0] = m * y[ndof + j]
        rhs[i, 1] = m * y[ndof + j + 1]
    active = False
    for e in range(n - 1):
        for r in range(2):
            for c in range(2):
                upper[e, r, c] = 0.0
                lower[e, r, c] = 0.0
        if model.damping_time[e] <= 0.0 or kind[e] == ATTACHED or (kind[e + 1] == STOWED and kind[e] != STOWED):
            continue
        a, b = ROCKET_DOF + 2 * e, ROCKET_DOF + 2 * (e + 1)
        dx, dy = y[b] - y[a], y[b + 1] - y[a + 1]
        length = np.sqrt(dx * dx + dy * dy)
        l0 = model.rest_length[e]
        if length <= l0:
            continue
        ux, uy = dx / length, dy / length
        k = h * model.damping_time[e] * model.axial_stiffness[e] / l0
        kxx, kxy, kyy = k * ux * ux, k * ux * uy, k * uy * uy
        if kind[e] == FREE:
            diag[e, 0, 0] += kxx
            diag[e, 0, 1] += kxy
            diag[e, 1, 0] += kxy
            diag[e, 1, 1] += kyy
            upper[e, 0, 0], upper[e, 0, 1], upper[e, 1, 0], upper[e, 1, 1] = -kxx, -kxy, -kxy, -kyy
            active = True
        if kind[e + 1] == FREE:
            diag[e + 1, 0, 0] += kxx
            diag[e + 1, 0, 1] += kxy
            diag[e + 1, 1, 0] += kxy
            diag[e + 1, 1, 1] += kyy
            lower[e, 0, 0], lower[e, 0, 1], lower[e, 1, 0], lower[e, 1, 1] = -kxx, -kxy, -kxy, -kyy
            active = True
    if not active:
        return
    kinetic_before = 0.0
    for i in range(n):
        if kind[i] == FREE:
            j = ndof + ROCKET_DOF + 2 * i
            kinetic_before += 0.5 * model.node_mass[i] * (y[j] * y[j] + y[j + 1] * y[j + 1])
    # block Thomas: eliminate lower[i − 1] from row i, then substitute back
    for i in range(1, n):
        p00, p01, p10, p11 = _inverse(diag[i - 1])
        # w = lower[i − 1] · diag[i − 1]⁻¹
        l = lower[i - 1]
        w00 = l[0, 0] * p00 + l[0, 1] * p10
        w01 = l[0, 0] * p01 + l[0, 1] * p11
        w10 = l[1, 0] * p00 + l[1, 1] * p10
        w11 = l[1, 0] * p01 + l[1, 1] * p11
        u = upper[i - 1]
        diag[i, 0, 0] -= w00 * u[0, 0] + w01 * u[1, 0]
        diag[i, 0, 1] -= w00 * u[0, 1] + w01 * u[1, 1]
        diag[i, 1, 0] -= w10 * u[0, 0] + w11 * u[1, 0]
        diag[i, 1, 1] -= w10 * u[0, 1] + w11 * u[1, 1]
        rhs[i, 0] -= w00 * rhs[i - 1, 0] + w01 * rhs[i - 1, 1]
        rhs[i, 1] -= w10 * rhs[i - 1, 0] + w11 * rhs[i - 1, 1]
    for i in range(n - 1, -1, -1):
        r0, r1 = rhs[i, 0], rhs[i, 1]
        if i < n - 1:
            u = upper[i]
            r0 -= u[0, 0] * rhs[i + 1, 0] + u[0, 1] * rhs[i + 1, 1]
            r1 -= u[1, 0] * rhs[i + 1, 0] + u[1, 1] * rhs[i + 1, 1]
        p00, p01, p10, p11 = _inverse(diag[i])
        rhs[i, 0] = p00 * r0 + p01 * r1
        rhs[i, 1] = p10 * r0 + p11 * r1
    kinetic_after = 0.0
    for i in range(n):
        if kind[i] == FREE:
            j = ndof + ROCKET_DOF + 2 * i
            y[j], y[j + 1] = rhs[i, 0], rhs[i, 1]
            kinetic_after += 0.5 * model.node_mass[i] * (y[j] * y[j] + y[j + 1] * y[j + 1])
    energy[P_DAMPING] += kinetic_after - kinetic_before


@njit(cache=True, inline="always")
def _inverse(a):
    det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    return a[1, 1] / det, -a[0, 1] / det, -a[1, 0] / det, a[0, 0] / det
