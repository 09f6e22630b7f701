"""Fixed-step time integration with the per-step rules: blow-up checks, the release of held bars, the line's
break-away from the container, payout of stowed nodes, leaving the launch rail, running extremes, landing and
rest detection, output sampling and the energy integrals. Plain arrays only.

One-step schemes, each one function over the same work arrays: classical RK4 (the paper's, Section 4) and
symplectic (semi-implicit) Euler; after either, the viscoelastic branches (rtns.core.damping). The time loop
runs in chunks so that the Python side can show progress; every piece of state that must survive between
chunks lives in the arrays passed in.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from rtns.core.damping import branch_relaxation, relax_branches, relax_joints
from rtns.core.equations import (
    FAST_MATH, MOUTH_LATCH, N_POWER, P_DAMPING, P_ELASTIC, RAIL_LATCH, ROCKET_DOF, WITHOUT_RUNTIME,
    book_element_power, derivatives, fast_accelerations, hold_back, law_params, leaves_mouth, power_booking,
    sub_stepped_now, tail_point,
)
from rtns.core.kinds import ATTACHED, FREE, HELD
from rtns.physics.tension import energy_at_peak, loading_strain, tension

RK4 = 0
SYMPLECTIC_EULER = 1
VERLET = 2
INTEGRATORS = {"rk4": RK4, "symplectic_euler": SYMPLECTIC_EULER, "verlet": VERLET}

# status codes returned in status[0]
RUNNING = 0
LANDED = 1
NON_FINITE = 2
RUNAWAY_STRAIN = 3
AT_REST = 4

# a sub-stepped element's viscoelastic branches advance with Verlet's sub-steps, exactly and at their own step,
# where its section is well damped (Model.sub_stepped_damped, rtns.simulation.SUB_STEPPED_BRANCHES_DAMPING_RATIO)
# and while the step stays below this many half periods of its fastest mode, ω_e·dt < π (the first resonance of
# impulse multiple time stepping); past it they advance once per step by backward Euler with the rest, whose
# L-stability takes out what the impulses pump into the modes the step cannot follow (rtns.simulation's
# resonance cap). Measured on tests/test_integrators.py's stiff-and-soft line, with the branches in the
# sub-steps: within 2e-4 of RK4 up to ω_e·dt = 1.2π at 1 % and 10 % damping, 9e-2 and 4e-3 off at 1.4π.
BRANCHES_SUB_STEPPED_BELOW = 1.0

# what ends a run besides t_end (settings[STOP_MODE])
STOP_AT_T_END, STOP_AT_LANDING, STOP_AT_REST = 0, 1, 2
# the `settings` array
(RELEASE_THRESHOLD, RELEASE_FRICTION, MAX_STRAIN, STOP_MODE, REST_SPEED, SUBSTEPS, VERLET_EVALUATIONS) = range(7)
# the `energy` array: integrated power terms (equations.POWER_NAMES), then the kinetic and potential energy
# given to stowed nodes as they enter the line, and the elastic energy of their pre-stretched elements
INJECTED, INJECTED_ELASTIC = N_POWER, N_POWER + 1
N_ENERGY = N_POWER + 2

# running extremes and event times, one float each in the `track` array
TRACK_FIELDS = (
    "max_speed", "max_speed_time", "max_vx", "max_vx_time", "max_vy", "max_vy_time",
    "max_tow_tension", "max_tow_tension_time", "apex", "apex_time", "apex_x",
    "retaining_taut_time", "landing_time", "landing_x", "previous_t", "previous_x", "previous_y",
    "rail_exit_time", "rest_time", "break_away_time", "first_contact_time", "first_contact_x", "previous_low",
)
(MAX_SPEED, MAX_SPEED_T, MAX_VX, MAX_VX_T, MAX_VY, MAX_VY_T, MAX_TOW, MAX_TOW_T, APEX, APEX_T, APEX_X,
 TAUT_T, LAND_T, LAND_X, PREV_T, PREV_X, PREV_Y, RAIL_T, REST_T, BREAK_T, CONTACT_T, CONTACT_X,
 PREV_LOW) = range(len(TRACK_FIELDS))


def new_track() -> np.ndarray:
    track = np.full(len(TRACK_FIELDS), np.nan)
    track[[MAX_SPEED, MAX_VX, MAX_VY, MAX_TOW, APEX]] = -np.inf
    return track


@njit(cache=True, **WITHOUT_RUNTIME)
def project_tow_point(model, y):
    """Put the attached node 0 back onto the rocket's tail (eq. 10) after a step."""
    ndof = y.size // 2
    x, yy, vx, vy = tail_point(y[:ndof], y[ndof:], model.tail_distance)
    y[ROCKET_DOF], y[ROCKET_DOF + 1] = x, yy
    y[ndof + ROCKET_DOF], y[ndof + ROCKET_DOF + 1] = vx, vy


