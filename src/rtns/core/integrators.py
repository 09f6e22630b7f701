"""Fixed-step time integration with the per-step rules: release of held nodes, blow-up checks, running
extremes, landing detection and output sampling. Plain arrays only.

Integrators: classical RK4 (the paper's, Section 4) and symplectic (semi-implicit) Euler. The time loop
runs in chunks so that the Python side can show progress; every piece of state that must survive between
chunks lives in the arrays passed in.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rtns.core.equations import ROCKET_DOF, derivatives, tow_point
from rtns.core.kinds import ATTACHED, FREE, HELD

RK4 = 0
SYMPLECTIC_EULER = 1
INTEGRATORS = {"rk4": RK4, "symplectic_euler": SYMPLECTIC_EULER}

# status codes returned in status[0]
RUNNING = 0
LANDED = 1
NON_FINITE = 2
RUNAWAY_STRAIN = 3

# running extremes and event times, one float each in the `track` array
TRACK_FIELDS = (
    "max_speed", "max_speed_time", "max_vx", "max_vx_time", "max_vy", "max_vy_time",
    "max_tow_tension", "max_tow_tension_time", "apex", "apex_time", "apex_x",
    "retaining_taut_time", "landing_time", "landing_x", "previous_t", "previous_x", "previous_y",
)
(MAX_SPEED, MAX_SPEED_T, MAX_VX, MAX_VX_T, MAX_VY, MAX_VY_T, MAX_TOW, MAX_TOW_T, APEX, APEX_T, APEX_X,
 TAUT_T, LAND_T, LAND_X, PREV_T, PREV_X, PREV_Y) = range(len(TRACK_FIELDS))


def new_track() -> np.ndarray:
    track = np.full(len(TRACK_FIELDS), np.nan)
    track[[MAX_SPEED, MAX_VX, MAX_VY, MAX_TOW, APEX]] = -np.inf
    return track


@njit(cache=True)
def project_tow_point(model, y):
    """Put the attached node 0 back onto the rocket's tail (eq. 10) after a step."""
    ndof = y.size // 2
    pos = np.empty((1, 2))
    vel = np.empty((1, 2))
    tow_point(y[:ndof], y[ndof:], model.tail_distance, pos, vel)
    y[ROCKET_DOF] = pos[0, 0]
    y[ROCKET_DOF + 1] = pos[0, 1]
    y[ndof + ROCKET_DOF] = vel[0, 0]
    y[ndof + ROCKET_DOF + 1] = vel[0, 1]


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
def _update_max(track, value, at, t):
    if value > track[at]:
        track[at] = value
        track[at + 1] = t


@njit(cache=True)
def _track_step(model, t, y, element_tension, tow_elements, retaining, track):
    """Update running extremes at the state y(t); returns True when the rocket has just landed.

    ``retaining`` = [first node, last node, rest length] of the retaining rope (first node < 0: none).
    """
    ndof = y.size // 2
    for e in tow_elements:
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
    track[PREV_T], track[PREV_X], track[PREV_Y] = t, y[1], y[2]
    return landed


@njit(cache=True)
def record_sample(model, t, y, kind, index, out_t, out_y, out_tension):
    """Write the state y(t) and its element tensions into row ``index`` of the output arrays."""
    n = model.node_mass.size
    dy = np.empty_like(y)
    tension = np.empty(n - 1)
    derivatives(model, t, y, kind, dy, np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2)), tension,
                np.empty(n - 1))
    out_t[index] = t
    out_y[index, :] = y
    out_tension[index, :] = tension


@njit(cache=True)
def advance(
    model, y, t0, dt, n_steps, step0, integrator, kind, release_rule, release_time,
    tow_elements, retaining, track, sample_every, stop_at_landing, max_strain,
    out_t, out_y, out_tension, status,
):
    """Advance y from t0 by up to n_steps steps of dt, in place.

    Sample the state at every step index (counted from step0) divisible by sample_every into out_*;
    status receives [code, steps taken, samples written, index of the offending node/element].
    """
    n = model.node_mass.size
    pos = np.empty((n, 2))
    vel = np.empty((n, 2))
    node_force = np.empty((n, 2))
    tension = np.empty(n - 1)
    strain = np.empty(n - 1)
    k1 = np.empty_like(y)
    k2 = np.empty_like(y)
    k3 = np.empty_like(y)
    k4 = np.empty_like(y)
    stage = np.empty_like(y)
    ndof = y.size // 2
    n_out = 0
    status[0] = RUNNING
    for k in range(n_steps):
        t = t0 + k * dt
        derivatives(model, t, y, kind, k1, pos, vel, node_force, tension, strain)
        bad = _first_non_finite_node(y)
        if bad != -2:
            status[0], status[1], status[2], status[3] = NON_FINITE, k, n_out, bad
            return
        for e in range(n - 1):
            if strain[e] > max_strain:
                status[0], status[1], status[2], status[3] = RUNAWAY_STRAIN, k, n_out, e
                return
        if release_held_nodes(t, kind, node_force, release_rule[0], release_rule[1], release_time):
            derivatives(model, t, y, kind, k1, pos, vel, node_force, tension, strain)
        landed = _track_step(model, t, y, tension, tow_elements, retaining, track)
        if (step0 + k) % sample_every == 0 or (landed and stop_at_landing):
            out_t[n_out] = t
            out_y[n_out, :] = y
            out_tension[n_out, :] = tension
            n_out += 1
        if landed and stop_at_landing:
            status[0], status[1], status[2], status[3] = LANDED, k, n_out, 0
            return
        if integrator == RK4:
            for j in range(y.size):
                stage[j] = y[j] + 0.5 * dt * k1[j]
            derivatives(model, t + 0.5 * dt, stage, kind, k2, pos, vel, node_force, tension, strain)
            for j in range(y.size):
                stage[j] = y[j] + 0.5 * dt * k2[j]
            derivatives(model, t + 0.5 * dt, stage, kind, k3, pos, vel, node_force, tension, strain)
            for j in range(y.size):
                stage[j] = y[j] + dt * k3[j]
            derivatives(model, t + dt, stage, kind, k4, pos, vel, node_force, tension, strain)
            for j in range(y.size):
                y[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        else:
            for j in range(ndof):
                y[ndof + j] += dt * k1[ndof + j]
                y[j] += dt * y[ndof + j]
        if model.has_rocket and kind[0] == ATTACHED:
            project_tow_point(model, y)
    status[0], status[1], status[2], status[3] = RUNNING, n_steps, n_out, 0
