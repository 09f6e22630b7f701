"""The initial draped state: static equilibrium of the chain between its anchors, eq. (43).

With every velocity and acceleration zero, eq. (43) says each free lumped mass balances its weight against
the tensions of its two elements. Anchors (the rocket's tow point, the supporting bars on their rails, the
fixing point) are given; the spans between consecutive anchors are solved

1. span by span, exactly, for a discrete elastic chain (shooting on the two unknowns H, V0: the horizontal
   tension is constant along a span and the vertical tension grows by each node's weight), started from the
   inextensible continuous catenary, then
2. all together by Newton's method on the force residual with the analytic tangent stiffness — the paper's
   method — whose final residual is reported.

Statics uses the loading branch of each law: linear, tension-only T = EA·ε (the paper's eqs. 39/41 while
stretching).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg


class StaticsError(RuntimeError):
    """The draped state could not be found; the message names the span or node."""


@dataclass(frozen=True)
class StaticSolution:
    position: np.ndarray  # (n, 2)
    tension: np.ndarray  # (n - 1,)
    residual_N: float  # largest force imbalance on a free node
    newton_iterations: int


def catenary_parameter(span: float, rise: float, length: float) -> float:
    """a of the inextensible catenary y = a·cosh(x/a) through two points ``span`` apart horizontally and
    ``rise`` apart vertically, of arc ``length``: sqrt(L² − h²) = 2a·sinh(s/2a)."""
    target = math.sqrt(length**2 - rise**2)

    def gap(a: float) -> float:
        return 2.0 * a * math.sinh(span / (2.0 * a)) - target

    lo = span / 1400.0  # sinh overflows below this
    hi = span
    while gap(hi) > 0:
        hi *= 2.0
    return scipy.optimize.brentq(gap, lo, hi, xtol=1e-14 * span, maxiter=400)


def shoot_span(start, masses, rest_lengths, stiffness, gravity, horizontal, vertical0):
    """Node positions of a discrete elastic chain leaving ``start`` with end tension (H, V0) in its first
    segment (eq. 43 node by node: V grows by each interior node's weight)."""
    n_seg = rest_lengths.size
    vertical = vertical0 + gravity * np.concatenate(([0.0], np.cumsum(masses)))[:n_seg]
    magnitude = np.hypot(horizontal, vertical)
    length = rest_lengths * (1.0 + magnitude / stiffness)
    steps = np.column_stack((horizontal * length / magnitude, vertical * length / magnitude))
    return start + np.vstack((np.zeros(2), np.cumsum(steps, axis=0))), magnitude


def solve_span(start, end, masses, rest_lengths, stiffness, gravity):
    """Exact discrete elastic chain between two anchors; returns interior positions (m, 2)."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    sign = 1.0 if end[0] >= start[0] else -1.0  # solve with the span running towards +x
    span, rise = abs(end[0] - start[0]), end[1] - start[1]
    total = rest_lengths.sum()
    chord = math.hypot(span, rise)
    weight = gravity * masses.sum()
    if gravity == 0.0 or weight == 0.0 or span < 1e-9 * total:
        # no weight or a vertical span: a straight line, stretched if needed
        fractions = np.concatenate(([0.0], np.cumsum(rest_lengths))) / total
        return (start + np.outer(fractions, end - start))[1:-1]
    per_length = weight / total
    if chord < total * (1.0 - 1e-9):
        a = catenary_parameter(span, rise, total)
        x_low = span / 2.0 - a * math.asinh(rise / (2.0 * a * math.sinh(span / (2.0 * a))))
        h_guess = per_length * a
        v_guess = h_guess * math.sinh(-x_low / a)
    else:  # taut: the chord stretches the line
        strain = max(chord / total - 1.0, 1e-6)
        h_guess = float(stiffness.min()) * strain * span / chord
        v_guess = h_guess * rise / span - weight / 2.0
    scale = max(h_guess, weight, 1e-12)
    local_start = np.array([0.0, 0.0])
    local_end = np.array([span, rise])

    def residual(z):
        points, _ = shoot_span(local_start, masses, rest_lengths, stiffness, gravity, z[0] * scale, z[1] * scale)
        return (points[-1] - local_end) / chord

    # the continuous catenary is a good guess for fine meshes; coarse deep spans may need a nearby one
    for factor in (1.0, 0.7, 1.4, 0.5, 2.0, 0.3, 3.0):
        guess = [factor * h_guess / scale, v_guess / scale]
        root = scipy.optimize.root(residual, guess, method="hybr", tol=1e-14)
        if np.max(np.abs(root.fun)) < 1e-10:
            break
    else:
        # no all-taut solution: part of the span hangs slack (a short V span folds onto one anchor)
        return _hang_with_slack(start, end, masses, rest_lengths, gravity)
    points, _ = shoot_span(local_start, masses, rest_lengths, stiffness, gravity, root.x[0] * scale, root.x[1] * scale)
    interior = points[1:-1].copy()
    interior[:, 0] = start[0] + sign * interior[:, 0]
    interior[:, 1] += start[1]
    return interior


def _hang_with_slack(start, end, masses, rest_lengths, gravity):
    """Inextensible equilibrium of a span that may have slack segments: the lowest potential energy with
    every segment at most its rest length (Newton's method then adds the elastic stretch)."""
    fractions = np.concatenate(([0.0], np.cumsum(rest_lengths))) / rest_lengths.sum()
    guess = (start + np.outer(fractions, end - start))[1:-1]

    def chain(z):
        return np.vstack((start, z.reshape(-1, 2), end))

    def reach(z):
        d = np.diff(chain(z), axis=0)
        return rest_lengths**2 - np.sum(d * d, axis=1)

    solution = scipy.optimize.minimize(
        lambda z: gravity * float(masses @ z[1::2]), guess.ravel(), method="SLSQP",
        constraints=[{"type": "ineq", "fun": reach}], options={"maxiter": 500, "ftol": 1e-12},
    )
    if not solution.success:
        raise StaticsError(
            f"the span from {np.round(start, 4).tolist()} to {np.round(end, 4).tolist()} ({rest_lengths.size} "
            f"segments, {rest_lengths.sum():.3g} m of line) has no draped state the solver could find: "
            f"{solution.message}. A deep span on few segments is the usual cause: use a finer mesh "
            "(mesh.segment_length_m)."
        )
    return solution.x.reshape(-1, 2)


def element_forces(position, rest_lengths, stiffness):
    """Tension, unit vector and length of each element of a chain (element k joins nodes k, k+1)."""
    d = np.diff(position, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    unit = np.divide(d, length[:, None], out=np.zeros_like(d), where=length[:, None] > 0)
    tension = np.where(length > rest_lengths, stiffness * (length - rest_lengths) / rest_lengths, 0.0)
    return tension, unit, length


def force_residual(position, masses, rest_lengths, stiffness, gravity, ground=0.0):
    """Net static force on every node: tensions plus weight (eq. 43 with q̇ = q̈ = 0), plus the ground's
    penalty support m·ω_g²·(−y) below y = 0 when ``ground`` = ω_g² > 0."""
    tension, unit, _ = element_forces(position, rest_lengths, stiffness)
    force = np.zeros_like(position)
    force[:, 1] -= masses * gravity
    if ground > 0:
        force[:, 1] += masses * ground * np.maximum(-position[:, 1], 0.0)
    pull = tension[:, None] * unit
    force[:-1] += pull
    force[1:] -= pull
    return force


def newton(position, masses, rest_lengths, stiffness, gravity, anchored, tol_N, ground=0.0, max_iterations=50):
    """Newton's method on the free nodes' force residual, with a backtracking line search."""
    free = np.flatnonzero(~anchored)
    index = -np.ones(position.shape[0], dtype=int)
    index[free] = np.arange(free.size)
    x = position.copy()

    def residual_norm(p):
        return np.max(np.abs(force_residual(p, masses, rest_lengths, stiffness, gravity, ground)[free]), initial=0.0)

    for iteration in range(max_iterations + 1):
        force = force_residual(x, masses, rest_lengths, stiffness, gravity, ground)
        norm = np.max(np.abs(force[free]), initial=0.0)
        if norm <= tol_N or free.size == 0:
            return x, norm, iteration
        jac = _stiffness_matrix(x, rest_lengths, stiffness, index, free.size)
        if ground > 0:
            contact = np.zeros(2 * free.size)
            contact[1::2] = masses[free] * ground * (x[free, 1] < 0)
            jac = (jac + scipy.sparse.diags(contact)).tocsc()
        step = scipy.sparse.linalg.spsolve(jac, force[free].ravel()).reshape(-1, 2)
        if not np.all(np.isfinite(step)):
            break
        alpha = 1.0
        while alpha > 1e-4:
            trial = x.copy()
            trial[free] += alpha * step
            if residual_norm(trial) < norm:
                break
            alpha *= 0.5
        x = trial
    residual = force_residual(x, masses, rest_lengths, stiffness, gravity, ground)[free]
    worst = free[np.argmax(np.abs(residual).max(axis=1))]
    raise StaticsError(
        f"Newton's method did not converge in {max_iterations} iterations: residual {norm:.3g} N "
        f"(tolerance {tol_N:.3g} N), worst at node {worst}"
    )


def _stiffness_matrix(position, rest_lengths, stiffness, index, n_free):
    """K = −∂F/∂x over the free nodes; taut element: (T/l)(I − uuᵀ) + (EA/l0)uuᵀ, slack: 0."""
    tension, unit, length = element_forces(position, rest_lengths, stiffness)
    taut = length > rest_lengths
    rows, cols, vals = [], [], []
    for e in np.flatnonzero(taut):
        u = unit[e]
        k = (tension[e] / length[e]) * (np.eye(2) - np.outer(u, u)) + (stiffness[e] / rest_lengths[e]) * np.outer(u, u)
        for a, b, sign in ((e, e, 1.0), (e + 1, e + 1, 1.0), (e, e + 1, -1.0), (e + 1, e, -1.0)):
            ia, ib = index[a], index[b]
            if ia < 0 or ib < 0:
                continue
            for r in range(2):
                for c in range(2):
                    rows.append(2 * ia + r)
                    cols.append(2 * ib + c)
                    vals.append(sign * k[r, c])
    n = 2 * n_free
    matrix = scipy.sparse.csc_matrix((vals, (rows, cols)), shape=(n, n))
    # a node between two slack elements has no stiffness at all: keep it where it is
    diag = np.asarray(abs(matrix).sum(axis=1)).ravel()
    floor = scipy.sparse.diags(np.where(diag == 0.0, 1.0, 0.0))
    return (matrix + floor).tocsc()


def _solve_spans(position, masses, rest_lengths, stiffness, gravity, anchored):
    anchors = np.flatnonzero(anchored)
    for a, b in zip(anchors[:-1], anchors[1:]):
        if b - a >= 2:
            position[a + 1 : b] = solve_span(
                position[a], position[b], masses[a + 1 : b], rest_lengths[a:b], stiffness[a:b], gravity
            )


def solve_draped_state(position, masses, rest_lengths, stiffness, gravity, anchored, tol_N=None, ground=0.0):
    """Static equilibrium of a chain whose ``anchored`` nodes are given: shooting per span, then Newton.

    With ``ground`` = ω_g² > 0, line that would hang below y = 0 lies on the ground instead: those nodes are
    put on it, where static friction holds them, the spans above are solved again, and Newton's method
    balances the rest with the ground's penalty support included."""
    position = np.asarray(position, float).copy()
    anchors = np.flatnonzero(anchored)
    if anchors.size < 2 or anchors[0] != 0 or anchors[-1] != position.shape[0] - 1:
        raise StaticsError("the draped state needs both end nodes of the chain anchored")
    _solve_spans(position, masses, rest_lengths, stiffness, gravity, anchored)
    held = anchored.copy()
    if ground > 0:
        lying = ~anchored & (position[:, 1] < 0.0)
        position[lying, 1] = 0.0
        held |= lying
        _solve_spans(position, masses, rest_lengths, stiffness, gravity, held)
    if tol_N is None:
        tol_N = 1e-9 * max(gravity * masses.sum(), 1.0)
    solved, residual, iterations = newton(position, masses, rest_lengths, stiffness, gravity, held, tol_N, ground)
    tension, _, _ = element_forces(solved, rest_lengths, stiffness)
    return StaticSolution(solved, tension, float(residual), iterations)