@njit(cache=True, **WITHOUT_RUNTIME)
def pay_out(model, t, y, kind, peak, release_time, energy):
    """Release the first stowed node once the free line reaches it: when the last free node is so far from it
    that their element carries the hold-back that node feels (rtns.core.equations.hold_back), so that the
    force along the line is continuous through the release and plain line starts in balance instead of
    ringing the line with a jolt. It enters at its share of the line's speed away from the mouth
    (``model.entry_speed_fraction``: 1 for plain line; a supporting bar's belt share alone).

    The rule is checked at the steps, so the line reached the node up to a step before. Since then the last
    free node has moved on by the overshoot δ = d − l (d its distance to the mouth, l the loaded length) and
    the new node, had it left on time, by the fraction f of it: it is put f·δ out of the mouth, its element
    stretched by (1 − f)·δ beyond l, and its release time is t − δ/v. Put at l, as if it had left at the step,
    a bar (f ≈ 0) started its snatch up to a step late, an error of first order in the step that moved the
    flight by up to 1.5 ms under a 17 µm shift of the launcher (docs/modelling-log.md, twelfth session).
    Returns True if any entered."""
    ndof = y.size // 2
    entered = False
    for e in range(kind.size - 1):
        if not leaves_mouth(kind, e):
            continue
        a, b = ROCKET_DOF + 2 * e, ROCKET_DOF + 2 * (e + 1)
        wx, wy = y[a] - y[b], y[a + 1] - y[b + 1]
        d = np.sqrt(wx * wx + wy * wy)
        if d <= 0.0:
            continue
        wx, wy = wx / d, wy / d
        speed = max(0.0, y[ndof + a] * wx + y[ndof + a + 1] * wy)
        params = law_params(model, e)
        pull = hold_back(model, e, speed)
        strain = loading_strain(model.law_id[e], params, model.axial_stiffness[e], pull)
        length = model.rest_length[e] * (1.0 + strain)
        if d < length:
            continue
        fraction = model.entry_speed_fraction[e + 1]
        overshoot = d - length
        length += (1.0 - fraction) * overshoot
        strain += (1.0 - fraction) * overshoot / model.rest_length[e]
        mouth_y = y[b + 1]
        y[b] = y[a] - length * wx
        y[b + 1] = y[a + 1] - length * wy
        entry_speed = speed * fraction
        y[ndof + b] = entry_speed * wx
        y[ndof + b + 1] = entry_speed * wy
        peak[e] = max(peak[e], strain)
        m = model.node_mass[e + 1]
        energy[INJECTED] += 0.5 * m * entry_speed * entry_speed + m * model.gravity * (y[b + 1] - mouth_y)
        energy[INJECTED_ELASTIC] += energy_at_peak(
            model.law_id[e], params, model.axial_stiffness[e], model.rest_length[e], strain
        )
        kind[e + 1] = FREE
        release_time[e + 1] = t - overshoot / speed if speed > 0.0 else t
        entered = True
    return entered


@njit(cache=True, **WITHOUT_RUNTIME)
def release_held_nodes(t, kind, node_force, threshold, friction, release_time):
    """Section 3.3.2: a held node goes free for good when the x-component of its resultant force (constraint
    force excluded) exceeds the threshold plus rail friction on its downward load. Returns True if any did."""
    released = False
    for i in range(kind.size):
        if kind[i] == HELD:
            normal = max(0.0, -node_force[i, 1])
            if node_force[i, 0] > threshold + friction * normal:
                kind[i] = FREE
                release_time[i] = t
                released = True
    return released


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def _first_non_finite_node(y):
    """-2 when y is finite, else the first offending node (-1: the rocket)."""
    total = 0.0
    for k in range(y.size):
        total += y[k]
    if np.isfinite(total):  # one sum catches any NaN or infinity; search only when it is not finite
        return -2
    ndof = y.size // 2
    for k in range(y.size):
        if not np.isfinite(y[k]):
            j = k % ndof
            return -1 if j < ROCKET_DOF else (j - ROCKET_DOF) // 2
    return -2  # the sum overflowed although every entry is finite


@njit(cache=True, **WITHOUT_RUNTIME)
def _update_max(track, value, at, t):
    if value > track[at]:
        track[at] = value
        track[at + 1] = t


