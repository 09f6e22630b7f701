"""The energy account of a run: where the motor's work went.

The kernels integrate, with the integrator's own weights, the power of every force that is not a potential:
thrust, the elements' tension (T_el·dl/dt), material damping, aerodynamics, the ground and the payout's
hold-back. Here they are combined with the state at the start and at the end:

    thrust work = ΔKE + ΔPE + ΔU_elastic + hysteresis + damping + aerodynamics + ground + payout + residual

with hysteresis = element work + elastic energy of paid-out elements − ΔU_elastic (what the elements took in
and will not give back), payout =
the work of the hold-back less the kinetic, potential and elastic energy given to the paid-out nodes and
their elements as they entered the line (for a λ·v² pick-up, half of it). The residual measures integration
error and event jumps; it should be a small fraction of the thrust work.
"""

from __future__ import annotations

import numpy as np

from rtns.core.equations import P_AERO, P_DAMPING, P_ELASTIC, P_GROUND, P_PAYOUT, P_THRUST, ROCKET_DOF
from rtns.core.integrators import INJECTED, INJECTED_ELASTIC
from rtns.physics import bending
from rtns.physics.tension import stored_energy


def _split(system, y):
    n = system.n_nodes
    ndof = ROCKET_DOF + 2 * n
    q, qd = y[:ndof], y[ndof:]
    return q[:ROCKET_DOF], qd[:ROCKET_DOF], q[ROCKET_DOF:].reshape(n, 2), qd[ROCKET_DOF:].reshape(n, 2)


def mechanical_energy(system, y, peak, bridle=(0.0, 0.0)) -> dict[str, float]:
    """Kinetic, gravitational and stored elastic energy (J) of a state (the elements', the bridle's and the
    bending joints')."""
    rq, rv, pos, vel = _split(system, y)
    g = system.gravity
    kinetic = 0.5 * float(np.sum(system.node_mass * np.sum(vel**2, axis=1)))
    potential = g * float(np.sum(system.node_mass * pos[:, 1]))
    r = system.rocket
    elastic_bridle = 0.0
    if r is not None:
        kinetic += 0.5 * r.mass * float(rv[1] ** 2 + rv[2] ** 2) + 0.5 * r.inertia * float(rv[0] ** 2)
        potential += g * r.mass * float(rq[2])
        length0, stiffness = bridle
        if length0 > 0:
            tail = rq[1:3] - r.tail_distance * np.array([np.cos(rq[0]), np.sin(rq[0])])
            stretch = max(0.0, float(np.hypot(*(pos[0] - tail))) - length0)
            elastic_bridle = 0.5 * stiffness * stretch**2
    strain = system.element_strain(pos)
    elastic = float(
        np.sum(stored_energy(system.law_id, system.law_params, system.axial_stiffness, system.rest_length, strain,
                             peak))
    )
    elastic += bending.stored_energy(system.joint_stiffness, system.rest_length, pos)
    return {"kinetic_J": kinetic, "potential_J": potential, "elastic_J": elastic + elastic_bridle}


def _branch_energy(system, branch_parts) -> float:
    loaded = system.branch_stiffness > 0
    return float(np.sum(branch_parts[loaded] ** 2 / (2.0 * system.branch_stiffness[loaded])))


def energy_account(system, y_start, y_end, peak, branch_parts, integrated, bridle=(0.0, 0.0)):
    """Energy account between two states from the kernel's `energy` array (rtns.core.integrators): the
    integrated power terms, then the energy given to paid-out nodes (kinetic + potential) and to their
    elements (elastic) as they entered. The viscoelastic branches (rtns.core.damping) start relaxed; what
    they hold at the end, Σ T_j²/2k_j over each element's branches ``branch_parts``, is stored, not dissipated
    (``viscoelastic_stored_J``)."""
    injected, injected_elastic = float(integrated[INJECTED]), float(integrated[INJECTED_ELASTIC])
    start = mechanical_energy(system, y_start, np.zeros_like(peak), bridle)
    end = mechanical_energy(system, y_end, peak, bridle)
    delta = {k: end[k] - start[k] for k in start}
    account = {
        "thrust_work_J": float(integrated[P_THRUST]),
        "kinetic_change_J": delta["kinetic_J"],
        "potential_change_J": delta["potential_J"],
        "elastic_change_J": delta["elastic_J"],
        "viscoelastic_stored_J": _branch_energy(system, branch_parts),
        "hysteresis_dissipated_J": float(integrated[P_ELASTIC]) + injected_elastic - delta["elastic_J"],
        "damping_dissipated_J": 0.0 - float(integrated[P_DAMPING]) - _branch_energy(system, branch_parts),
        "aerodynamic_dissipated_J": 0.0 - float(integrated[P_AERO]),
        "ground_dissipated_J": 0.0 - float(integrated[P_GROUND]),
        "payout_dissipated_J": 0.0 - float(integrated[P_PAYOUT]) - injected - injected_elastic,
    }
    spent = sum(v for k, v in account.items() if k != "thrust_work_J")
    account["residual_J"] = account["thrust_work_J"] - spent
    thrust = account["thrust_work_J"]
    account["residual_fraction_of_thrust_work"] = account["residual_J"] / thrust if thrust > 0 else None
    return account
