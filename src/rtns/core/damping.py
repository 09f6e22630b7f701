"""Material damping: the viscoelastic (Maxwell) branches of the elements, updated implicitly after each step.

Each taut element carries a branch force T_b with dT_b/dt = k_b·dl/dt − T_b/τ (rtns.physics.tension:
k_b = k·EA/l0, a spring in series with a dashpot). The integrator's stages hold T_b fixed; after each step
the branches and the node velocities are advanced together by backward Euler over the step h,

    T_b⁺ = a·(T_b + k_b·h·dl/dt⁺),   a = 1/(1 + h/τ),
    M v⁺ = M v + h·Σ_e (T_b⁺ − T_b)·(±u_e),        dl/dt⁺ = u_e·(v⁺_{e+1} − v⁺_e),

with u_e the element's direction at the end of the step. Eliminating T_b⁺ leaves

    (M + h·C) v⁺ = M v − h·Σ_e (1 − a)·T_b·(±u_e),   C = Σ_e a·k_b·h·(u_e u_eᵀ between e, e + 1),

block tridiagonal along the chain (2 × 2 blocks): one block-Thomas sweep, O(n). Backward Euler is L-stable,
so the branches' stiff mesh modes never limit the step; it is first order in h in the branch force (RK4's
order is kept when no element has a branch). Nodes that do not move freely keep their velocity: at a rigidly
attached tow point the branch's change reaches the rocket one step late, through the next step's tension. A
slack element's branch carries nothing and is reset; the payout element has none. The kinetic energy that
the update changes is booked as damping work in the energy account, which subtracts the energy the branches
still hold (T_b²/2k_b) at the end.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rtns.core.equations import FAST_MATH, P_DAMPING, ROCKET_DOF, leaves_mouth
from rtns.core.kinds import FREE


@njit(cache=True, fastmath=FAST_MATH)
def relax_branches(model, y, kind, h, branch, energy, diag, upper, lower, rhs, unit):
    """Backward-Euler step of length h of the branches ``branch`` and the node velocities of y, in place.

    ``diag`` (n, 2, 2), ``upper`` and ``lower`` (n − 1, 2, 2), ``rhs`` (n, 2) and ``unit`` (n − 1, 2) are work
    arrays: row i of the block system has diag[i] at column i, upper[i] at column i + 1 and lower[i − 1] at
    column i − 1; unit[e] is the direction of a loaded branch's element (zero for the others)."""
    n = model.node_mass.size
    ndof = y.size // 2
    for i in range(n):
        j = ndof + ROCKET_DOF + 2 * i
        m = model.node_mass[i] if kind[i] == FREE else 1.0
        diag[i, 0, 0], diag[i, 0, 1], diag[i, 1, 0], diag[i, 1, 1] = m, 0.0, 0.0, m
        rhs[i, 0] = m * y[j]
        rhs[i, 1] = m * y[j + 1]
    kinetic_before = 0.0
    for e in range(n - 1):
        for r in range(2):
            for c in range(2):
                upper[e, r, c] = 0.0
                lower[e, r, c] = 0.0
        kb = model.branch_stiffness[e]
        a, b = ROCKET_DOF + 2 * e, ROCKET_DOF + 2 * (e + 1)
        dx, dy = y[b] - y[a], y[b + 1] - y[a + 1]
        length = np.sqrt(dx * dx + dy * dy)
        if kb <= 0.0 or length <= model.rest_length[e] or leaves_mouth(kind, e):
            branch[e] = 0.0
            unit[e, 0], unit[e, 1] = 0.0, 0.0
            continue
        ux, uy = dx / length, dy / length
        unit[e, 0], unit[e, 1] = ux, uy
        relax = 1.0 / (1.0 + h / model.branch_time[e])
        k = h * h * relax * kb
        kxx, kxy, kyy = k * ux * ux, k * ux * uy, k * uy * uy
        fx, fy = h * (1.0 - relax) * branch[e] * ux, h * (1.0 - relax) * branch[e] * uy
        if kind[e] == FREE:
            diag[e, 0, 0] += kxx
            diag[e, 0, 1] += kxy
            diag[e, 1, 0] += kxy
            diag[e, 1, 1] += kyy
            upper[e, 0, 0], upper[e, 0, 1], upper[e, 1, 0], upper[e, 1, 1] = -kxx, -kxy, -kxy, -kyy
            rhs[e, 0] -= fx
            rhs[e, 1] -= fy
        if kind[e + 1] == FREE:
            diag[e + 1, 0, 0] += kxx
            diag[e + 1, 0, 1] += kxy
            diag[e + 1, 1, 0] += kxy
            diag[e + 1, 1, 1] += kyy
            lower[e, 0, 0], lower[e, 0, 1], lower[e, 1, 0], lower[e, 1, 1] = -kxx, -kxy, -kxy, -kyy
            rhs[e + 1, 0] += fx
            rhs[e + 1, 1] += fy
    # only runs of nodes joined by loaded branches are coupled (on average 40 % of a flight's elements; the
    # stowed line and slack spans are not): solve each run on its own and leave the other nodes as they are
    kinetic_after = 0.0
    start = 0
    for e in range(n):
        if e < n - 1 and (unit[e, 0] != 0.0 or unit[e, 1] != 0.0):
            continue
        if e > start:  # nodes start … e are joined by the loaded elements start … e − 1
            for i in range(start, e + 1):
                if kind[i] == FREE:
                    j = ndof + ROCKET_DOF + 2 * i
                    kinetic_before += 0.5 * model.node_mass[i] * (y[j] * y[j] + y[j + 1] * y[j + 1])
            _block_thomas(diag[start : e + 1], upper[start:e], lower[start:e], rhs[start : e + 1])
            for i in range(start, e + 1):
                if kind[i] == FREE:
                    j = ndof + ROCKET_DOF + 2 * i
                    y[j], y[j + 1] = rhs[i, 0], rhs[i, 1]
                    kinetic_after += 0.5 * model.node_mass[i] * (y[j] * y[j] + y[j + 1] * y[j + 1])
        start = e + 1
    energy[P_DAMPING] += kinetic_after - kinetic_before
    for e in range(n - 1):
        ux, uy = unit[e, 0], unit[e, 1]
        if ux == 0.0 and uy == 0.0:
            continue
        a, b = ndof + ROCKET_DOF + 2 * e, ndof + ROCKET_DOF + 2 * (e + 1)
        ldot = (y[b] - y[a]) * ux + (y[b + 1] - y[a + 1]) * uy
        branch[e] = (branch[e] + model.branch_stiffness[e] * h * ldot) / (1.0 + h / model.branch_time[e])