@njit(cache=True, **WITHOUT_RUNTIME)
def _track_step(model, t, y, kind, element_tension, tow_elements, retaining, track, sub_stepping):
    """Update running extremes at the state y(t); returns True when the rocket has just landed. With
    ``sub_stepping`` the sub-stepped tow elements are left to :func:`_report_step_tension`.

    ``retaining`` = [first node, last node, rest length] of the retaining rope (first node < 0: none).
    """
    ndof = y.size // 2
    for e in tow_elements:
        if not (sub_stepping and sub_stepped_now(model, kind, e)):
            _update_max(track, element_tension[e], MAX_TOW, t)
    if retaining[0] >= 0 and np.isnan(track[TAUT_T]):
        # taut: the retaining rope's chord has reached its rest length, i.e. it is straight and loaded
        a, b = ROCKET_DOF + 2 * int(retaining[0]), ROCKET_DOF + 2 * int(retaining[1])
        if np.hypot(y[b] - y[a], y[b + 1] - y[a + 1]) >= retaining[2]:
            track[TAUT_T] = t
    if not model.has_rocket:
        return False
    vx, vy = y[ndof + 1], y[ndof + 2]
    _update_max(track, np.hypot(vx, vy), MAX_SPEED, t)
    _update_max(track, vx, MAX_VX, t)
    _update_max(track, vy, MAX_VY, t)
    if y[2] > track[APEX]:
        track[APEX], track[APEX_T], track[APEX_X] = y[2], t, y[1]
    landed = False
    if track[PREV_Y] > 0.0 and y[2] <= 0.0 and np.isnan(track[LAND_T]):
        frac = track[PREV_Y] / (track[PREV_Y] - y[2])
        track[LAND_T] = track[PREV_T] + frac * (t - track[PREV_T])
        track[LAND_X] = track[PREV_X] + frac * (y[1] - track[PREV_X])
        landed = True
    # the body's first touch of the ground: the lower of its nose and tail comes down to y = 0
    s = np.sin(y[0])
    low = min(y[2] + model.nose_distance * s, y[2] - model.tail_distance * s)
    if track[PREV_LOW] > 0.0 and low <= 0.0 and np.isnan(track[CONTACT_T]):
        frac = track[PREV_LOW] / (track[PREV_LOW] - low)
        track[CONTACT_T] = track[PREV_T] + frac * (t - track[PREV_T])
        track[CONTACT_X] = track[PREV_X] + frac * (y[1] - track[PREV_X])
    track[PREV_T], track[PREV_X], track[PREV_Y], track[PREV_LOW] = t, y[1], y[2], low
    return landed


@njit(cache=True, **WITHOUT_RUNTIME)
def _report_step_tension(model, t, dt, kind, w, tow_elements, track, out_tension, row):
    """The sub-stepped elements' tension over the Verlet step from t just taken, in place of their value at its
    start: in output row ``row`` (none if < 0) and in the tow's maximum (at t + dt/2). It is the mean of the
    pull their sub-steps applied (w.step_tension), plus their branch force where the step held it fixed
    (w.held_branch, :func:`_step_mean_tension`).
    The stiff elements ring within a step, so their value at a step's start can be far from the force they
    carry on average: with the slow forces as impulses, which lock that ringing to the kicks at the step's
    ends (the strap's pull on node 0, the hold-back at the mouth), the rope's element 0 in `prototype` read
    903 N there against 1177 N through the rest of the rope (docs/modelling-log.md, eighth session)."""
    if row >= 0:
        for e in range(kind.size - 1):
            if sub_stepped_now(model, kind, e):
                out_tension[row, e] = _step_mean_tension(w, e)
    for e in tow_elements:
        if sub_stepped_now(model, kind, e):
            _update_max(track, _step_mean_tension(w, e), MAX_TOW, t + 0.5 * dt)


@njit(cache=True, inline="always")
def _step_mean_tension(w, e):
    """Sub-stepped element e's tension over the step: its sub-steps' mean pull, plus its branch force (tension
    only) where the branches were held over the step instead of advancing with its sub-steps."""
    mean = w.step_tension[e]
    if w.in_sub_steps[e]:
        return mean
    return max(0.0, mean + w.held_branch[e]) if mean > 0.0 else 0.0


@njit(cache=True)
def record_sample(model, t, y, kind, peak, branch, latches, index, out_t, out_y, out_tension):
    """Write the state y(t) and its element tensions into row ``index`` of the output arrays."""
    w = new_work(model, y.size)
    evaluate(model, t, y, kind, peak, branch, latches, w.k1, w, 0)
    out_t[index] = t
    out_y[index, :] = y
    out_tension[index, :] = w.tension


@njit(cache=True)
def _at_rest(y, kind, rest_speed):
    ndof = y.size // 2
    if np.hypot(y[ndof + 1], y[ndof + 2]) > rest_speed:
        return False
    for i in range(kind.size):
        j = ndof + ROCKET_DOF + 2 * i
        if np.hypot(y[j], y[j + 1]) > rest_speed:
            return False
    return True


@njit(cache=True, **WITHOUT_RUNTIME)
def _on_rail_check(model, t, y, latches, track):
    """The rocket leaves the rail for good once its centroid has travelled the rail's length along it."""
    length, x0, y0, angle = model.rail
    travelled = (y[1] - x0) * np.cos(angle) + (y[2] - y0) * np.sin(angle)
    if travelled >= length:
        latches[RAIL_LATCH] = 0
        track[RAIL_T] = t


@njit(cache=True, **WITHOUT_RUNTIME)
def _break_away(model, t, kind, tension, latches, track):
    """The line stuck in the container breaks away for good once the element leaving the mouth pulls with the
    holding force; until then that element is an ordinary one tied to the pile, its pull capped there
    (rtns.core.equations.element_forces). Returns True if it did."""
    for e in range(kind.size - 1):
        if leaves_mouth(kind, e) and tension[e] >= model.mouth.holding_force:
            latches[MOUTH_LATCH] = 0
            track[BREAK_T] = t
            return True
    return False


