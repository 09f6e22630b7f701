"""Material damping: the viscoelastic (Maxwell) branches of the elements, updated implicitly after each step.

Each taut element carries branches j (rtns.physics.tension: one, or a Prony series), each a spring
k_j = k·EA/l0 in series with a dashpot, whose forces obey dT_j/dt = k_j·dl/dt − T_j/τ_j; the kernels add
their sum T_b to the element's tension. The integrator's stages hold T_b fixed; after each step the branches
and the node velocities are advanced together by backward Euler over the step h,

    T_j⁺ = a_j·(T_j + k_j·h·dl/dt⁺),   a_j = 1/(1 + h/τ_j),
    M v⁺ = M v + h·Σ_e ΔT_e·(±u_e),  ΔT_e = Σ_j (T_j⁺ − T_j),   dl/dt⁺ = u_e·(v⁺_{e+1} − v⁺_e),

with u_e the element's direction at the end of the step, so that ΔT_e = C_e·dl/dt⁺ + Σ_j (a_j − 1)·T_j with
C_e = h·Σ_j a_j·k_j. Eliminating the velocities leaves one equation per loaded element in the increments ΔT
(the Schur complement on the elements, which for a chain is scalar):

    ΔT_e/(C_e·h) + (1/m_e + 1/m_{e+1})·ΔT_e − (u_e·u_{e+1})/m_{e+1}·ΔT_{e+1} − (u_e·u_{e−1})/m_e·ΔT_{e−1}
        = (Σ_j (a_j − 1)·T_j/C_e + dl/dt)/h,

symmetric, tridiagonal and diagonally dominant (1/m = 0 at a node that does not move freely): one Thomas
sweep, O(n), without pivoting; each branch then takes its share of dl/dt⁺. Backward Euler is L-stable, so the
branches' stiff mesh modes never limit the step; it is first order in h in the branch force (RK4's order is
kept when no element has a branch). Nodes that do not move freely keep their velocity: at a rigidly attached
tow point the branch's change reaches the rocket one step late, through the next step's tension. A slack
element's branches carry nothing and are reset; the payout element has none. The kinetic energy that the
update changes is booked as damping work in the energy account, which subtracts the energy the branches
still hold (Σ T_j²/2k_j) at the end.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rtns.core.equations import FAST_MATH, P_DAMPING, ROCKET_DOF, leaves_mouth
from rtns.core.kinds import FREE


@njit(cache=True, fastmath=FAST_MATH)
def relax_branches(model, y, kind, h, branch, parts, energy, diag, upper, rhs, unit):
    """Backward-Euler step of length h of the branches and the node velocities of y, in place: ``parts``
    (n − 1, K) the branch forces T_j, ``branch`` (n − 1,) their sums, the force the kernels add.

    ``diag``, ``upper`` and ``rhs`` (n − 1,) and ``unit`` (n − 1, 2) are work arrays: row e of the system has
    diag[e] at column e and upper[e] at column e + 1 (and upper[e − 1] at e − 1); unit[e] is the direction of
    a loaded branch's element (zero for the others)."""
    n = model.node_mass.size
    ndof = y.size // 2
    for e in range(n - 1):
        a, b = ROCKET_DOF + 2 * e, ROCKET_DOF + 2 * (e + 1)
        dx, dy = y[b] - y[a], y[b + 1] - y[a + 1]
        length = np.sqrt(dx * dx + dy * dy)
        compliance, relaxing = 0.0, 0.0  # C_e and Σ_j (a_j − 1)·T_j
        for j in range(parts.shape[1]):
            relax = 1.0 / (1.0 + h / model.branch_time[e, j])
            compliance += relax * model.branch_stiffness[e, j] * h
            relaxing += (relax - 1.0) * parts[e, j]
        if compliance <= 0.0 or length <= model.rest_length[e] or leaves_mouth(kind, e):
            branch[e] = 0.0
            parts[e, :] = 0.0
            unit[e, 0], unit[e, 1] = 0.0, 0.0
            continue
        ux, uy = dx / length, dy / length
        unit[e, 0], unit[e, 1] = ux, uy
        inv_a = 1.0 / model.node_mass[e] if kind[e] == FREE else 0.0
        inv_b = 1.0 / model.node_mass[e + 1] if kind[e + 1] == FREE else 0.0
        ldot = (y[ndof + b] - y[ndof + a]) * ux + (y[ndof + b + 1] - y[ndof + a + 1]) * uy
        diag[e] = 1.0 / (compliance * h) + inv_a + inv_b
        rhs[e] = (relaxing / compliance + ldot) / h
        if e > 0 and (unit[e - 1, 0] != 0.0 or unit[e - 1, 1] != 0.0):
            upper[e - 1] = -(unit[e - 1, 0] * ux + unit[e - 1, 1] * uy) * inv_a
    # only runs of loaded elements are coupled (on average 40 % of a flight's elements are; the stowed line and
    # slack spans are not): solve each run on its own and leave the other nodes as they are
    kinetic_change = 0.0
    start = 0
    for e in range(n):
        if e < n - 1 and (unit[e, 0] != 0.0 or unit[e, 1] != 0.0):
            continue
        if e > start:  # elements start … e − 1 are loaded, joining nodes start … e
            _thomas(diag[start:e], upper[start:e - 1], rhs[start:e])
            kinetic_change += _apply_increments(model, y, kind, h, unit, rhs, start, e)
            _share_increments(model, h, branch, parts, rhs, start, e)
        start = e + 1
    energy[P_DAMPING] += kinetic_change


