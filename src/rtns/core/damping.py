"""Material damping, updated implicitly once a step (after it, or within Verlet's step before its closing
evaluation: rtns.core.integrators.verlet_step): the viscoelastic (Maxwell) branches of the elements and the
bending dashpots of the joints.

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
tow point the branch's change reaches the rocket through the next evaluation's tension (a step late after
the step; within Verlet's step, in its closing kick). A slack
element's branches carry nothing and are reset; the payout element has none. The kinetic energy that the
update changes is booked as damping work in the energy account, which subtracts the energy the branches
still hold (Σ T_j²/2k_j) at the end. The branches of an element that Verlet sub-steps advance instead with
its sub-steps, exactly, where its section is well damped and the step is short of its fastest mode's half
period (rtns.core.integrators.BRANCHES_SUB_STEPPED_BELOW): held over a step and relaxed at its end, the branches
of elements ringing within the step took out of them what depended on ω·dt, the shipped step's largest
error (docs/modelling-log.md, ninth session).

The bending dashpots (rtns.physics.bending) follow, by backward Euler too: joint i's moment μ_i = c_i·φ̇_i⁺
with φ̇_i = g_i·v (g_i = ∂φ_i/∂x, on nodes i − 1, i, i + 1) and M v⁺ = M v − h·Σ_i g_i·μ_i, so that

    μ_i/(c_i·h) + Σ_k (g_i·M⁻¹·g_k)·μ_k = g_i·v/h,

symmetric positive definite and pentadiagonal (joints i and k share a node for |i − k| ≤ 2): one banded
elimination without pivoting, O(n). Their zig-zag decays at 16·c_b/(μ·l⁴), which an explicit step would
have to resolve (a mesh twice as fine, a step sixteen times shorter); backward Euler damps it at any step.
A dashpot acts where its three nodes move freely (where bending acts, rtns.core.equations.joint_bends, less
the joint next to a node held or attached to the rocket, whose reaction this update could not pass on), so it
conserves momentum and angular momentum (Σ g = 0, and φ does not change under a rotation) and only
dissipates: M + h·C is positive definite, so the kinetic energy it removes is positive.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rtns.core.equations import (
    FAST_MATH, P_DAMPING, ROCKET_DOF, WITHOUT_RUNTIME, joint_bends, sub_stepped_now,
)
from rtns.core.kinds import FREE, STOWED
from rtns.physics.bending import joint_gradient


@njit(cache=True)
def branch_relaxation(model, h):
    """The factors of a backward-Euler update of length h of every element's branches: a_j = τ_j/(τ_j + h)
    (n − 1, K), and 1/C_e with C_e = h·Σ_j a_j·k_j (n − 1; 0 for an element without branches)."""
    relax = model.branch_time / (model.branch_time + h)
    compliance = h * (relax * model.branch_stiffness).sum(axis=1)
    inverse = np.zeros_like(compliance)
    for e in range(compliance.size):
        if compliance[e] > 0.0:
            inverse[e] = 1.0 / compliance[e]
    return relax, inverse


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def relax_branches(model, y, kind, h, relax, inverse_compliance, inverse_mass, branch, parts, energy, diag, upper,
                   rhs, unit, relaxing, in_sub_steps, impulse_share=1.0):
    """Backward-Euler step of length h of the branches and the node velocities of y, in place: ``parts``
    (n − 1, K) the branch forces T_j, ``branch`` (n − 1,) their sums, the force the kernels add; ``relax`` and
    ``inverse_compliance`` the step's factors a_j and 1/C_e (:func:`branch_relaxation` of h), ``inverse_mass``
    (n,) 1/m of every node.

    ``diag``, ``upper`` and ``rhs`` (n − 1,) and ``unit`` (n − 1, 2) are work arrays: row e of the system has
    diag[e] at column e and upper[e] at column e + 1 (and upper[e − 1] at e − 1); unit[e] is the direction of
    a loaded branch's element (zero for the others); ``relaxing`` (n − 1,) keeps each loaded element's
    Σ_j (a_j − 1)·T_j for the branches' shares. The elements of ``in_sub_steps`` (n − 1, bool) are left alone
    while sub-stepped: their branches advance with Verlet's sub-steps (rtns.core.equations.fast_accelerations).
    The velocities take ``impulse_share`` of the increments' impulse h·ΔT: Verlet that updates the branches
    before its closing evaluation gives them the rest in its closing kick (rtns.core.integrators.verlet_step)."""
    n = model.node_mass.size
    ndof = y.size // 2
    inverse_h = 1.0 / h
    for e in range(n - 1):
        if in_sub_steps[e] and sub_stepped_now(model, kind, e):
            unit[e, 0], unit[e, 1] = 0.0, 0.0
            continue
        a, b = ROCKET_DOF + 2 * e, ROCKET_DOF + 2 * (e + 1)
        dx, dy = y[b] - y[a], y[b + 1] - y[a + 1]
        # leaving the mouth or in the pile, or without branches: treated as slack, without the root
        length = 0.0 if kind[e + 1] == STOWED or inverse_compliance[e] == 0.0 else np.sqrt(dx * dx + dy * dy)
        if length <= model.rest_length[e]:
            branch[e] = 0.0
            parts[e, :] = 0.0
            unit[e, 0], unit[e, 1] = 0.0, 0.0
            continue
        sum_relaxing = 0.0  # Σ_j (a_j − 1)·T_j
        for j in range(parts.shape[1]):
            sum_relaxing += (relax[e, j] - 1.0) * parts[e, j]
        relaxing[e] = sum_relaxing
        inverse_length = 1.0 / length
        ux, uy = dx * inverse_length, dy * inverse_length
        unit[e, 0], unit[e, 1] = ux, uy
        inv_a = inverse_mass[e] if kind[e] == FREE else 0.0
        inv_b = inverse_mass[e + 1] if kind[e + 1] == FREE else 0.0
        ldot = (y[ndof + b] - y[ndof + a]) * ux + (y[ndof + b + 1] - y[ndof + a + 1]) * uy
        diag[e] = inverse_compliance[e] * inverse_h + inv_a + inv_b
        rhs[e] = (sum_relaxing * inverse_compliance[e] + ldot) * inverse_h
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
            kinetic_change += _apply_increments(model, y, kind, impulse_share * h, inverse_mass, unit, rhs, start, e)
            _share_increments(model, h, relax, inverse_compliance, branch, parts, rhs, relaxing, start, e)
        start = e + 1
    energy[P_DAMPING] += kinetic_change


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def _apply_increments(model, y, kind, h, inverse_mass, unit, increment, first, end):
    """Add the pulls of the branch increments of elements first … end − 1 over h to the velocities of the free
    nodes first … end; returns the change of those nodes' kinetic energy."""
    ndof = y.size // 2
    kinetic = 0.0
    for i in range(first, end + 1):
        if kind[i] != FREE:
            continue
        j = ndof + ROCKET_DOF + 2 * i
        m = model.node_mass[i]
        impulse = h * inverse_mass[i]
        dvx, dvy = 0.0, 0.0
        if i < end:  # element i pulls its first node along u_i
            dvx += impulse * increment[i] * unit[i, 0]
            dvy += impulse * increment[i] * unit[i, 1]
        if i > first:  # element i − 1 pulls its second node back along u_{i−1}
            dvx -= impulse * increment[i - 1] * unit[i - 1, 0]
            dvy -= impulse * increment[i - 1] * unit[i - 1, 1]
        kinetic += m * (y[j] * dvx + y[j + 1] * dvy) + 0.5 * m * (dvx * dvx + dvy * dvy)
        y[j] += dvx
        y[j + 1] += dvy
    return kinetic


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def _share_increments(model, h, relax, inverse_compliance, branch, parts, increment, relaxing, first, end):
    """Each branch of elements first … end − 1 takes T_j⁺ = a_j·(T_j + k_j·h·dl/dt⁺), with dl/dt⁺ recovered
    from the element's increment ΔT_e = C_e·dl/dt⁺ + Σ_j (a_j − 1)·T_j (``relaxing``: that sum); the sum of
    the branches is the kernels' force."""
    for e in range(first, end):
        ldot = (increment[e] - relaxing[e]) * inverse_compliance[e]
        total = 0.0
        for j in range(parts.shape[1]):
            parts[e, j] = relax[e, j] * (parts[e, j] + model.branch_stiffness[e, j] * h * ldot)
            total += parts[e, j]
        branch[e] = total


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def _thomas(diag, upper, rhs):
    """Solve the symmetric tridiagonal system (diagonal ``diag``, off-diagonal ``upper``) in place: the
    solution replaces ``rhs``; ``diag`` is overwritten (with the pivots' reciprocals). No pivoting: the system
    is diagonally dominant."""
    n = diag.shape[0]
    diag[0] = 1.0 / diag[0]  # each pivot's reciprocal, which the back substitution takes again
    for i in range(1, n):
        w = upper[i - 1] * diag[i - 1]
        diag[i] = 1.0 / (diag[i] - w * upper[i - 1])
        rhs[i] -= w * rhs[i - 1]
    rhs[n - 1] *= diag[n - 1]
    for i in range(n - 2, -1, -1):
        rhs[i] = (rhs[i] - upper[i] * rhs[i + 1]) * diag[i]


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def relax_joints(model, y, kind, h, energy, rows, gradient, change):
    """Backward-Euler step of length h of the bending dashpots with the node velocities of y, in place.

    Work arrays: ``rows`` (n, 4), row i of the joints' system (its diagonal, its couplings to joints i + 1 and
    i + 2, its right-hand side, which the solve turns into μ_i); ``gradient`` (n, 4), g_i at nodes i − 1 and
    i + 1 (node i's is minus their sum; zero for a joint that does not act); ``change`` (n, 2), the nodes'
    velocity changes."""
    n = model.node_mass.size
    ndof = y.size // 2
    pos = y[ROCKET_DOF:ndof].reshape(n, 2)
    vel = y[ndof + ROCKET_DOF:].reshape(n, 2)
    rows[:, :] = 0.0
    rows[:, 0] = 1.0  # a joint that does not act: μ = 0
    gradient[:, :] = 0.0
    for i in range(1, n - 1):
        if model.joint_damping[i] > 0.0 and joint_bends(kind, i) and kind[i - 1] == FREE:
            gradient[i, 0], gradient[i, 1], gradient[i, 2], gradient[i, 3] = joint_gradient(
                model.rest_length[i - 1], model.rest_length[i], pos[i, 0] - pos[i - 1, 0],
                pos[i, 1] - pos[i - 1, 1], pos[i + 1, 0] - pos[i, 0], pos[i + 1, 1] - pos[i, 1])
    acting = False
    for i in range(1, n - 1):
        g0x, g0y, g2x, g2y = gradient[i, 0], gradient[i, 1], gradient[i, 2], gradient[i, 3]
        if g0x == 0.0 and g0y == 0.0 and g2x == 0.0 and g2y == 0.0:
            continue
        acting = True
        g1x, g1y = -g0x - g2x, -g0y - g2y
        w0, w1, w2 = 1.0 / model.node_mass[i - 1], 1.0 / model.node_mass[i], 1.0 / model.node_mass[i + 1]
        rows[i, 0] = (g0x * g0x + g0y * g0y) * w0 + (g1x * g1x + g1y * g1y) * w1 + (g2x * g2x + g2y * g2y) * w2 \
            + 1.0 / (model.joint_damping[i] * h)
        rows[i, 3] = (g0x * vel[i - 1, 0] + g0y * vel[i - 1, 1] + g1x * vel[i, 0] + g1y * vel[i, 1]
                      + g2x * vel[i + 1, 0] + g2y * vel[i + 1, 1]) / h
        if i + 1 < n - 1:  # joint i + 1 shares nodes i (its first) and i + 1 (its middle)
            n0x, n0y, n2x, n2y = gradient[i + 1, 0], gradient[i + 1, 1], gradient[i + 1, 2], gradient[i + 1, 3]
            rows[i, 1] = (g1x * n0x + g1y * n0y) * w1 - (g2x * (n0x + n2x) + g2y * (n0y + n2y)) * w2
        if i + 2 < n - 1:  # joint i + 2 shares node i + 1 (its first)
            rows[i, 2] = (g2x * gradient[i + 2, 0] + g2y * gradient[i + 2, 1]) * w2
    if not acting:
        return
    _pentadiagonal(rows)
    change[:, :] = 0.0
    for i in range(1, n - 1):
        moment = rows[i, 3]
        if moment == 0.0:
            continue
        g0x, g0y, g2x, g2y = gradient[i, 0], gradient[i, 1], gradient[i, 2], gradient[i, 3]
        change[i - 1, 0] -= h * moment * g0x
        change[i - 1, 1] -= h * moment * g0y
        change[i, 0] += h * moment * (g0x + g2x)
        change[i, 1] += h * moment * (g0y + g2y)
        change[i + 1, 0] -= h * moment * g2x
        change[i + 1, 1] -= h * moment * g2y
    kinetic = 0.0
    for i in range(n):  # only the free nodes of acting joints have a change
        if change[i, 0] == 0.0 and change[i, 1] == 0.0:
            continue
        m = model.node_mass[i]
        dvx, dvy = change[i, 0] * (1.0 / m), change[i, 1] * (1.0 / m)
        kinetic += m * (vel[i, 0] * dvx + vel[i, 1] * dvy) + 0.5 * m * (dvx * dvx + dvy * dvy)
        vel[i, 0] += dvx
        vel[i, 1] += dvy
    energy[P_DAMPING] += kinetic


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def _pentadiagonal(rows):
    """Solve the symmetric pentadiagonal system in ``rows`` (n, 4): row i has rows[i, 0] at column i,
    rows[i, 1] at i ± 1 and rows[i, 2] at i ± 2 (of the rows before it) and the right-hand side rows[i, 3],
    which the solution replaces; the rest is overwritten. No pivoting: the system is positive definite."""
    n = rows.shape[0]
    for k in range(n - 1):
        d, e, f = rows[k, 0], rows[k, 1], rows[k, 2]
        rows[k + 1, 0] -= e * e / d
        rows[k + 1, 3] -= e / d * rows[k, 3]
        if k + 2 < n:
            rows[k + 1, 1] -= e * f / d
            rows[k + 2, 0] -= f * f / d
            rows[k + 2, 3] -= f / d * rows[k, 3]
    rows[n - 1, 3] /= rows[n - 1, 0]
    if n > 1:
        rows[n - 2, 3] = (rows[n - 2, 3] - rows[n - 2, 1] * rows[n - 1, 3]) / rows[n - 2, 0]
    for k in range(n - 3, -1, -1):
        rows[k, 3] = (rows[k, 3] - rows[k, 1] * rows[k + 1, 3] - rows[k, 2] * rows[k + 2, 3]) / rows[k, 0]