# work arrays of one step, allocated once per run (:func:`new_run_work`)
Work = namedtuple("Work", ["pos", "vel", "node_force", "tension", "strain", "power", "k1", "k2", "k3", "k4",
                           "stage", "diag", "upper", "rhs", "unit", "relaxing", "joint_force", "joint_rows",
                           "joint_gradient", "step_tension", "lengths", "decay", "gain", "in_sub_steps",
                           "sub_step_work", "last_tension", "work", "sub_stepped_elements", "relax",
                           "inverse_compliance", "inverse_mass", "opening_kick", "drift", "closing_correction",
                           "held_branch", "dof_mass"])


@njit(cache=True)
def new_work(model, size, dt=0.0, substeps=0):
    """The work arrays of a run at step dt with ``substeps`` Verlet sub-steps (0: none), among them which
    sub-stepped elements advance their branches with the sub-steps (:data:`BRANCHES_SUB_STEPPED_BELOW`),
    those branches' decay and gain over a sub-step (rtns.core.equations.fast_accelerations), and whose work
    the sub-steps integrate (``sub_step_work``: 1 the elastic force's, 2 the branches' too, as they do for
    every sub-stepped element when the slow forces are extrapolated; 0 at the step's ends,
    rtns.core.equations.element_forces), and the factors of the branches' update after each step
    (rtns.core.damping.branch_relaxation)."""
    n = model.node_mass.size
    m = max(n - 1, 0)
    in_sub_steps = np.zeros(m, dtype=np.bool_)
    sub_step_work = np.zeros(m, dtype=np.int8)
    decay = np.ones_like(model.branch_time)
    gain = np.zeros_like(model.branch_time)
    if substeps > 0:
        h = dt / substeps
        in_sub_steps = model.sub_stepped_damped & (model.sub_stepped_rate * dt <= BRANCHES_SUB_STEPPED_BELOW * np.pi)
        for e in range(m):
            if model.sub_stepped[e]:
                sub_step_work[e] = 2 if in_sub_steps[e] or model.slow_forces_extrapolated else 1
        decay = np.exp(-h / model.branch_time)
        gain = model.branch_stiffness * model.branch_time * (1.0 - decay) / h
    relax, inverse_compliance = (branch_relaxation(model, dt) if dt > 0.0
                                 else (np.ones_like(model.branch_time), np.zeros(m)))
    inverse_mass = np.zeros(n)
    for i in range(n):
        if model.node_mass[i] > 0.0:
            inverse_mass[i] = 1.0 / model.node_mass[i]
    # Verlet's weights on each coordinate (verlet_step): of a_s(t) in the opening half kick and of the drift
    # (the fast nodes take a_s(t) in their sub-steps instead where it is held, and drift there), and of
    # a_s(t) taken back in the closing kick (the fast nodes' held part)
    held = 1.0 if model.slow_forces_extrapolated else 0.0
    ndof = ROCKET_DOF + 2 * n
    opening_kick, drift, closing_correction = np.ones(ndof), np.ones(ndof), np.zeros(ndof)
    for i in model.sub_stepped_nodes:
        for j in (ROCKET_DOF + 2 * i, ROCKET_DOF + 2 * i + 1):
            opening_kick[j], drift[j], closing_correction[j] = 1.0 - held, 0.0, held
    dof_mass = np.zeros(ndof)  # the free nodes' masses by coordinate (the damping's update moves only those)
    for i in range(n):
        dof_mass[ROCKET_DOF + 2 * i] = dof_mass[ROCKET_DOF + 2 * i + 1] = model.node_mass[i]
    return Work(np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2)), np.empty(m), np.empty(m),
                np.empty((4, N_POWER)), np.empty(size), np.empty(size), np.empty(size), np.empty(size),
                np.empty(size), np.empty(m), np.empty(m), np.empty(m), np.empty((m, 2)), np.empty(m),
                np.empty((n, 2)), np.empty((n, 4)), np.empty((n, 4)), np.empty(m), np.empty(m), decay, gain,
                in_sub_steps, sub_step_work, np.zeros((m, 2)), np.zeros(2), np.flatnonzero(model.sub_stepped), relax,
                inverse_compliance, inverse_mass, opening_kick, drift, closing_correction, np.zeros(m), dof_mass)


@njit(cache=True, **WITHOUT_RUNTIME)
def evaluate(model, t, y, kind, peak, branch, latches, out, w, stage):
    """dy/dt at y(t) into ``out``, the node forces, tensions and strains into the work arrays ``w`` and the
    power terms into row ``stage`` of w.power (rtns.core.equations.derivatives)."""
    derivatives(model, t, y, kind, peak, branch, latches, w.sub_step_work, out, w.pos, w.vel, w.node_force,
                w.tension, w.strain, w.power[stage])


