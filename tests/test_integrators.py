"""Theory tier: the integrators' order of accuracy on a smooth case.

A taut chain (1 % prestrain, so no element ever goes slack and the linear law is smooth) between two fixed
supports, laid straight with gravity on and given a small velocity in the shape of its first transverse
mode: it sags and swings. The error at t_end against an RK4 run at dt = 1e-5 falls like dt⁴ for RK4 and
like dt for symplectic Euler.
"""

from __future__ import annotations

import functools
import math
import re

import numpy as np
import pytest

import rtns
from chains import config, node, numerics, segment, straight, uniform_chain

DENSITY, EA, LENGTH, SEGMENTS, PRESTRAIN = 1.0, 1.0e4, 2.0, 10, 0.01
T_END = 0.2  # about half a period of the first transverse mode (ω1 ≈ 16 rad/s); ω_max ≈ 1000 rad/s


def final_positions(integrator: str, dt: float) -> np.ndarray:
    points = straight(SEGMENTS, LENGTH * (1 + PRESTRAIN))
    velocity = np.zeros_like(points)
    velocity[:, 1] = 0.2 * np.sin(np.pi * np.linspace(0.0, 1.0, SEGMENTS + 1))
    nodes, segments = uniform_chain(points, density=DENSITY, ea=EA, rest_length=LENGTH / SEGMENTS,
                                    velocities=velocity, fixed=(0, -1))
    # output_interval = T_END / 4 is a whole number of every dt below, so dt is used exactly as given
    result = rtns.simulate(config(nodes, segments, num=numerics(T_END, dt=dt, output_interval=T_END / 4,
                                                                integrator=integrator)))
    ds = result.dataset
    assert result.info.dt_s == pytest.approx(dt, rel=1e-12)
    assert float(ds.time[-1]) == pytest.approx(T_END, rel=1e-12)
    assert np.all(ds.tension.values > 0)  # smooth: never slack
    return np.concatenate((ds.node_x.values[-1], ds.node_y.values[-1]))


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    return final_positions("rk4", 1e-5)  # its own error ~1e-17 m, below round-off


def errors(integrator, steps, reference):
    return np.array([np.max(np.abs(final_positions(integrator, dt) - reference)) for dt in steps])


def test_rk4_is_fourth_order(reference):
    # ω_max·dt = 1, 0.5, 0.25: coarse enough to stay far above round-off (errors 1.4e-9 … 5e-12 m; at
    # dt = 6e-5 the error is 2e-14, where round-off starts to blur the ratio)
    err = errors("rk4", (1e-3, 5e-4, 2.5e-4), reference)
    ratio = err[:-1] / err[1:]
    # 2⁴ = 16 per halving; the O(dt⁵) terms at ω_max·dt = 1 raise the first ratio (measured 17.4, 16.7)
    assert np.all((ratio > 12) & (ratio < 20)), (err, ratio)
    assert err[-1] < 1e-10


def test_symplectic_euler_is_first_order(reference):
    err = errors("symplectic_euler", (2e-4, 1e-4, 5e-5), reference)
    ratio = err[:-1] / err[1:]
    # 2¹ per halving (measured 2.000, 2.000). Started from rest off equilibrium: semi-implicit Euler is
    # Störmer–Verlet with a half-step velocity offset ½·dt·a(0), which gives the O(dt) error; started at a
    # static equilibrium (a(0) = 0) the same scheme shows second order (measured ratio 3.9–4.0).
    assert np.all((ratio > 1.8) & (ratio < 2.2)), (err, ratio)


