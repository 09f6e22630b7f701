"""Equations of motion: the contracted multibody equations (eq. 35) of the rocket and the lumped masses.

State vector y = [q, q̇] with q = [θ0, x0, y0, x_0, y_0, …, x_{n-1}, y_{n-1}]: the rocket's pitch and centroid,
then every node of the chain (node 0 is the tow point P; while it is attached its entries are carried along
but its position always follows from the rocket, eq. 10). Plain float arrays only.

The rocket block (eq. 35, with the sign of the last term corrected, see MODEL_NOTES.md):
    (Cqiᵀ M_d Cqi + M_i) q̈_i = F_i + Cqiᵀ (F_d − M_d β)
with q_i = (θ0, x0, y0), Cqi = [[l0 sin θ0, 1, 0], [−l0 cos θ0, 0, 1]], β = θ̇0² l0 [cos θ0, sin θ0] (eq. 27),
F_d the force on P (tension of element 1 plus its weight) and F_i = (M0, thrust + weight of the rocket + the
aerodynamic and ground forces on it). With a bridle the first lumped mass is free, M_d = 0 and F_d is the
strap's pull on the tail. On the launch rail the rocket keeps its pitch and moves along the rail only.
Every other node is diagonal: ẍ = F / m.

Stowed nodes wait at the container mouth. The element from the last free node to the first stowed one pays
the line out: it holds the free node back by the holding force plus λ·v_p² (v_p: speed away from the
mouth), the momentum flux into the paid-out material (rtns.core.integrators releases the stowed node).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from rtns.core.kinds import ATTACHED, FREE, STOWED
from rtns.physics.aerodynamics import line_drag, quadratic_drag, rocket_aerodynamics, wind_at
from rtns.physics.bending import joint_force
from rtns.physics.ground import ground_force
from rtns.physics.tension import tension
from rtns.physics.thrust import thrust_at

ROCKET_DOF = 3

# LLVM's fast-math without the no-NaN/no-infinity assumptions, so that a blow-up still propagates NaN to the
# integrator's check; halves the cost of the element loop (results change only at round-off)
FAST_MATH = {"nsz", "arcp", "contract", "afn", "reassoc"}

# The kernels of a step allocate nothing and are compiled without numba's runtime (its `_nrt` flag), whose
# reference counting would take two atomic operations per array at every call, the model alone passing about
# twenty: 19 % of a flight (docs/modelling-log.md, fourteenth session). A kernel that allocated would not compile.
WITHOUT_RUNTIME = {"_nrt": False}

# the `latches` array: conditions that hold from the start until an event ends them for good
# (rtns.core.integrators): the rocket on its launch rail; the stowed line stuck in the container, its pile's
# friction holding the line that hangs out of the mouth like an anchor, until the pull exceeds the holding
# force and the line breaks away into payout
RAIL_LATCH, MOUTH_LATCH = 0, 1
N_LATCHES = 2

# power terms written by `derivatives`, integrated by the integrator into the energy account (W)
(P_THRUST, P_ELASTIC, P_DAMPING, P_AERO, P_GROUND, P_PAYOUT) = range(6)
N_POWER = 6
POWER_NAMES = ("thrust", "element", "damping", "aerodynamics", "ground", "payout")

# Named parts of the Model (numba keeps the names of nested named tuples)
Ground = namedtuple("Ground", ["on", "omega2", "damping_rate", "friction", "slip_speed"])  # 1/s², 1/s, -, m/s
Rail = namedtuple("Rail", ["length", "x0", "y0", "angle"])  # m, m, m, rad; length 0: none
Bridle = namedtuple("Bridle", ["length", "stiffness", "damping"])  # m, N/m, N·s/m; length 0: rigid tow
Mouth = namedtuple("Mouth", ["x", "y", "holding_force", "tie_length", "slip_speed"])  # m, m, N, m, m/s

# Constant model data for the kernels; arrays are read-only by convention.
Model = namedtuple(
    "Model",
    [
        "node_mass",  # (n,) kg
        "node_drag_area",  # (n,) m²: C_d·A of a point (supporting bar)
        "rest_length",  # (n-1,) m
        "axial_stiffness",  # (n-1,) N: EA
        "law_id",  # (n-1,) int
        "law_params",  # (n-1, k)
        "branch_stiffness",  # (n-1, K) N/m: k_j·EA/l0 of the viscoelastic branches (rtns.physics.tension)
        "branch_time",  # (n-1, K) s: their relaxation times τ_j
        "linear_density",  # (n-1,) kg/m, for the payout's λ·v²
        "entry_speed_fraction",  # (n,): a stowed node enters moving at this fraction of the line's speed
        "drag_normal_width",  # (n-1,) m: C_n·w
        "drag_tangential_width",  # (n-1,) m: C_t·w
        "gravity",  # m/s²
        "air_density",  # kg/m³
        "wind",  # (speed, reference height, exponent)
        "has_rocket",  # bool
        "rocket_mass",  # kg
        "rocket_inertia",  # kg m²
        "tail_distance",  # l0, m
        "nose_distance",  # m
        "rocket_aero",  # (S, d, C_A, C_Nα, x_cp, C_mq); S = 0: none
        "thrust_times",  # s
        "thrust_forces",  # N
        "ground",  # Ground: (on, ω², 2ζω, μ, v_reg)
        "rail",  # Rail
        "bridle",  # Bridle
        "mouth",  # Mouth (tie_length: the line out of it at t = 0)
        "viscoelastic",  # bool: any element has a branch (rtns.core.damping updates them after each step)
        "sub_stepped",  # (n-1,) bool: the element's elastic force is sub-stepped (rtns.core.integrators)
        "sub_stepped_nodes",  # (ascending) the nodes at either end of a sub-stepped element: all the fast forces move
        "sub_stepped_rate",  # (n-1,) 1/s: a sub-stepped element's fastest rate, its branches' stiffness included
        "sub_stepped_damped",  # (n-1,) bool: sub-stepped, and damped enough for its branches to take the sub-steps
        "slow_forces_extrapolated",  # bool: the fast nodes take the slow forces through the sub-steps, not as kicks
        "joint_stiffness",  # (n,) N·m: EI/l̄ of the bending spring at node i, between elements i-1 and i
        "joint_damping",  # (n,) N·m·s: c_b/l̄ of the bending dashpot there (rtns.physics.bending)
        "bending_springs",  # bool: any joint has a spring (explicit, in the kernels' forces)
        "bending_dashpots",  # bool: any joint has a dashpot (implicit, rtns.core.damping.relax_joints)
    ],
)


@njit(cache=True, inline="always")
def law_params(model, e):
    """Element e's law parameters as a tuple of scalars (what rtns.physics.tension's kernels take)."""
    row = model.law_params
    return (row[e, 0], row[e, 1], row[e, 2], row[e, 3])


@njit(cache=True, inline="always")
def leaves_mouth(kind, e):
    """Whether element e leaves the container mouth: its first node out of the pile, its second still in it."""
    return (kind[e + 1] == STOWED) & (kind[e] != STOWED)


@njit(cache=True, inline="always")
def sub_stepped_now(model, kind, e):
    """Whether element e takes Verlet's sub-steps (:func:`fast_accelerations`) now: it is sub-stepped and its
    second node is out of the pile (the element leaving the mouth, and the pile's own, are not)."""
    return model.sub_stepped[e] & (kind[e + 1] != STOWED)


@njit(cache=True, inline="always")
def hold_back(model, e, speed):
    """The payout's pull on the last free node (element e leaving the mouth, the line leaving at ``speed``):
    the pile's friction, regularised Coulomb H·min(1, v/v_slip) so that a line that stops is not pulled back
    in, plus λ·v², the momentum flux into the paid-out material."""
    v = max(speed, 0.0)
    return model.mouth.holding_force * min(1.0, v / model.mouth.slip_speed) + model.linear_density[e] * v * v


@njit(cache=True, **WITHOUT_RUNTIME)
def tail_point(q, qd, l0):
    """P = C − l0·n(θ0) and its velocity (eq. 10)."""
    c, s = np.cos(q[0]), np.sin(q[0])
    return q[1] - l0 * c, q[2] - l0 * s, qd[1] + l0 * s * qd[0], qd[2] - l0 * c * qd[0]


@njit(cache=True, inline="always")
def joint_bends(kind, i):
    """The bending joint at node i acts: node i and i + 1 are free, node i − 1 is not stowed (the joint at the
    element leaving the container mouth does not bend: the mouth turns the line)."""
    return (kind[i] == FREE) & (kind[i + 1] == FREE) & (kind[i - 1] != STOWED)


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def add_joint_spring(model, pos, vel, i, node_force):
    """The bending spring of the joint at node i (rtns.physics.bending) added to node_force; returns its power
    on the joint, k·φ·φ̇ (the dashpots are implicit: rtns.core.damping.relax_joints)."""
    f0x, f0y, f2x, f2y, _ = joint_force(
        model.joint_stiffness[i], model.rest_length[i - 1], model.rest_length[i],
        pos[i, 0] - pos[i - 1, 0], pos[i, 1] - pos[i - 1, 1], pos[i + 1, 0] - pos[i, 0], pos[i + 1, 1] - pos[i, 1])
    node_force[i - 1, 0] += f0x
    node_force[i - 1, 1] += f0y
    node_force[i + 1, 0] += f2x
    node_force[i + 1, 1] += f2y
    node_force[i, 0] -= f0x + f2x
    node_force[i, 1] -= f0y + f2y
    return (f0x * (vel[i, 0] - vel[i - 1, 0]) + f0y * (vel[i, 1] - vel[i - 1, 1])
            - f2x * (vel[i + 1, 0] - vel[i, 0]) - f2y * (vel[i + 1, 1] - vel[i, 1]))


@njit(cache=True, inline="always")
def power_booking(model, kind, latches, sub_step_work, e):
    """How element e's power is booked (:func:`book_element_power`): whether its pull is the payout's
    hold-back, the line running out of the mouth, and what Verlet's sub-steps integrate of it (0: nothing;
    1: the law's; 2: the branches' too, for an element sub-stepped now)."""
    return leaves_mouth(kind, e) & (latches[MOUTH_LATCH] == 0), sub_step_work[e] * sub_stepped_now(model, kind, e)


@njit(cache=True, inline="always")
def book_element_power(paying_out, summed, t, t_el, ldot, power):
    """An element's pull t, of which its law gives t_el, working at the elongation rate ldot, into the power
    terms (``paying_out`` and ``summed`` from :func:`power_booking`): the payout's hold-back, else the law's
    and the branches' share, less what the sub-steps integrate. Branch-free and without the model's arrays:
    inlined into an element loop, an early return or an array argument made numba count the references of
    every array it touched at every element, which took half of a flight's time."""
    booked = 0.0 if paying_out else 1.0
    power[P_PAYOUT] -= (1.0 - booked) * t * ldot
    power[P_ELASTIC] += (booked if summed == 0 else 0.0) * t_el * ldot
    power[P_DAMPING] -= (booked if summed < 2 else 0.0) * (t - t_el) * ldot


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def element_forces(model, pos, vel, kind, peak, branch, latches, sub_step_work, node_force, element_tension,
                   element_strain, power):
    """Tension (the law plus the sum of its viscoelastic branch forces ``branch``), payout and line drag of every
    element added to its nodes, then the bending springs, each node's weight, bar drag and ground contact
    (eqs. 40, 42). The power of the tension is left out where Verlet's sub-steps integrate the work
    (:func:`fast_accelerations`) of an element sub-stepped now: ``sub_step_work`` 1, its elastic force's;
    2, its branches' too (rtns.core.integrators.new_work)."""
    n = pos.shape[0]
    half_rho = 0.5 * model.air_density
    speed, href, alpha = model.wind
    ground_on, g_k, g_c, g_mu, g_slip = model.ground
    for i in range(n):
        node_force[i, 0] = 0.0
        node_force[i, 1] = -model.node_mass[i] * model.gravity
    for e in range(n - 1):
        if kind[e] == STOWED and kind[e + 1] == STOWED:  # both in the pile, at the mouth: folded, no force
            element_strain[e] = -1.0
            element_tension[e] = 0.0
            continue
        dx = pos[e + 1, 0] - pos[e, 0]
        dy = pos[e + 1, 1] - pos[e, 1]
        length = np.sqrt(dx * dx + dy * dy)
        l0 = model.rest_length[e]
        inverse_l0 = 1.0 / l0
        strain = (length - l0) * inverse_l0
        element_strain[e] = strain
        if length <= 1e-9 * l0:  # folded onto itself: no direction, no force
            element_tension[e] = 0.0
            continue
        inverse_length = 1.0 / length
        ux, uy = dx * inverse_length, dy * inverse_length
        dvx, dvy = vel[e + 1, 0] - vel[e, 0], vel[e + 1, 1] - vel[e, 1]
        ldot = dvx * ux + dvy * uy
        leaving = leaves_mouth(kind, e)
        if leaving and latches[MOUTH_LATCH] == 0:
            # payout through the mouth: only the hold-back acts, the holding force plus λ·v_p², with v_p the
            # free node's speed away from the mouth (the stowed node is at rest). Within a step the free node
            # may overshoot the rest length before the node enters; that stretch is not the rope's.
            t = t_el = hold_back(model, e, ldot)
        else:
            params = law_params(model, e)
            ea = model.axial_stiffness[e]
            if leaving:
                # stuck in the container: the line out of the mouth tied to the pile, whose friction holds at
                # most the holding force
                tie = model.mouth.tie_length
                t_el = min(tension(model.law_id[e], params, ea, (length - tie) / tie, ldot / tie, 0.0),
                           model.mouth.holding_force)
            else:
                t_el = tension(model.law_id[e], params, ea, strain, ldot * inverse_l0, peak[e])
            t = t_el
            if strain > 0.0:
                t = max(0.0, t_el + branch[e])
        paying_out, summed = power_booking(model, kind, latches, sub_step_work, e)
        book_element_power(paying_out, summed, t, t_el, ldot, power)
        element_tension[e] = t
        node_force[e, 0] += t * ux
        node_force[e, 1] += t * uy
        node_force[e + 1, 0] -= t * ux
        node_force[e + 1, 1] -= t * uy
        if half_rho > 0.0:
            mvx, mvy = 0.5 * (vel[e, 0] + vel[e + 1, 0]), 0.5 * (vel[e, 1] + vel[e + 1, 1])
            rvx = mvx - wind_at(0.5 * (pos[e, 1] + pos[e + 1, 1]), speed, href, alpha)
            fx, fy = line_drag(ux, uy, length, rvx, mvy, half_rho, model.drag_normal_width[e],
                               model.drag_tangential_width[e])
            node_force[e, 0] += 0.5 * fx
            node_force[e, 1] += 0.5 * fy
            node_force[e + 1, 0] += 0.5 * fx
            node_force[e + 1, 1] += 0.5 * fy
            power[P_AERO] += fx * mvx + fy * mvy
    if model.bending_springs:
        for i in range(1, n - 1):
            if model.joint_stiffness[i] > 0.0 and joint_bends(kind, i):
                power[P_ELASTIC] += add_joint_spring(model, pos, vel, i, node_force)
    for i in range(n):
        if kind[i] != FREE:
            continue
        if half_rho > 0.0 and model.node_drag_area[i] > 0.0:
            rvx = vel[i, 0] - wind_at(pos[i, 1], speed, href, alpha)
            fx, fy = quadratic_drag(half_rho * model.node_drag_area[i], rvx, vel[i, 1])
            node_force[i, 0] += fx
            node_force[i, 1] += fy
            power[P_AERO] += fx * vel[i, 0] + fy * vel[i, 1]
        if ground_on > 0.0 and pos[i, 1] < 0.0:
            fx, fy = ground_force(pos[i, 1], vel[i, 0], vel[i, 1], model.node_mass[i], g_k, g_c, g_mu, g_slip)
            node_force[i, 0] += fx
            node_force[i, 1] += fy
            power[P_GROUND] += fx * vel[i, 0] + fy * vel[i, 1]


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def fast_accelerations(model, elements, y, kind, peak, branch, parts, lengths, decay, gain, inverse_mass,
                       in_sub_steps, last_tension, work, advance, out, joint_force_work, tension_sum, weight):
    """The accelerations of the free nodes from the forces of the sub-stepped elements alone (their law on the
    element's strain, and where ``in_sub_steps`` says so their viscoelastic branches; not the element
    leaving the container mouth) and from the bending springs between two of them, into out[ndof:]; zero
    elsewhere. ``elements`` lists the sub-stepped elements (ascending): only they and their nodes are visited,
    and only the step's first call (not ``advance``) clears all of ``out``. Adds weight × each of those
    elements' tension to ``tension_sum`` (n − 1,). ``inverse_mass`` (n,) is 1/m of every node;
    ``joint_force_work`` is an (n, 2) work array.

    With ``advance`` (every call but the step's first), the branches ``parts`` (n − 1, K; ``branch`` their
    sums) of the elements in_sub_steps take
    the exact solution of dT_j/dt = k_j·dl/dt − T_j/τ_j for the element's elongation Δl since the last call,
    spread evenly over the sub-step h: T_j ← decay·T_j + gain·Δl, with decay = e^(−h/τ_j) and
    gain = k_j·τ_j·(1 − decay)/h. A slack element's branches carry nothing and are reset, as in
    rtns.core.damping. Every sub-stepped element's elastic work, ½·(T + T_last)·Δl, and that of the branches
    in_sub_steps accumulate in ``work`` (elastic, branches) instead of the step's power terms: their forces
    ring within a step, which samples at its ends would alias. So does, with model.slow_forces_extrapolated,
    the work of the other branches' pull, held at its value at the step's start (the first call). ``lengths``
    and ``last_tension`` (n − 1, 2) keep each element's length and (elastic, branch) tension for the next
    call."""
    ndof = y.size // 2
    if advance:
        for e in elements:
            for k in range(ndof + ROCKET_DOF + 2 * e, ndof + ROCKET_DOF + 2 * e + 4):
                out[k] = 0.0
    else:
        for k in range(ndof, y.size):
            out[k] = 0.0
    n = model.node_mass.size
    elastic_work, branch_work = 0.0, 0.0
    for e in elements:
        if not sub_stepped_now(model, kind, e):
            continue
        a, b = ROCKET_DOF + 2 * e, ROCKET_DOF + 2 * (e + 1)
        dx, dy = y[b] - y[a], y[b + 1] - y[a + 1]
        length = np.sqrt(dx * dx + dy * dy)
        l0 = model.rest_length[e]
        elongation = length - lengths[e]
        lengths[e] = length
        inside = in_sub_steps[e]
        t_el, t = 0.0, 0.0
        if length <= l0:
            if inside:
                branch[e] = 0.0
                parts[e, :] = 0.0
        else:
            if advance and inside:
                total = 0.0
                for j in range(parts.shape[1]):
                    parts[e, j] = decay[e, j] * parts[e, j] + gain[e, j] * elongation
                    total += parts[e, j]
                branch[e] = total
            inverse_length, inverse_l0 = 1.0 / length, 1.0 / l0
            ldot = ((y[ndof + b] - y[ndof + a]) * dx + (y[ndof + b + 1] - y[ndof + a + 1]) * dy) * inverse_length
            t_el = tension(model.law_id[e], law_params(model, e), model.axial_stiffness[e], (length - l0) * inverse_l0,
                           ldot * inverse_l0, peak[e])
            t = max(0.0, t_el + branch[e]) if inside else t_el
            tension_sum[e] += weight * t
            fx, fy = t * dx * inverse_length, t * dy * inverse_length
            if kind[e] == FREE:
                out[ndof + a] += fx * inverse_mass[e]
                out[ndof + a + 1] += fy * inverse_mass[e]
            if kind[e + 1] == FREE:
                out[ndof + b] -= fx * inverse_mass[e + 1]
                out[ndof + b + 1] -= fy * inverse_mass[e + 1]
        if advance:
            elastic_work += 0.5 * (t_el + last_tension[e, 0]) * elongation
            if inside:
                branch_work += 0.5 * (t - t_el + last_tension[e, 1]) * elongation
            elif model.slow_forces_extrapolated:  # the branches' pull, held through the step with the slow forces
                branch_work += last_tension[e, 1] * elongation
        last_tension[e, 0] = t_el
        if inside:
            last_tension[e, 1] = t - t_el
        elif not advance:
            last_tension[e, 1] = max(0.0, t_el + branch[e]) - t_el if length > l0 else 0.0
    work[0] += elastic_work
    work[1] += branch_work
    if model.bending_springs:
        pos, vel = y[ROCKET_DOF:ndof].reshape(n, 2), y[ndof + ROCKET_DOF:].reshape(n, 2)
        joint_force_work[:, :] = 0.0
        for i in range(1, n - 1):
            if model.sub_stepped[i - 1] and model.sub_stepped[i] and model.joint_stiffness[i] > 0.0 \
                    and joint_bends(kind, i):
                add_joint_spring(model, pos, vel, i, joint_force_work)
        for i in range(n):
            if kind[i] == FREE:
                out[ndof + ROCKET_DOF + 2 * i] += joint_force_work[i, 0] * inverse_mass[i]
                out[ndof + ROCKET_DOF + 2 * i + 1] += joint_force_work[i, 1] * inverse_mass[i]


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def rocket_loads(model, t, q, qd, power):
    """Forces on the rocket other than the tow: thrust (eq. 36), weight, aerodynamics, ground contact at the
    nose and the tail. Returns (fx, fy, moment about the centroid)."""
    theta, omega = q[0], qd[0]
    c, s = np.cos(theta), np.sin(theta)
    thrust = thrust_at(t, model.thrust_times, model.thrust_forces)
    fx = thrust * c
    fy = thrust * s - model.rocket_mass * model.gravity
    moment = 0.0
    power[P_THRUST] += thrust * (qd[1] * c + qd[2] * s)
    area, diameter, c_axial, c_normal, x_cp, c_mq = model.rocket_aero
    if area > 0.0 and model.air_density > 0.0:
        speed, href, alpha = model.wind
        ax, ay, am = rocket_aerodynamics(theta, omega, qd[1], qd[2], wind_at(q[2], speed, href, alpha),
                                         0.5 * model.air_density, area, diameter, c_axial, c_normal, x_cp, c_mq)
        fx += ax
        fy += ay
        moment += am
        power[P_AERO] += ax * qd[1] + ay * qd[2] + am * omega
    ground_on, g_k, g_c, g_mu, g_slip = model.ground
    if ground_on > 0.0:
        for arm in (model.nose_distance, -model.tail_distance):
            py = q[2] + arm * s
            if py < 0.0:
                vx, vy = qd[1] - arm * s * omega, qd[2] + arm * c * omega
                gx, gy = ground_force(py, vx, vy, 0.5 * model.rocket_mass, g_k, g_c, g_mu, g_slip)
                fx += gx
                fy += gy
                moment += arm * c * gy - arm * s * gx
                power[P_GROUND] += gx * vx + gy * vy
    return fx, fy, moment


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def rocket_accelerations(model, q, qd, fx, fy, moment, tail_fx, tail_fy, md, on_rail, out):
    """Solve the 3×3 rocket block of eq. (35) for (θ̈0, ẍ0, ÿ0); on the rail, the motion along it."""
    theta, omega = q[0], qd[0]
    c, s = np.cos(theta), np.sin(theta)
    l0 = model.tail_distance
    m0 = model.rocket_mass
    # F_d − M_d β
    fdx = tail_fx - md * omega * omega * l0 * c
    fdy = tail_fy - md * omega * omega * l0 * s
    if on_rail:
        # pitch held, motion along the rail only; the rail stops the rocket sliding back off its start
        rc, rs = np.cos(model.rail.angle), np.sin(model.rail.angle)
        along = ((fx + fdx) * rc + (fy + fdy) * rs) / (m0 + md)
        travelled = (q[1] - model.rail.x0) * rc + (q[2] - model.rail.y0) * rs
        if travelled <= 0.0 and along < 0.0 and qd[1] * rc + qd[2] * rs <= 0.0:
            along = 0.0
        out[0] = 0.0
        out[1] = along * rc
        out[2] = along * rs
        return
    # right-hand side F_i + Cqiᵀ (F_d − M_d β); the tow's moment enters through Cqiᵀ
    b0 = moment + l0 * s * fdx - l0 * c * fdy
    b1 = fx + fdx
    b2 = fy + fdy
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


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def bridle_pull(model, tail_x, tail_y, tail_vx, tail_vy, pos, vel, power):
    """Tension-only spring-damper strap from the tail to node 0; returns its pull on the tail (fx, fy)."""
    length0, stiffness, damping = model.bridle
    dx, dy = pos[0, 0] - tail_x, pos[0, 1] - tail_y
    length = np.sqrt(dx * dx + dy * dy)
    if length <= length0:
        return 0.0, 0.0
    ux, uy = dx / length, dy / length
    ldot = (vel[0, 0] - tail_vx) * ux + (vel[0, 1] - tail_vy) * uy
    t_el = stiffness * (length - length0)
    t = max(0.0, t_el + damping * ldot)
    power[P_ELASTIC] += t_el * ldot
    power[P_DAMPING] -= (t - t_el) * ldot
    return t * ux, t * uy


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def derivatives(model, t, y, kind, peak, branch, latches, sub_step_work, dy, pos, vel, node_force, tension_out,
                strain_out, power):
    """dy/dt for the whole system; fills the work arrays (node positions, forces, tensions, powers; the
    elements of ``sub_step_work`` as :func:`element_forces` says)."""
    ndof = y.size // 2
    n = pos.shape[0]
    q = y[:ndof]
    qd = y[ndof:]
    for k in range(power.size):
        power[k] = 0.0
    for i in range(n):
        pos[i, 0] = q[ROCKET_DOF + 2 * i]
        pos[i, 1] = q[ROCKET_DOF + 2 * i + 1]
        vel[i, 0] = qd[ROCKET_DOF + 2 * i]
        vel[i, 1] = qd[ROCKET_DOF + 2 * i + 1]
    if model.has_rocket:
        tx, ty, tvx, tvy = tail_point(q, qd, model.tail_distance)
        if kind[0] == ATTACHED:
            pos[0, 0], pos[0, 1], vel[0, 0], vel[0, 1] = tx, ty, tvx, tvy
    element_forces(model, pos, vel, kind, peak, branch, latches, sub_step_work, node_force, tension_out, strain_out,
                   power)
    for k in range(ndof):
        dy[k] = qd[k]
        dy[ndof + k] = 0.0
    if model.has_rocket:
        fx, fy, moment = rocket_loads(model, t, q, qd, power)
        if kind[0] == ATTACHED:
            tail_fx, tail_fy, md = node_force[0, 0], node_force[0, 1], model.node_mass[0]
        else:
            tail_fx, tail_fy = bridle_pull(model, tx, ty, tvx, tvy, pos, vel, power)
            node_force[0, 0] -= tail_fx
            node_force[0, 1] -= tail_fy
            md = 0.0
        rocket_accelerations(model, q, qd, fx, fy, moment, tail_fx, tail_fy, md, latches[RAIL_LATCH] != 0,
                             dy[ndof : ndof + ROCKET_DOF])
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
