"""run a configuration: assemble, integrate, return a :class:`~rtns.results.Result`.

``simulate(config)`` is the whole public API of a run; the CLI only wraps it.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from rtns.config.errors import ConfigError
from rtns.config.schema import SystemConfig
from rtns.core import integrators, kinds
from rtns.core.equations import MOUTH_LATCH, N_LATCHES, RAIL_LATCH, ROCKET_DOF, Bridle, Ground, Model, Mouth, Rail
from rtns.core.stepping import align_to_output, fastest_node, highest_rate, joints_between, node_rates, stable_step
from rtns.interrupts import signals_held
from rtns.results.energy import energy_account
from rtns.results.result import Result, RunInfo
from rtns.system.assembly import System, build_system, ground_stiffness_per_mass


class SimulationError(RuntimeError):
    """A run that blew up numerically; the message names the time, the node or element and a remedy."""


class RunWarning(UserWarning):
    """A run that goes ahead but may not be what its user meant (a step past the rule, a shortened step)."""


# A run estimated to take longer than this is refused unless forced: it is almost always a typo in a mesh,
# a mass or a stiffness, and would otherwise look like a hang.
RUN_LIMIT_S = 600.0
# Wall time of one node through one evaluation of the model: 43 ns measured on prototype (2-core machine)
NODE_EVALUATION_S = 4e-8
EVALUATIONS_PER_STEP = {"rk4": 4, "symplectic_euler": 1, "verlet": 2}


# Verlet's multiple time stepping stays below a fraction of the sub-stepped modes' half period, measured on
# tests/test_integrators.py's stiff-and-soft line: undamped, ω_fast·dt < 0.9π (the error grows 2000-fold between
# 0.9π and 2.6π, the resonance of impulse multiple time stepping, Biesiadecki & Skeel 1993); when every
# sub-stepped section has at least MTS_DAMPING_RATIO of material damping, ω_fast·dt < 2π: their viscoelastic
# branches, advanced by backward Euler once per step past ω_e·dt = π (rtns.core.damping, L-stable; below it they
# advance with the sub-steps, rtns.core.integrators.BRANCHES_SUB_STEPPED_BELOW), take out of every step what
# the impulses pump into modes the step cannot follow (at 1 % damping the error is at most 0.1 % of the motion
# from 0.9π to 2.3π, 0.5 % at 3.3π, 14 % at 5π; undamped, up to 150 % from 0.9π to 2.3π). The same caps hold
# for the extrapolated slow forces, which do not resonate on that line up to 3π undamped: in `prototype` at
# 0.075 m steel segments a cap of 3π moved one mesh halving by +9.4 ms against +4.6 ms at 2π (tenth session)
MTS_RESONANCE = 0.9
MTS_RESONANCE_DAMPED = 2.0
MTS_DAMPING_RATIO = 0.01
# a sub-stepped section's viscoelastic branches advance with its sub-steps (below its first resonance,
# rtns.core.integrators.BRANCHES_SUB_STEPPED_BELOW) only when it is damped at least this much: a lightly damped
# one's branches change little physically, but their step-end backward Euler is what damps its ringing under
# the impulses. The steel's (1 %) in the sub-steps moved the 6 m wire-rope variant's dt/2 by +17.3 ms at 0.1 m
# segments, +5.0 ms at the step's end; `prototype`'s by -0.94 against +0.07 ms (docs/modelling-log.md, ninth
# session)
SUB_STEPPED_BRANCHES_DAMPING_RATIO = 0.05


@dataclass(frozen=True)
class StepChoice:
    dt: float
    sample_every: int
    rate_max: float
    rule: str
    substeps: int = 1  # Verlet's sub-steps of the sub-stepped sections per step
    capped: bool = False  # the step is the sub-stepped sections' resonance cap, not the rule on the rest


def _bridle(config: SystemConfig, system: System) -> Bridle:
    """The strap's length, stiffness and damping coefficient c = 2ζ√(k·m), m the first lumped mass and the
    rocket's effective mass at its tail in series."""
    tow = config.rocket.tow if config.rocket else None
    if tow is None or tow.kind != "bridle":
        return Bridle(0.0, 0.0, 0.0)
    m = 1.0 / (1.0 / system.rocket.tail_mass() + 1.0 / system.node_mass[0])
    return Bridle(tow.length_m, tow.stiffness_N_per_m,
                  2.0 * tow.damping_ratio * math.sqrt(tow.stiffness_N_per_m * m))