def test_stable_step_rule_on_a_two_node_chain_is_its_own_frequency():
    """Two free equal masses m joined by one element of stiffness k = EA/l0 (gravity off) have one vibration,
    ω² = k·(1/m + 1/m) = 2k/m, the largest eigenvalue of M⁻¹K; the rule's Gershgorin bound ω_i² = 2·Σk/m_i
    (rtns.core.stepping) is exact here. The step is ½ (the safety factor) of RK4's real-axis limit over ω,
    shortened to a whole number of steps per output interval."""
    mass, ea, rest, interval = 0.3, 1.6e7, 0.5, 1e-3
    cfg = config([node(mass, 0.0, 0.0), node(mass, rest, 0.0)], [segment(ea, rest)], gravity=0.0,
                 num=numerics(0.01, output_interval=interval))
    summary = rtns.simulate(cfg).summary()
    k = ea / rest
    omega = math.sqrt(np.linalg.eigvals(np.array([[k, -k], [-k, k]]) / mass).real.max())  # 14,606 rad/s
    assert summary["fastest_rate_per_s"] == pytest.approx(omega, rel=1e-12)
    # RK4's stability limit on the negative real axis: R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 comes back to 1 at
    # the real root of R(z) − 1 = z·(1 + z/2 + z²/6 + z³/24), z = −2.7853
    roots = np.roots([1 / 24, 1 / 6, 1 / 2, 1])
    limit = -float(roots[np.abs(roots.imag) < 1e-12].real[0])
    steps = interval / (0.5 * limit / omega)  # 10.49 steps per interval: rounds up to 11, by any 1e-3 slack
    assert 0.1 < steps % 1 < 0.9
    assert summary["dt_s"] == pytest.approx(interval / math.ceil(steps), rel=1e-12)


# --- velocity Verlet with multiple time stepping ---------------------------------------------------------------


def _stiff_and_soft_line(integrator, dt=None, sub_stepped=(), stiff_damping_ratio=0.0, slow_forces="extrapolated",
                         soft_damping_ratio=0.0, evaluations=1):
    """A 10 kg rocket, no gravity, towing on a swivel strap a line of a stiff section (0.5 m of EA = 1e7 N in
    0.125 m segments, a steel rope; material damping ``stiff_damping_ratio`` at 75 Hz) and a soft one (1 m of
    EA = 1e4 N, damped ``soft_damping_ratio`` at 10 Hz) to a fixing point, laid straight at rest length; a
    constant thrust stretches the soft section, the stiff one rings."""
    numerics = {"integrator": integrator, "t_end_s": 0.3, "output_interval_s": 1e-3, "stop_at_landing": False,
                "sub_stepped_sections": list(sub_stepped), "slow_forces": slow_forces,
                "verlet_evaluations": evaluations}
    if dt is not None:
        numerics["dt_s"] = dt
    section = lambda name, length, ea, seg: dict(name=name, length_m=length, linear_density_kg_per_m=0.1,
                                               area_mm2=1.0, modulus_GPa=ea / 1e3, segment_length_m=seg)
    data = dict(
        model="full", name="stiff-and-soft",
        rocket=dict(mass_kg=10.0, moment_of_inertia_kg_m2=1.0, centroid_to_tail_m=0.25, launch_angle_deg=0.0,
                    centroid_x_m=0.0, centroid_y_m=1.0, tow=dict(kind="bridle", length_m=0.1,
                                                                  stiffness_N_per_m=1e5, damping_ratio=0.0)),
        thrust=dict(kind="constant", thrust_N=100.0, burn_time_s=10.0),
        environment=dict(gravity_mps2=0.0),
        sections=[dict(section("stiff", 0.5, 1e7, 0.125), damping_ratio=stiff_damping_ratio,
                       damping_reference_frequency_hz=75.0),
                  dict(section("soft", 1.0, 1e4, 0.25), damping_ratio=soft_damping_ratio,
                       damping_reference_frequency_hz=10.0)],
        fixing_point=dict(x_m=-0.25 - 0.1 - 1.5, y_m=1.0),
        numerics=numerics,
    )
    return rtns.load_config(data)