@njit(cache=True)
def rk4_step(model, t, dt, y, kind, peak, branch, latches, w, energy):
    """Classical RK4 (the paper's, Section 4) from y(t), whose derivative is already in w.k1; fourth order,
    stable for |λ|·dt < 2.785 on the real axis and 2√2 on the imaginary one. The power terms are integrated
    with the same weights."""
    for j in range(y.size):
        w.stage[j] = y[j] + 0.5 * dt * w.k1[j]
    evaluate(model, t + 0.5 * dt, w.stage, kind, peak, branch, latches, w.k2, w, 1)
    for j in range(y.size):
        w.stage[j] = y[j] + 0.5 * dt * w.k2[j]
    evaluate(model, t + 0.5 * dt, w.stage, kind, peak, branch, latches, w.k3, w, 2)
    for j in range(y.size):
        w.stage[j] = y[j] + dt * w.k3[j]
    evaluate(model, t + dt, w.stage, kind, peak, branch, latches, w.k4, w, 3)
    for j in range(y.size):
        y[j] += dt / 6.0 * (w.k1[j] + 2.0 * w.k2[j] + 2.0 * w.k3[j] + w.k4[j])
    for j in range(N_POWER):
        energy[j] += dt / 6.0 * (w.power[0, j] + 2.0 * w.power[1, j] + 2.0 * w.power[2, j] + w.power[3, j])


@njit(cache=True)
def symplectic_euler_step(model, t, dt, y, kind, peak, branch, latches, w, energy):
    """Symplectic (semi-implicit) Euler from y(t) with its derivative in w.k1: velocities first, then positions
    with the new velocities; first order, stable for ω·dt < 2."""
    ndof = y.size // 2
    for j in range(ndof):
        y[ndof + j] += dt * w.k1[ndof + j]
        y[j] += dt * y[ndof + j]
    for j in range(N_POWER):
        energy[j] += dt * w.power[0, j]


@njit(cache=True, **WITHOUT_RUNTIME)
def _add_power(energy, weight, power):
    for j in range(N_POWER):
        energy[j] += weight * power[j]