@njit(cache=True, fastmath=FAST_MATH)
def _block_thomas(diag, upper, lower, rhs):
    """Solve the block-tridiagonal system in place: the solution replaces ``rhs``; ``diag`` is overwritten."""
    n = diag.shape[0]
    for i in range(1, n):
        p00, p01, p10, p11 = _inverse(diag[i - 1])
        low = lower[i - 1]
        w00 = low[0, 0] * p00 + low[0, 1] * p10  # w = lower[i − 1] · diag[i − 1]⁻¹
        w01 = low[0, 0] * p01 + low[0, 1] * p11
        w10 = low[1, 0] * p00 + low[1, 1] * p10
        w11 = low[1, 0] * p01 + low[1, 1] * p11
        up = upper[i - 1]
        diag[i, 0, 0] -= w00 * up[0, 0] + w01 * up[1, 0]
        diag[i, 0, 1] -= w00 * up[0, 1] + w01 * up[1, 1]
        diag[i, 1, 0] -= w10 * up[0, 0] + w11 * up[1, 0]
        diag[i, 1, 1] -= w10 * up[0, 1] + w11 * up[1, 1]
        rhs[i, 0] -= w00 * rhs[i - 1, 0] + w01 * rhs[i - 1, 1]
        rhs[i, 1] -= w10 * rhs[i - 1, 0] + w11 * rhs[i - 1, 1]
    for i in range(n - 1, -1, -1):
        r0, r1 = rhs[i, 0], rhs[i, 1]
        if i < n - 1:
            up = upper[i]
            r0 -= up[0, 0] * rhs[i + 1, 0] + up[0, 1] * rhs[i + 1, 1]
            r1 -= up[1, 0] * rhs[i + 1, 0] + up[1, 1] * rhs[i + 1, 1]
        p00, p01, p10, p11 = _inverse(diag[i])
        rhs[i, 0] = p00 * r0 + p01 * r1
        rhs[i, 1] = p10 * r0 + p11 * r1


@njit(cache=True, inline="always")
def _inverse(a):
    det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    return a[1, 1] / det, -a[0, 1] / det, -a[1, 0] / det, a[0, 0] / det