@pytest.mark.parametrize("slow_forces", ["impulse", "extrapolated"])
def test_verlet_sub_steps_a_stiff_section_and_keeps_second_order(slow_forces):
    """Sub-stepping the stiff section lifts its limit on the step (the soft one and the strap set it) and the
    flight agrees with RK4 at its own, far smaller, step; halving Verlet's step quarters its error. Measured:
    8.6e-5 then 1.7e-5 of the motion with impulses (5.2 ×), 4.8e-8 then 1.1e-8 extrapolated (4.2 ×)."""
    reference = rtns.simulate(_stiff_and_soft_line("rk4"))
    x_ref = reference.dataset.rocket_x.values
    line = functools.partial(_stiff_and_soft_line, "verlet", sub_stepped=["stiff"], slow_forces=slow_forces)
    runs = [rtns.simulate(line())]
    dt = runs[0].summary()["dt_s"]
    # the step stops short of the stiff section's half period (impulse resonance), still 2.3 x RK4's
    assert dt > 2 * reference.summary()["dt_s"]
    assert "sub-steps of stiff" in runs[0].summary()["step_rule"]
    # the rule names where the fastest node sits: the cap comes from the stiff section's own shortest period
    assert "shortest period (stiff)" in runs[0].summary()["step_rule"]
    runs.append(rtns.simulate(line(dt=dt / 2)))
    amplitude = np.ptp(x_ref)
    errors = [np.max(np.abs(r.dataset.rocket_x.values - x_ref)) / amplitude for r in runs]
    assert errors[0] < 1e-3
    assert 3.0 < errors[0] / errors[1] < 8.0  # second order (the sub-steps halve too)
    # without sub-stepping, Verlet at that step is past the stiff section's stability limit: refused before
    # integrating, and forced it does blow up
    with pytest.raises(rtns.ConfigError, match="past verlet's stability bound"):
        rtns.simulate(_stiff_and_soft_line("verlet", dt=dt))
    with pytest.raises(rtns.SimulationError), pytest.warns(rtns.RunWarning, match="stable-step rule"):
        rtns.simulate(_stiff_and_soft_line("verlet", dt=dt), force=True)
    # undamped and conservative: the energy account closes to the trapezoid's second-order error
    e = runs[1].summary()["energy"]
    assert abs(e["residual_J"]) < 1e-4 * e["thrust_work_J"]


def test_impulses_resonate_at_a_whole_period_and_extrapolated_slow_forces_do_not():
    """Impulse multiple time stepping resonates at a step of about a whole period of the sub-stepped modes
    (2π/ω_fast, Biesiadecki & Skeel 1993): undamped, the line there is 20 % off RK4. With 1 % material damping
    in the stiff section its viscoelastic branches, advanced by backward Euler once per step, take out what
    the impulses pump in: at that step the damped line is within 1e-3 of RK4 (measured 7e-4). The slow
    forces extrapolated through the sub-steps do not kick the stiff section at all: the undamped line at that
    step is within 1e-5 of RK4 (measured 2.8e-7; the fast nodes hold their part of the strap's pull, ~100 N,
    through the step, where impulses ring them with it). The step rule caps the undamped line below half that
    period, the damped one at the whole period."""
    def error(zeta, dt=None, slow_forces="impulse"):
        reference = rtns.simulate(_stiff_and_soft_line("rk4", stiff_damping_ratio=zeta)).dataset.rocket_x.values
        run = rtns.simulate(_stiff_and_soft_line("verlet", dt=dt, sub_stepped=["stiff"], stiff_damping_ratio=zeta,
                                                 slow_forces=slow_forces), force=True)
        return np.max(np.abs(run.dataset.rocket_x.values - reference)) / np.ptp(reference), run.summary()

    resonant = 4e-5  # ω_fast ≈ 1.6e5 rad/s
    undamped, _ = error(0.0, resonant)
    damped, _ = error(0.01, resonant)
    extrapolated, _ = error(0.0, resonant, "extrapolated")
    assert undamped > 0.05
    assert damped < 1e-3
    assert extrapolated < 1e-5
    _, undamped_rule = error(0.0)
    damped_default, damped_rule = error(0.01)
    assert "capped at 0.9 x half" in undamped_rule["step_rule"] and "capped at 2.0 x half" in damped_rule["step_rule"]
    assert damped_rule["dt_s"] > 2 * undamped_rule["dt_s"]
    assert damped_default < 1e-3