@njit(cache=True, **WITHOUT_RUNTIME)
def verlet_step(model, t, dt, substeps, y, kind, peak, branch, parts, latches, w, energy, first_same_as_last):
    """Velocity Verlet with multiple time stepping from y(t), whose derivative is already in w.k1: the slow
    accelerations a_s (all forces less the sub-stepped elements' elastic ones and, for those of w.in_sub_steps,
    their viscoelastic branches: rtns.core.equations.fast_accelerations) and ``substeps`` velocity-Verlet steps
    of h = dt/substeps under the fast ones. Only the nodes of sub-stepped elements (model.sub_stepped_nodes)
    take the sub-steps: every other node and the rocket feel no fast force and take plain Verlet, half a kick
    of a_s(t), a drift by dt, half a kick of a_s(t + dt). The nodes of sub-stepped elements take a_s either
    as those kicks at the step's ends (model.slow_forces_extrapolated False: impulse multiple time stepping,
    r-RESPA, Tuckerman et al. 1992), or extrapolated: a_s(t) held through the sub-steps, then half a kick of
    a_s(t + dt) − a_s(t) at the end. Both give every node the same velocity change, dt·(a_s(t) + a_s(t + dt))/2,
    and to leading order the same drift, dt²·a_s(t)/2: second order. The kicks of the impulse scheme ring the
    fast modes at every step, most where a large slow force (the strap, the payout's hold-back) acts on a
    light node of a stiff element, and resonate near ω·dt = kπ (Biesiadecki & Skeel 1993); extrapolated, the
    fast modes see a slow force that is constant over the step and kicks of only its change (the
    extrapolative scheme of Barth & Schlick 1998 closed by that trapezoidal correction). Stable for ω·dt < 2
    in the slow forces and ω·dt/substeps < 2 in the fast ones.

    With ``first_same_as_last`` (the extrapolated scheme, or no sub-steps) the step takes one evaluation of the
    whole model: its closing evaluation, whose forces open the next step. The closing kick is first predicted
    as the opening one, a(t + dt) ≈ a(t), the material damping (rtns.core.damping) updated at those velocities,
    the model evaluated there, and the kick then corrected to a(t + dt): the velocity-dependent forces (drag,
    the hold-back, the strap's damping) and the damping's update see the step's end velocities to O(dt²).
    The branches' update gives the velocities half of its impulse h·ΔT, since the correction, which carries
    the branches' new force, gives the other half; over the step they take dt·T(t + dt), as backward Euler
    after the step does. Otherwise (the impulse scheme) the closing evaluation is at the velocities before the
    closing kick, first order in their velocity dependence, the damping is updated after the step (`advance`)
    and the next step evaluates the model anew: two evaluations a step.

    The power terms are integrated by the trapezoidal rule between the evaluations at the step's ends
    (`advance` books each evaluation's power for half a step on either side), but for the work that the
    sub-steps integrate (w.sub_step_work, added to ``energy`` here). With one evaluation, that evaluation's
    power is taken at the predicted velocities: the elements' share is moved to the kicked ones
    (:func:`_element_power_at_kicked_velocities`), the kinetic energy that the damping's impulse changed
    between the prediction and its undoing is booked, and so is the work of the branches' change held through
    the sub-steps (:func:`_held_branch_change_power`). `prototype`'s residual is then 7.7e-4 of the thrust work
    (2.8e-4 with two evaluations; with the steel undamped 1.0e-5 against −9.0e-4; docs/modelling-log.md,
    thirteenth session).
    w.step_tension receives each sub-stepped element's fast tension averaged over the step as its kicks apply
    it (the trapezoidal rule over the sub-steps)."""
    fast_nodes = model.sub_stepped_nodes
    ndof = y.size // 2
    held = 1.0 if model.slow_forces_extrapolated else 0.0
    w.step_tension[:] = 0.0
    weight = 1.0 / substeps
    w.work[:] = 0.0
    for e in w.sub_stepped_elements:
        w.held_branch[e] = branch[e]
    fast_accelerations(model, w.sub_stepped_elements, y, kind, peak, branch, parts, w.lengths, w.decay, w.gain,
                       w.inverse_mass, w.in_sub_steps, w.last_tension, w.work, False, w.k2, w.joint_force,
                       w.step_tension, 0.5 * weight)
    slow, k1, k2, opening, drift = w.k4, w.k1, w.k2, w.opening_kick, w.drift
    # nodes the kernel holds have no velocity and no acceleration: they stay
    for j in range(ndof):
        slow[ndof + j] = k1[ndof + j] - k2[ndof + j]
        y[ndof + j] += 0.5 * dt * opening[j] * slow[ndof + j]
        y[j] += dt * drift[j] * y[ndof + j]
    h = dt / substeps
    for sub in range(substeps):
        for i in fast_nodes:
            j = ROCKET_DOF + 2 * i
            y[ndof + j] += 0.5 * h * (w.k2[ndof + j] + held * slow[ndof + j])
            y[ndof + j + 1] += 0.5 * h * (w.k2[ndof + j + 1] + held * slow[ndof + j + 1])
            y[j] += h * y[ndof + j]
            y[j + 1] += h * y[ndof + j + 1]
        fast_accelerations(model, w.sub_stepped_elements, y, kind, peak, branch, parts, w.lengths, w.decay,
                           w.gain, w.inverse_mass, w.in_sub_steps, w.last_tension, w.work, True, w.k2, w.joint_force,
                           w.step_tension, weight if sub < substeps - 1 else 0.5 * weight)
        for i in fast_nodes:
            j = ndof + ROCKET_DOF + 2 * i
            y[j] += 0.5 * h * (w.k2[j] + held * slow[j])
            y[j + 1] += 0.5 * h * (w.k2[j + 1] + held * slow[j + 1])
    closing = w.closing_correction
    if first_same_as_last:
        # the closing kick predicted as the opening one, a(t + dt) ≈ a(t), so that the material damping's update
        # and the closing evaluation, whose forces open the next step, see the end velocities to O(dt²)
        predicted = w.stage
        for j in range(ndof):
            y[ndof + j] += 0.5 * dt * opening[j] * slow[ndof + j]
            predicted[j] = y[ndof + j]
        relax_material_damping(model, y, kind, dt, branch, parts, w, energy, 0.5)
        evaluate(model, t + dt, y, kind, peak, branch, latches, w.k1, w, 0)
        end, correction = w.k1, w.k3
        # the held branches' change is kicked in here: its work at the mean of the velocities either side
        booked = 0.25 * dt * _held_branch_change_power(model, y, kind, branch, w)
        booked -= _prediction_damping_work(w.dof_mass, y, predicted, opening, slow, 0.5 * dt)
        for j in range(ndof):
            prediction = 0.5 * dt * opening[j] * slow[ndof + j]
            correction[j] = 0.5 * dt * (end[ndof + j] - k2[ndof + j] - closing[j] * slow[ndof + j]) - prediction
            y[ndof + j] += correction[j]
        energy[P_DAMPING] += booked + 0.25 * dt * _held_branch_change_power(model, y, kind, branch, w)
        _element_power_at_kicked_velocities(model, y, kind, peak, branch, latches, w, correction)
    else:
        evaluate(model, t + dt, y, kind, peak, branch, latches, w.k3, w, 1)
        end = w.k3
        for j in range(ndof):
            y[ndof + j] += 0.5 * dt * (end[ndof + j] - k2[ndof + j] - closing[j] * slow[ndof + j])
    energy[P_ELASTIC] += w.work[0]
    energy[P_DAMPING] -= w.work[1]


@njit(cache=True, fastmath=FAST_MATH, **WITHOUT_RUNTIME)
def _prediction_damping_work(dof_mass, y, predicted, opening, slow, half_dt):
    """Σ m·Δv·δ over the coordinates, with Δv the damping's impulse since the prediction (the velocities of y
    less ``predicted``) and δ = ½dt·a_s(t) the predicted kick (``opening`` its weights): the damping's impulse
    came between the prediction and its undoing, which then do not cancel in kinetic energy. A sum that only
    books energy, so fast-math may reorder it."""
    ndof = y.size // 2
    total = 0.0
    for j in range(ndof):
        total += dof_mass[j] * (y[ndof + j] - predicted[j]) * half_dt * opening[j] * slow[ndof + j]
    return total