@njit(cache=True, fastmath=FAST_MATH)
def _apply_increments(model, y, kind, h, unit, increment, first, end):
    """Add the pulls of the branch increments of elements first … end − 1 to the velocities of the free nodes
    first … end; returns the change of those nodes' kinetic energy."""
    ndof = y.size // 2
    kinetic = 0.0
    for i in range(first, end + 1):
        if kind[i] != FREE:
            continue
        j = ndof + ROCKET_DOF + 2 * i
        m = model.node_mass[i]
        dvx, dvy = 0.0, 0.0
        if i < end:  # element i pulls its first node along u_i
            dvx += h * increment[i] * unit[i, 0] / m
            dvy += h * increment[i] * unit[i, 1] / m
        if i > first:  # element i − 1 pulls its second node back along u_{i−1}
            dvx -= h * increment[i - 1] * unit[i - 1, 0] / m
            dvy -= h * increment[i - 1] * unit[i - 1, 1] / m
        kinetic += m * (y[j] * dvx + y[j + 1] * dvy) + 0.5 * m * (dvx * dvx + dvy * dvy)
        y[j] += dvx
        y[j + 1] += dvy
    return kinetic


@njit(cache=True, fastmath=FAST_MATH)
def _share_increments(model, h, branch, parts, increment, first, end):
    """Each branch of elements first … end − 1 takes T_j⁺ = a_j·(T_j + k_j·h·dl/dt⁺), with dl/dt⁺ recovered
    from the element's increment ΔT_e = C_e·dl/dt⁺ + Σ_j (a_j − 1)·T_j; the sum is the kernels' force."""
    for e in range(first, end):
        compliance, relaxing = 0.0, 0.0
        for j in range(parts.shape[1]):
            relax = 1.0 / (1.0 + h / model.branch_time[e, j])
            compliance += relax * model.branch_stiffness[e, j] * h
            relaxing += (relax - 1.0) * parts[e, j]
        ldot = (increment[e] - relaxing) / compliance
        total = 0.0
        for j in range(parts.shape[1]):
            relax = 1.0 / (1.0 + h / model.branch_time[e, j])
            parts[e, j] = relax * (parts[e, j] + model.branch_stiffness[e, j] * h * ldot)
            total += parts[e, j]
        branch[e] = total


@njit(cache=True, fastmath=FAST_MATH)
def _thomas(diag, upper, rhs):
    """Solve the symmetric tridiagonal system (diagonal ``diag``, off-diagonal ``upper``) in place: the
    solution replaces ``rhs``; ``diag`` is overwritten. No pivoting: the system is diagonally dominant."""
    n = diag.shape[0]
    for i in range(1, n):
        w = upper[i - 1] / diag[i - 1]
        diag[i] -= w * upper[i - 1]
        rhs[i] -= w * rhs[i - 1]
    rhs[n - 1] /= diag[n - 1]
    for i in range(n - 2, -1, -1):
        rhs[i] = (rhs[i] - upper[i] * rhs[i + 1]) / diag[i]