def test_prototype_steps_at_half_the_limit_of_the_nets_finest_segments():
    """The shipped preset's step: half of Verlet's limit on the net's finest graded segments, aligned to the
    output (1 ms / 27 = 3.70e-5 s), inside the damped steel's resonance cap at its whole period (4.7e-5 s,
    which set the step at 0.7 of the limit: there the 4 m wire-rope variant's dt/2 moved its flight by +5.5 ms,
    docs/modelling-log.md, twelfth session), with 5 sub-steps."""
    from rtns.core.integrators import BRANCHES_SUB_STEPPED_BELOW, new_work
    from rtns.core.stepping import stable_step
    from rtns.simulation import MTS_RESONANCE_DAMPED, choose_step, make_model

    config = rtns.load_config(preset="prototype")
    system = rtns.build_system(config)
    model = make_model(config, system)
    step = choose_step(config, system, model)
    assert not step.capped and "fastest rate (net)" in step.rule
    rule = stable_step("verlet", config.numerics.safety_factor, step.rate_max)
    assert step.dt <= rule < step.dt * (1 + 1 / 27)  # the net's step, aligned down to the output interval
    assert step.dt == pytest.approx(config.numerics.output_interval_s / 27, rel=1e-12)
    assert step.dt < MTS_RESONANCE_DAMPED * np.pi / model.sub_stepped_rate.max()
    assert step.substeps == 5
    # at that step the transitions' branches (10 %) advance with their sub-steps where ω_e·dt < π (all but
    # the front transition's two finest graded segments, 1.29π); the steel's (1 %) once per step, by backward
    # Euler (1.57π, past its first resonance)
    transitions = model.sub_stepped & np.isin(system.element_section, ["front_transition", "back_transition"])
    rate_dt = model.sub_stepped_rate * step.dt
    inside = new_work(model, 1, step.dt, step.substeps).in_sub_steps
    np.testing.assert_array_equal(inside, transitions & (rate_dt < BRANCHES_SUB_STEPPED_BELOW * np.pi))
    assert transitions.sum() - inside.sum() == 2
    steel = model.sub_stepped & (system.element_section == "wire_rope")
    assert rate_dt[steel].max() > np.pi
    np.testing.assert_array_equal(new_work(model, 1, step.dt / 8, step.substeps).in_sub_steps, transitions)



def test_one_evaluation_a_step_takes_the_material_damping_as_two_do():
    """Verlet that opens each step with the last one's closing evaluation updates the material damping within
    the step, before that evaluation, and gives the velocities half of the branches' impulse there, since its
    closing kick carries their new force: over a step they take dt·T(t + dt), the backward Euler of two
    evaluations a step. So the two schemes differ by the prediction of the closing kick alone, O(dt²), while
    each is O(dt) from RK4 at a fortieth of the step (the branches' backward Euler). Giving the whole impulse
    in the update as well would lead the branches' force by half a step, a difference of O(dt). Measured (the
    soft section damped 10 % at 10 Hz; dt 1.75e-5 s, dt/2, dt/4): between the schemes 1.5e-5, 3.8e-6, 9.5e-7
    of the motion (4.0 ×, 4.0 ×); two evaluations from RK4 6.1e-5, 3.0e-5, 1.4e-5 (2.0 ×); with the whole
    impulse in the update 5.9e-5, 2.8e-5, 1.4e-5 between the schemes (2.1 ×), and one evaluation 1.1e-4 from
    RK4. The energy account closes to 1.7e-4 of the thrust work (two evaluations: 3.3e-5)."""
    def line(evaluations, dt=None, integrator="verlet"):
        return _stiff_and_soft_line(integrator, dt=dt, sub_stepped=["stiff"] if integrator == "verlet" else (),
                                    soft_damping_ratio=0.1, evaluations=evaluations)
    base = rtns.simulate(line(1))
    dt = base.summary()["dt_s"]
    reference = rtns.simulate(line(1, dt=dt / 40, integrator="rk4")).dataset.rocket_x.values
    amplitude = np.ptp(reference)
    between, from_rk4 = [], []
    for step in (dt, dt / 2):
        one = (base if step == dt else rtns.simulate(line(1, dt=step))).dataset.rocket_x.values
        two = rtns.simulate(line(2, dt=step)).dataset.rocket_x.values
        between.append(np.max(np.abs(one - two)) / amplitude)
        from_rk4.append(np.max(np.abs(two - reference)) / amplitude)
    assert 3.0 < between[0] / between[1] < 6.0  # second order
    assert 1.5 < from_rk4[0] / from_rk4[1] < 3.0  # first order
    assert between[0] < 0.5 * from_rk4[0]
    e = base.summary()["energy"]
    assert abs(e["residual_J"]) < 1e-3 * e["thrust_work_J"]