@njit(cache=True, **WITHOUT_RUNTIME)
def _element_power_at_kicked_velocities(model, y, kind, peak, branch, latches, w, correction):
    """Move the elements' power terms of the closing evaluation (w.power[0], taken at the predicted velocities)
    to the velocities after the corrected kick, by T·u·(δv_b − δv_a) with δv the ``correction``: booked at the
    prediction, the elastic work of modes that ring near the step's limit takes a bias of about
    ¼dt²·Σ m·(Δa)² a step, which an undamped chain at ω·dt ≈ 1 (`paper-prototype` run with Verlet) piles up
    to several times the thrust work within a fifth of a second. The forces on single nodes (drag, ground,
    the rocket's) are smooth and stay booked at the prediction."""
    for e in range(kind.size - 1):
        t = w.tension[e]
        strain = w.strain[e]
        if t == 0.0 and strain <= 0.0:  # slack, or in the pile (the payout's hold-back pulls at any strain)
            continue
        a, b = ROCKET_DOF + 2 * e, ROCKET_DOF + 2 * (e + 1)
        dx, dy = y[b] - y[a], y[b + 1] - y[a + 1]
        ldot = ((correction[b] - correction[a]) * dx + (correction[b + 1] - correction[a + 1]) * dy) / np.sqrt(
            dx * dx + dy * dy)
        # the law's own pull: the tension less the branches' (none leaving the mouth), unless their pull took
        # the whole tension to zero
        elastic = t - branch[e] if t > 0.0 or leaves_mouth(kind, e) else tension(
            model.law_id[e], law_params(model, e), model.axial_stiffness[e], strain, 0.0, peak[e])
        paying_out, summed = power_booking(model, kind, latches, w.sub_step_work, e)
        book_element_power(paying_out, summed, t, elastic, ldot, w.power[0])


@njit(cache=True, **WITHOUT_RUNTIME)
def _held_branch_change_power(model, y, kind, branch, w):
    """The power of the branch forces' change over the step, −Σ ΔT·dl/dt, on the sub-stepped elements whose
    branches the sub-steps hold: the closing kick gives them half of that change, whose work neither the
    sub-steps (which book the held force) nor the evaluation (which leaves their work to the sub-steps) take."""
    ndof = y.size // 2
    power = 0.0
    for e in w.sub_stepped_elements:
        change = branch[e] - w.held_branch[e]
        if w.in_sub_steps[e] or change == 0.0 or not sub_stepped_now(model, kind, e):
            continue
        a, b = ROCKET_DOF + 2 * e, ROCKET_DOF + 2 * (e + 1)
        dx, dy = y[b] - y[a], y[b + 1] - y[a + 1]
        ldot = (y[ndof + b] - y[ndof + a]) * dx + (y[ndof + b + 1] - y[ndof + a + 1]) * dy
        power -= change * ldot / np.sqrt(dx * dx + dy * dy)
    return power


@njit(cache=True, **WITHOUT_RUNTIME)
def relax_material_damping(model, y, kind, dt, branch, parts, w, energy, impulse_share):
    """The viscoelastic branches' and the bending dashpots' backward-Euler update over the step dt
    (rtns.core.damping), with the node velocities of y; the velocities take ``impulse_share`` of the branches'
    impulse (the bending dashpots', which no evaluation applies, whole)."""
    if model.viscoelastic:
        relax_branches(model, y, kind, dt, w.relax, w.inverse_compliance, w.inverse_mass, branch, parts, energy,
                       w.diag, w.upper, w.rhs, w.unit, w.relaxing, w.in_sub_steps, impulse_share)
    if model.bending_dashpots:
        relax_joints(model, y, kind, dt, energy, w.joint_rows, w.joint_gradient, w.joint_force)


@njit(cache=True, **WITHOUT_RUNTIME)
def _step_rules(model, t, y, kind, peak, latches, node_force, tension, settings, release_time, energy, track):
    """The rules applied at y(t) before a step: the release of held bars (Section 3.3.2), the line's
    break-away from the container, payout of stowed nodes, leaving the rail. Returns True if the model
    changed (its derivative must be evaluated again)."""
    changed = release_held_nodes(
        t, kind, node_force, settings[RELEASE_THRESHOLD], settings[RELEASE_FRICTION], release_time
    )
    if latches[MOUTH_LATCH] != 0 and _break_away(model, t, kind, tension, latches, track):
        changed = True
    if latches[MOUTH_LATCH] == 0 and pay_out(model, t, y, kind, peak, release_time, energy):
        changed = True  # nothing pays out while the line is stuck in the container
    if latches[RAIL_LATCH] != 0:
        _on_rail_check(model, t, y, latches, track)
        changed = changed or latches[RAIL_LATCH] == 0
    return changed


@njit(cache=True, inline="always")
def sub_steps(model, integrator):
    """Whether a run of ``integrator`` takes Verlet's sub-steps: Verlet, with elements to sub-step."""
    return (integrator == VERLET) & (model.sub_stepped_nodes.size > 0)


