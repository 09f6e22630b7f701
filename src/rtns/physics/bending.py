"""Bending at the joints of a line: a rotational spring and dashpot on the turning angle between segments.

A lumped-mass line without bending stiffness has an ill-posed slack limit: a zig-zag at the scale of one
segment costs no energy and nothing damps it, so how a slack wire rope re-snatches depends on the mesh
(docs/modelling-log.md, fourth and sixth sessions). A real wire rope resists bending with its wires' own
stiffness (EI_min = E·Σ π d_w⁴/64 when the wires slip, up to the solid section's when friction locks them)
and loses energy in bending to the friction between its wires (Papailiou 1997: loss factors 0.1–0.3).

At the joint at node i, between the segments a (node i−1 to i) and b (node i to i+1), a moment

    M = k_j·φ + c_j·φ̇,   k_j = EI/l̄,   c_j = c_b/l̄,

acts on the turning angle φ = θ_b − θ_a (l̄ the mean rest length of the two segments: the discrete
curvature is φ/l̄); it does the work M·dφ, so the nodes take the forces F = −M·∂φ/∂x,

    ∂φ/∂x_{i−1} = n_a/l_a,   ∂φ/∂x_{i+1} = n_b/l_b,   ∂φ/∂x_i = −n_a/l_a − n_b/l_b,

with n the segments' unit normals (tangents turned +90°): the three forces sum to zero and their moment is M
(momentum and angular momentum conserved). The fastest mode it adds is the zig-zag, ω² = 16·EI/(μ·l⁴) for
the spring (rtns.core.stepping bounds it: the spring is explicit) and a decay rate 16·c_b/(μ·l⁴) for the
dashpot, which grows as l⁻⁴ and would make a fine mesh's explicit step collapse: the dashpots are integrated
implicitly instead, by backward Euler after each step (rtns.core.damping.relax_joints), from the gradient
:func:`joint_gradient`.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def joint_gradient(rest_a, rest_b, ax, ay, bx, by):
    """∂φ/∂x at nodes i − 1 and i + 1 (node i takes minus their sum) of the joint between segments
    a = (ax, ay) and b = (bx, by) (their chords, node i − 1 to i and i to i + 1): n_a/l_a and n_b/l_b, so that
    φ̇ = ∂φ/∂x · v. The lengths are guarded at half the rest length, so that a segment nearly folded onto
    itself does not make the force blow up; a segment of no length gives none."""
    la = np.sqrt(ax * ax + ay * ay)
    lb = np.sqrt(bx * bx + by * by)
    if la <= 1e-9 * rest_a or lb <= 1e-9 * rest_b:
        return 0.0, 0.0, 0.0, 0.0
    ga = 1.0 / (la * max(la, 0.5 * rest_a))
    gb = 1.0 / (lb * max(lb, 0.5 * rest_b))
    return -ay * ga, ax * ga, -by * gb, bx * gb


@njit(cache=True, inline="always")
def joint_force(stiffness, rest_a, rest_b, ax, ay, bx, by):
    """The spring of the joint between segments a and b (as :func:`joint_gradient`): the forces −k·φ·∂φ/∂x on
    nodes i − 1 and i + 1 (node i takes minus their sum) and the moment k·φ."""
    g0x, g0y, g2x, g2y = joint_gradient(rest_a, rest_b, ax, ay, bx, by)
    moment = stiffness * np.arctan2(ax * by - ay * bx, ax * bx + ay * by)
    return -moment * g0x, -moment * g0y, -moment * g2x, -moment * g2y, moment


def stored_energy(joint_stiffness, rest_length, pos) -> float:
    """Σ ½·k_j·φ_j² (J) over the joints of a state, ``pos`` (n, 2); a joint next to a segment of no length
    (the stowed line) holds none, as :func:`joint_force` gives it no force."""
    chord = np.diff(pos, axis=0)
    a, b = chord[:-1], chord[1:]
    length = np.hypot(chord[:, 0], chord[:, 1])
    open_ = (length[:-1] > 1e-9 * rest_length[:-1]) & (length[1:] > 1e-9 * rest_length[1:])
    phi = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])
    return float(0.5 * np.sum(np.where(open_, joint_stiffness[1:-1] * phi**2, 0.0)))