def test_one_evaluation_a_step_books_an_undamped_chains_work_as_two_do():
    """An undamped taut chain between fixed supports, swinging, with a grid-scale axial zig-zag (its fastest
    mode, near ω·dt = 1 at Verlet's rule step) ringing on top. With nothing that depends on velocity both
    Verlet schemes fly the same; one evaluation a step takes its closing evaluation's power at the predicted
    velocities and moves the elements' share to the kicked ones. Booked at the prediction alone, the ringing
    mode's elastic work takes a bias of about ¼dt²·Σ m·(Δa)² a step. Measured over 1 s: both residuals
    6.8e-4 J (hysteresis −1.4e-3 J, trapezoid error); without the move −1.50 J, 17 × the kinetic energy."""
    points = straight(20, LENGTH * (1 + PRESTRAIN))
    velocity = np.zeros_like(points)
    velocity[:, 1] = 0.2 * np.sin(np.pi * np.linspace(0.0, 1.0, 21))
    velocity[1:-1, 0] = 0.05 * (-1.0) ** np.arange(19)
    nodes, segments = uniform_chain(points, density=DENSITY, ea=EA, rest_length=LENGTH / 20, velocities=velocity,
                                    fixed=(0, -1))
    energies = []
    for evaluations in (1, 2):
        num = numerics(1.0, integrator="verlet")
        num["verlet_evaluations"] = evaluations
        energies.append(rtns.simulate(config(nodes, segments, num=num)).summary()["energy"])
    one, two = energies
    assert one["kinetic_change_J"] == pytest.approx(two["kinetic_change_J"], rel=1e-9)
    assert one["residual_J"] == pytest.approx(two["residual_J"], abs=1e-9)
    kinetic = 0.5 * sum(n["mass_kg"] * (n["vx_mps"] ** 2 + n["vy_mps"] ** 2) for n in nodes)
    assert abs(one["residual_J"]) < 0.05 * kinetic


def _increfs(dispatcher, name, past_entry):
    """NRT_incref calls in function ``name``'s own body in a compiled dispatcher's LLVM IR (``past_entry``:
    outside its entry block)."""
    ir = dispatcher.inspect_llvm(dispatcher.signatures[0])
    bodies = re.split(r"\ndefine [^\n]*?@(\"?[\w.$]+\"?)\(", ir)
    for symbol, body in zip(bodies[1::2], bodies[2::2]):
        if name in symbol and not symbol.startswith(("_ZN7cpython", "cfunc")):
            blocks = re.split(r"\n(?=[\w.\-]+:)", body.split("\n}\n")[0])[1:]
            return sum(block.count("@NRT_incref") for block in blocks
                       if not (past_entry and block.startswith("entry:")))
    raise AssertionError(f"{name} not in the IR")


def test_a_step_counts_no_array_references():
    """Numba's runtime counts an array's references (an atomic add, then a subtract) where its IR binds the
    array to a new name and its pruning pass cannot pair the two, and on every call for every array passed.
    An inlined power-booking helper that took the model and branched did that at every element and took half
    of a flight's time, the calls another 19 % (docs/modelling-log.md, fourteenth session). Recompiled here:
    the element loops of the evaluation and of the power's move count references on entry only even with the
    runtime on, and a Verlet step, compiled as shipped (without the runtime), counts none."""
    import numba

    from rtns.core import equations, integrators
    from rtns.simulation import assemble, initial_state

    system, model, step = assemble(_stiff_and_soft_line("verlet", sub_stepped=["stiff"], soft_damping_ratio=0.1))
    y = initial_state(system)
    kind, n = system.node_kind.copy(), system.n_nodes
    peak, branch, latches = np.zeros(n - 1), np.zeros(n - 1), np.zeros(2, dtype=np.int64)
    parts = np.zeros_like(system.branch_stiffness)
    w = integrators.new_work(model, y.size, step.dt, step.substeps)
    forces = numba.njit(fastmath=equations.FAST_MATH)(equations.element_forces.py_func)
    forces(model, w.pos, w.vel, kind, peak, branch, latches, w.sub_step_work, w.node_force, w.tension, w.strain,
           w.power[0])
    moved = numba.njit(integrators._element_power_at_kicked_velocities.py_func)
    moved(model, y, kind, peak, branch, latches, w, w.k3)
    assert _increfs(forces, "element_forces", past_entry=True) == 0
    assert _increfs(moved, "_element_power_at_kicked_velocities", past_entry=True) == 0
    options = {k: v for k, v in integrators.verlet_step.targetoptions.items() if k not in ("cache", "nopython")}
    shipped = numba.njit(**options)(integrators.verlet_step.py_func)
    integrators.evaluate(model, 0.0, y, kind, peak, branch, latches, w.k1, w, 0)
    energy = np.zeros(integrators.N_ENERGY)
    shipped(model, 0.0, step.dt, step.substeps, y, kind, peak, branch, parts, latches, w, energy, True)
    assert _increfs(shipped, "verlet_step", past_entry=False) == 0