@njit(cache=True)
def new_run_work(model, size, dt, integrator, substeps):
    """The work arrays :func:`advance` takes for a run of ``integrator`` at step dt (with ``substeps`` Verlet
    sub-steps where it takes them), allocated once for the run."""
    return new_work(model, size, dt, substeps if sub_steps(model, integrator) else 0)


@njit(cache=True, **WITHOUT_RUNTIME)
def advance(
    model, y, t0, dt, n_steps, step0, integrator, kind, peak, branch, branch_parts, latches, release_time, energy,
    tow_elements, retaining, track, sample_every, settings, out_t, out_y, out_tension, status, w,
):
    """Advance y from t0 by up to n_steps steps of dt, in place.

    Per step, at the state y(t): blow-up checks, the memory laws' peak strains, the step rules
    (:func:`_step_rules`), running extremes, landing and rest; then one step of the integrator (RK4, Verlet or
    symplectic Euler), followed by the updates of the viscoelastic branches and of the bending dashpots
    (rtns.core.damping, backward Euler with the velocities), which Verlet takes within its step where its
    closing evaluation opens the next one (:func:`verlet_step`'s ``first_same_as_last``). Samples every step
    index (counted from step0) divisible by sample_every into out_* (a sub-stepped element's tension: its mean
    over the step from the sample, :func:`_report_step_tension`); status receives [code, steps taken, samples
    written, index of the offending node/element]. ``w``: the run's work arrays (:func:`new_run_work`), which
    no state crosses from one call to the next.
    """
    n = model.node_mass.size
    sub_stepping = sub_steps(model, integrator)
    stop_mode = int(settings[STOP_MODE])
    first_same_as_last = (integrator == VERLET and settings[VERLET_EVALUATIONS] == 1
                          and (not sub_stepping or model.slow_forces_extrapolated))
    n_out = 0
    status[0] = RUNNING
    for k in range(n_steps):
        t = t0 + k * dt
        if k == 0 or not first_same_as_last:
            evaluate(model, t, y, kind, peak, branch, latches, w.k1, w, 0)
        if integrator == VERLET and k > 0:  # the previous step's trapezoid closes at the state it reached
            _add_power(energy, 0.5 * dt, w.power[0])
        bad = _first_non_finite_node(y)
        if bad != -2:
            status[0], status[1], status[2], status[3] = NON_FINITE, k, n_out, bad
            return
        for e in range(n - 1):
            if w.strain[e] > settings[MAX_STRAIN]:
                status[0], status[1], status[2], status[3] = RUNAWAY_STRAIN, k, n_out, e
                return
            peak[e] = max(peak[e], w.strain[e])
        if _step_rules(model, t, y, kind, peak, latches, w.node_force, w.tension, settings, release_time, energy,
                       track):
            evaluate(model, t, y, kind, peak, branch, latches, w.k1, w, 0)
        landed = _track_step(model, t, y, kind, w.tension, tow_elements, retaining, track, sub_stepping)
        stop = (landed and stop_mode == STOP_AT_LANDING) or (
            stop_mode == STOP_AT_REST and not np.isnan(track[LAND_T]) and _at_rest(y, kind, settings[REST_SPEED])
        )
        row = -1
        if (step0 + k) % sample_every == 0 or stop:
            row = n_out
            out_t[n_out] = t
            for j in range(y.size):  # element by element: a slice's assignment needs numba's runtime
                out_y[n_out, j] = y[j]
            for e in range(n - 1):
                out_tension[n_out, e] = w.tension[e]
            n_out += 1
        if stop:
            if stop_mode == STOP_AT_REST:
                track[REST_T] = t
            status[0], status[1], status[2], status[3] = LANDED if landed else AT_REST, k, n_out, 0
            return
        if integrator == RK4:
            rk4_step(model, t, dt, y, kind, peak, branch, latches, w, energy)
        elif integrator == VERLET:
            _add_power(energy, 0.5 * dt, w.power[0])
            verlet_step(model, t, dt, int(settings[SUBSTEPS]), y, kind, peak, branch, branch_parts, latches, w,
                        energy, first_same_as_last)
            if sub_stepping:
                _report_step_tension(model, t, dt, kind, w, tow_elements, track, out_tension, row)
        else:
            symplectic_euler_step(model, t, dt, y, kind, peak, branch, latches, w, energy)
        if not first_same_as_last:
            relax_material_damping(model, y, kind, dt, branch, branch_parts, w, energy, 1.0)
        if model.has_rocket and kind[0] == ATTACHED:
            project_tow_point(model, y)
    if integrator == VERLET and n_steps > 0:  # close the chunk's last step (the next chunk opens its own)
        if not first_same_as_last:
            evaluate(model, t0 + n_steps * dt, y, kind, peak, branch, latches, w.k1, w, 0)
        _add_power(energy, 0.5 * dt, w.power[0])
    status[0], status[1], status[2], status[3] = RUNNING, n_steps, n_out, 0