def _entry_speed_fraction(system: System) -> np.ndarray:
    """The fraction of the line's speed at which each stowed node enters the line at the mouth.

    While an element leaves the mouth its hold-back λ·v² pays for one segment of line moving at v, so a plain
    node enters at the line's speed. A supporting bar lies at rest in the pile until its belt snatches it
    (the snatch, time M/√(EA·λ), is resolved by mesh.bar_grading_levels): its node enters with the momentum
    of its belt share alone, (m − M_bar)·v, so no momentum appears from nothing."""
    bar_share = np.divide(system.node_bar_mass, system.node_mass, out=np.zeros(system.n_nodes),
                          where=system.node_mass > 0)
    return 1.0 - bar_share


def make_model(config: SystemConfig, system: System) -> Model:
    r = system.rocket
    env = config.environment
    aero = config.rocket.aerodynamics if config.rocket else None
    ground = config.ground
    rail = config.launch_rail
    stow = config.stowage
    sub_stepped = _sub_stepped(config, system)
    return Model(
        node_mass=system.node_mass,
        node_drag_area=system.node_drag_area,
        rest_length=system.rest_length,
        axial_stiffness=system.axial_stiffness,
        law_id=system.law_id,
        law_params=system.law_params,
        branch_stiffness=system.branch_stiffness,
        branch_time=system.branch_time,
        linear_density=system.linear_density,
        entry_speed_fraction=_entry_speed_fraction(system),
        drag_normal_width=system.drag_normal_width,
        drag_tangential_width=system.drag_tangential_width,
        gravity=float(system.gravity),
        air_density=float(env.air_density_kg_m3),
        wind=(float(env.launch_plane_wind_mps), float(env.wind_reference_height_m), float(env.wind_profile_exponent)),
        has_rocket=r is not None,
        rocket_mass=r.mass if r else 1.0,
        rocket_inertia=r.inertia if r else 1.0,
        tail_distance=r.tail_distance if r else 0.0,
        nose_distance=config.rocket.centroid_to_nose_m if r else 0.0,
        rocket_aero=(
            (math.pi * aero.reference_diameter_m**2 / 4, aero.reference_diameter_m, aero.axial_force_coefficient,
             aero.normal_force_slope_per_rad, aero.centre_of_pressure_behind_centroid_m,
             aero.pitch_damping_coefficient)
            if aero else (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        ),
        thrust_times=system.thrust_times,
        thrust_forces=system.thrust_forces,
        ground=(
            Ground(1.0, ground_stiffness_per_mass(config),
                   4.0 * math.pi * ground.contact_frequency_hz * ground.damping_ratio, ground.friction_coefficient,
                   ground.slip_speed_mps)
            if ground else Ground(0.0, 0.0, 0.0, 0.0, 1.0)
        ),
        rail=Rail(rail.length_m, *r.centroid, r.pitch) if rail else Rail(0.0, 0.0, 0.0, 0.0),
        bridle=_bridle(config, system),
        mouth=Mouth(stow.mouth_x_m, stow.mouth_y_m, stow.holding_force_N, system.mouth_tie_length,
                    stow.slip_speed_mps) if stow else Mouth(0.0, 0.0, 0.0, 0.0, 1.0),
        viscoelastic=bool(np.any(system.branch_stiffness > 0)),
        sub_stepped=sub_stepped,
        sub_stepped_nodes=np.flatnonzero(_ends(sub_stepped)),
        sub_stepped_rate=_sub_stepped_rate(system, sub_stepped),
        sub_stepped_damped=sub_stepped & np.isin(system.element_section, [
            s.name for s in config.sections or [] if s.damping_ratio >= SUB_STEPPED_BRANCHES_DAMPING_RATIO]),
        slow_forces_extrapolated=config.numerics.slow_forces == "extrapolated",
        joint_stiffness=system.joint_stiffness,
        joint_damping=system.joint_damping,
        bending_springs=bool(np.any(system.joint_stiffness > 0)),
        bending_dashpots=bool(np.any(system.joint_damping > 0)),
    )


def _sub_stepped(config: SystemConfig, system: System) -> np.ndarray:
    """The elements Verlet sub-steps: those of numerics.sub_stepped_sections, and with
    numerics.sub_step_bar_grading the segments graded towards the bars, but not one at a rigidly attached tow
    point, whose force acts on the rocket (only free nodes take the fast kicks)."""
    mask = np.isin(system.element_section, config.numerics.sub_stepped_sections)
    if config.numerics.sub_step_bar_grading:
        mask |= system.element_graded
    if system.node_kind.size and system.node_kind[0] == kinds.ATTACHED:
        mask[0] = False
    return mask


def _sub_stepped_rate(system: System, sub_stepped: np.ndarray) -> np.ndarray:
    """Each sub-stepped element's fastest rate (1/s; 0 for the others): the larger of its two nodes' rates
    from the sub-stepped elements' stiffness, their viscoelastic branches included (rtns.core.stepping)."""
    rates = node_rates(system, elements=sub_stepped, branches=True)
    return np.where(sub_stepped, np.maximum(rates[:-1], rates[1:]), 0.0)


def _ends(elements: np.ndarray) -> np.ndarray:
    """The node mask of the nodes at either end of ``elements`` (an element mask)."""
    nodes = np.zeros(elements.size + 1, dtype=bool)
    nodes[:-1] |= elements
    nodes[1:] |= elements
    return nodes


def initial_state(system: System) -> np.ndarray:
    n = system.n_nodes
    y = np.zeros(2 * (ROCKET_DOF + 2 * n))
    ndof = ROCKET_DOF + 2 * n
    r = system.rocket
    if r is not None:
        y[:ROCKET_DOF] = (r.pitch, *r.centroid)
        y[ndof : ndof + ROCKET_DOF] = (r.pitch_rate, *r.velocity)
    y[ROCKET_DOF:ndof] = system.node_position.ravel()
    y[ndof + ROCKET_DOF :] = system.node_velocity.ravel()
    return y


def choose_step(config: SystemConfig, system: System, model: Model) -> StepChoice:
    num = config.numerics
    slow = ~model.sub_stepped
    rate = highest_rate(system, bridle_stiffness=model.bridle.stiffness, ground_omega2=model.ground.omega2,
                        elements=slow, joints=~joints_between(model.sub_stepped))
    if num.dt_s is not None:
        dt, rule = num.dt_s, "fixed"
    else:
        dt = stable_step(num.integrator, num.safety_factor, rate)
        rule = f"stable-step rule: {num.safety_factor} x limit / fastest rate{_set_by(system, model, slow)}"
        if not math.isfinite(dt):
            dt = num.output_interval_s
    dt, sample_every = align_to_output(min(dt, num.output_interval_s), num.output_interval_s)
    substeps, capped = 1, False
    if np.any(model.sub_stepped):
        fast = float(model.sub_stepped_rate.max())
        fast_sections = set(system.element_section[model.sub_stepped])
        damped = all(s.damping_ratio >= MTS_DAMPING_RATIO for s in config.sections or [] if s.name in fast_sections)
        resonance = MTS_RESONANCE_DAMPED if damped else MTS_RESONANCE
        if num.dt_s is None and dt > resonance * math.pi / fast:
            # multiple time stepping pumps energy into the fast modes once the step nears their half period
            dt, sample_every = align_to_output(resonance * math.pi / fast, num.output_interval_s)
            capped = True
            rule += (f", capped at {resonance} x half the sub-stepped sections' shortest period"
                     f"{_set_by(system, model, model.sub_stepped, bridle=False)}")
        substeps = max(1, math.ceil(dt / stable_step(num.integrator, num.safety_factor, fast)))
        what = list(num.sub_stepped_sections) + (["the segments graded towards the bars"]
                                                 if num.sub_step_bar_grading else [])
        rule += f", {substeps} sub-steps of {', '.join(what)}"
    return StepChoice(dt, sample_every, rate, rule, substeps, capped)


def _set_by(system: System, model: Model, elements: np.ndarray, bridle: bool = True) -> str:
    """' (section)': where the node with the fastest rate of the step rule sits."""
    joints = joints_between(model.sub_stepped)
    node = fastest_node(system, bridle_stiffness=model.bridle.stiffness if bridle else 0.0,
                        ground_omega2=model.ground.omega2 if bridle else 0.0, elements=elements,
                        joints=~joints if bridle else joints)  # bridle: the slow forces
    return f" ({system.node_section[node]})" if node >= 0 else ""


def _retaining_span(system: System) -> np.ndarray:
    elements = system.retaining_elements
    if elements.size == 0:
        return np.array([-1.0, -1.0, 0.0])
    return np.array([elements[0], elements[-1] + 1, system.rest_length[elements].sum()], dtype=float)


def _node_evaluations(config: SystemConfig, system: System, model: Model, step: StepChoice) -> tuple[int, int]:
    """Node evaluations of one step: (whole model, sub-steps of the sub-stepped sections' nodes)."""
    sub = step.substeps * model.sub_stepped_nodes.size if step.substeps > 1 else 0
    return EVALUATIONS_PER_STEP[config.numerics.integrator] * system.n_nodes, sub


def estimated_wall_time(config: SystemConfig, system: System, model: Model, step: StepChoice) -> float:
    """Seconds the integration would take here up to numerics.t_end_s (an upper bound: most runs land first)."""
    steps = config.numerics.t_end_s / step.dt
    return steps * sum(_node_evaluations(config, system, model, step)) * NODE_EVALUATION_S


def _what_sets_the_step(config: SystemConfig, system: System, model: Model, step: StepChoice) -> str:
    if config.numerics.dt_s is not None:
        return "the step is numerics.dt_s (--dt)"
    whole, sub = _node_evaluations(config, system, model, step)
    if step.capped or sub > whole:  # the sub-stepped sections' fastest node is what the run pays for
        node = fastest_node(system, elements=model.sub_stepped)
        if not step.capped:
            return f"{step.substeps} sub-steps a step: " + _node_and_elements(system, node, "sets the sub-step")
    else:
        node = fastest_node(system, model.bridle.stiffness, model.ground.omega2, ~model.sub_stepped,
                            ~joints_between(model.sub_stepped))
        if model.ground.omega2 > 0.5 * step.rate_max**2:
            return f"ground.contact_frequency_hz = {config.ground.contact_frequency_hz:g} sets the step"
    return _node_and_elements(system, node, "sets the step")


def _node_and_elements(system: System, node: int, what: str) -> str:
    touching = [e for e in (node - 1, node) if 0 <= e < system.n_nodes - 1]
    shortest = min(system.rest_length[e] for e in touching)
    return (f"node {node} ({system.node_section[node]}) {what}: {system.node_mass[node]:.3g} kg on elements "
            f"down to {shortest:.3g} m long (EA = {system.axial_stiffness[touching].max():.3g} N)")


def _screen(config: SystemConfig, system: System, model: Model, step: StepChoice, force: bool) -> None:
    """Refuse, before integrating, a layout that starts overstretched, a fixed step past the integrator's
    stability bound and a run that would take hours (unless ``force``); warn of a step past the rule."""
    num = config.numerics
    strain = system.element_strain(system.node_position)
    worst = int(np.argmax(strain)) if strain.size else 0
    if strain.size and strain[worst] > num.max_strain:
        raise ConfigError(
            f"element {worst} ({system.element_section[worst]}) starts stretched to a strain of {strain[worst]:.3g}, "
            f"past numerics.max_strain = {num.max_strain:g}: the layout pulls the line apart (anchors too far apart?)"
        )
    if num.dt_s is not None:
        bound = stable_step(num.integrator, 1.0, step.rate_max)
        rule = stable_step(num.integrator, num.safety_factor, step.rate_max)
        if num.dt_s > num.output_interval_s:  # a shorter step is only trimmed to divide the interval evenly
            warnings.warn(f"numerics.dt_s = {num.dt_s:g} s is longer than numerics.output_interval_s; the run steps "
                          f"at {step.dt:.3g} s", RunWarning, stacklevel=3)
        if step.dt > bound and not force:
            raise ConfigError(
                f"numerics.dt_s: a step of {step.dt:.3g} s is past {num.integrator}'s stability bound of "
                f"{bound:.3g} s on this mesh (fastest rate {step.rate_max:.3g} /s) and would blow up or drift; "
                f"the stable-step rule gives {rule:.3g} s. Leave the step to the rule, or force it (--force)"
            )
        if step.dt > rule:
            warnings.warn(f"numerics.dt_s = {step.dt:.3g} s is longer than the stable-step rule's {rule:.3g} s "
                          f"({num.safety_factor:g} of {num.integrator}'s bound): expect larger errors",
                          RunWarning, stacklevel=3)
    wall = estimated_wall_time(config, system, model, step)
    if wall > RUN_LIMIT_S:
        hours = f"{wall / 3600:.3g} h" if wall > 3600 else f"{wall / 60:.3g} min"
        why = (f"this run would take about {hours} here: {system.n_nodes} nodes, up to {num.t_end_s / step.dt:.3g} "
               f"steps of {step.dt:.3g} s to numerics.t_end_s = {num.t_end_s:g} s; "
               f"{_what_sets_the_step(config, system, model, step)}")
        if not force:
            raise ConfigError(f"{why}. Coarsen the mesh or fix the value, or force it (--force)")
        warnings.warn(why, RunWarning, stacklevel=3)


def assemble(config: SystemConfig) -> tuple[System, Model, StepChoice]:
    """The assembled system (its draped state solved), its kernel model and the step a run of ``config``
    takes: what :func:`simulate` integrates, without integrating it."""
    with signals_held():  # statics evaluates the kernels' forces: numba compiles them on first use
        system = build_system(config)
    model = make_model(config, system)
    return system, model, choose_step(config, system, model)


def simulate(config: SystemConfig, *, progress: bool = False, force: bool = False) -> Result:
    """Simulate a validated configuration from t = 0 until landing (by default) or t_end.

    ``force`` runs what would otherwise be refused before integrating: a fixed step past the stability bound,
    a run estimated to take longer than RUN_LIMIT_S."""
    system, model, step = assemble(config)
    _screen(config, system, model, step, force)
    num = config.numerics
    y = initial_state(system)
    kind = system.node_kind.copy()
    peak = np.zeros(system.n_nodes - 1)
    branch = np.zeros(system.n_nodes - 1)  # the sum of branch_parts, the viscoelastic force the kernels add
    branch_parts = np.zeros_like(system.branch_stiffness)
    latches = np.zeros(N_LATCHES, dtype=np.int64)
    latches[RAIL_LATCH] = config.launch_rail is not None
    latches[MOUTH_LATCH] = config.stowage is not None
    release_time = np.full(system.n_nodes, np.nan)
    energy = np.zeros(integrators.N_ENERGY)
    stop_mode = (
        integrators.STOP_AT_REST if num.until_rest
        else integrators.STOP_AT_LANDING if num.stop_at_landing else integrators.STOP_AT_T_END
    )
    settings = np.array([config.release.threshold_N, config.release.rail_friction_coefficient, num.max_strain,
                         stop_mode, num.rest_speed_mps, step.substeps, num.verlet_evaluations])
    track = integrators.new_track()
    retaining = _retaining_span(system)
    tow = system.tow_elements.astype(np.int64)
    integrator = integrators.INTEGRATORS[num.integrator]
    total_steps = math.ceil(num.t_end_s / step.dt * (1.0 - 1e-12))
    chunk = step.sample_every * max(1, round(4000 / step.sample_every))
    buffers = _Buffers(chunk // step.sample_every + 2, y.size, system.n_nodes - 1)
    status = np.zeros(4, dtype=np.int64)
    y0 = y.copy()

    work = integrators.new_run_work(model, y.size, step.dt, integrator, step.substeps)

    def run(n_steps: int, step0: int, t0: float) -> None:
        integrators.advance(
            model, y, t0, step.dt, n_steps, step0, integrator, kind, peak, branch, branch_parts, latches, release_time,
            energy, tow, retaining, track, step.sample_every, settings, buffers.t, buffers.y, buffers.tension, status,
            work,
        )

    with signals_held():  # compile or load the kernels before the clock starts; Ctrl-C waits for numba
        initial_acceleration = _largest_free_acceleration(model, y0, kind, latches)
        run(0, 0, 0.0)
    bar = _progress(progress, num.t_end_s)
    samples: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    done = 0
    wall = 0.0
    while done < total_steps:
        n_steps = min(chunk, total_steps - done)
        started = time.perf_counter()
        run(n_steps, done, done * step.dt)
        wall += time.perf_counter() - started
        samples.append(buffers.take(int(status[2])))
        done += int(status[1])
        if bar is not None:
            bar.update(done * step.dt - bar.n)
        if status[0] != integrators.RUNNING:
            break
    if bar is not None:
        bar.close()
    code = int(status[0])
    t_stop = done * step.dt
    if code in (integrators.NON_FINITE, integrators.RUNAWAY_STRAIN):
        raise SimulationError(_blow_up_message(code, int(status[3]), t_stop, system, step))
    if code == integrators.RUNNING:  # reached t_end: keep the final state too
        final = _Buffers(1, y.size, system.n_nodes - 1)
        integrators.record_sample(model, t_stop, y, kind, peak, branch, latches, 0, final.t, final.y,
                                  final.tension)
        samples.append(final.take(1))
    t_out, y_out, tension_out = (np.concatenate(parts) for parts in zip(*samples))
    if t_out.size > 1 and t_out[-1] <= t_out[-2]:  # the landing step may coincide with a sample
        t_out, y_out, tension_out = t_out[:-1], y_out[:-1], tension_out[:-1]
    info = RunInfo(
        integrator=num.integrator,
        dt_s=step.dt,
        step_rule=step.rule,
        rate_max_per_s=step.rate_max,
        steps=done,
        wall_time_s=wall,
        stopped={integrators.LANDED: "landed", integrators.AT_REST: "at rest"}.get(code, "t_end"),
        track=dict(zip(integrators.TRACK_FIELDS, track.tolist())),
        release_time_s=release_time,
        energy=energy_account(system, y0, y, peak, branch_parts, energy, (model.bridle.length, model.bridle.stiffness)),
        initial_acceleration_mps2=initial_acceleration,
    )
    return Result.from_run(config, system, info, t_out, y_out, tension_out)


def _largest_free_acceleration(model: Model, y: np.ndarray, kind: np.ndarray, latches: np.ndarray) -> float:
    """max |acceleration| of the nodes that move freely, from the kernel's right-hand side at t = 0: how far
    the initial draped state is from the equilibrium of the model that is integrated."""
    n = kind.size
    work = integrators.new_work(model, y.size)
    integrators.evaluate(model, 0.0, y, kind, np.zeros(n - 1), np.zeros(n - 1), latches, work.k1, work, 0)
    acc = work.k1[y.size // 2 + ROCKET_DOF:].reshape(n, 2)
    free = kind == kinds.FREE
    return float(np.max(np.hypot(acc[free, 0], acc[free, 1]))) if np.any(free) else 0.0


class _Buffers:
    def __init__(self, rows: int, state_size: int, n_elements: int):
        self.t = np.empty(rows)
        self.y = np.empty((rows, state_size))
        self.tension = np.empty((rows, n_elements))

    def take(self, count: int):
        return self.t[:count].copy(), self.y[:count].copy(), self.tension[:count].copy()


def _progress(enabled: bool, total: float):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="s", desc="simulating",
                bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s simulated [{elapsed}<{remaining}]")


def _blow_up_message(code: int, index: int, t: float, system: System, step: StepChoice) -> str:
    if code == integrators.NON_FINITE:
        where = "the rocket" if index < 0 else f"node {index} ({system.node_section[index]})"
        what = f"a non-finite (NaN or infinite) state at {where}"
    else:
        what = (
            f"runaway stretch of element {index} ({system.element_section[index]}): strain above "
            "numerics.max_strain"
        )
    return (
        f"the simulation blew up at t = {t:.6f} s: {what}. dt = {step.dt:.3g} s ({step.rule}). "
        "Try a smaller step (--dt, or a smaller numerics.safety_factor) or a coarser mesh "
        "(mesh.segment_length_m)."
    )
