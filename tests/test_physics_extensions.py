"""Physics the paper lacks (model = "full"): tension law with load memory, material damping, aerodynamics,
ground contact, payout from the container, launch rail, energy account, bad physics input, rest detection.

Each test states a physical result that is known independently of rtns (a closed form, a conservation law,
a classical formula) and checks the code against it with a tolerance whose reason is given beside it. Kernels
are called directly where a full run would only blur the check; runs use small systems and short times.
"""

from __future__ import annotations

import json
import math

import numpy as np
import scipy.integrate
import scipy.linalg
import pytest
import xarray as xr

import rtns
from rtns.cli import main
from rtns.config.schema import MemoryLaw, PaperHysteresisLaw
from rtns.core import integrators, kinds
from rtns.core.equations import N_LATCHES, N_POWER, P_AERO, P_DAMPING, P_ELASTIC, ROCKET_DOF, Mouth, element_forces
from rtns.physics.aerodynamics import line_drag, quadratic_drag, rocket_aerodynamics, wind_at
from rtns.physics.ground import ground_force
from rtns.physics.tension import (LINEAR, MEMORY, PAPER_HYSTERESIS, energy_at_peak, law_arrays, loss_factor,
                                  maxwell_branch, relaxation_spectrum, stored_energy, tension)
from rtns.simulation import initial_state, make_model
from chains import lone_rocket, numerics, rocket

G = 9.80665


# --- helpers ------------------------------------------------------------------------------------------------


def memory_params(toe=0.01, ratio=None) -> tuple[float, ...]:
    """The kernel's parameter row of a memory law, through the same mapping a configuration takes."""
    law = MemoryLaw(toe_strain=toe) if ratio is None else MemoryLaw(toe_strain=toe, unloading_stress_ratio=ratio)
    law_id, row = law_arrays(law)
    assert law_id == MEMORY
    return tuple(float(v) for v in row)


def backbone_closed(ea, toe, eps):
    """First-loading curve written from its definition (independent of the kernel)."""
    eps = np.asarray(eps, float)
    return np.where(eps <= 0, 0.0, np.where(eps < toe, ea * eps**2 / (2 * toe), ea * (eps - toe / 2)))


def backbone_integral(ea, toe, eps):
    """∫0^ε T_b dε' in closed form: EA ε³/(6ε_t) in the toe, then EA[ε_t²/6 + (ε²−ε_t²)/2 − ε_t(ε−ε_t)/2]."""
    if eps <= toe:
        return ea * eps**3 / (6 * toe)
    return ea * (toe**2 / 6 + (eps**2 - toe**2) / 2 - toe * (eps - toe) / 2)


def unloading_fraction(r, a):
    """The unloading curve's shape, T_u / T_peak = (1 + a) r² / (1 + a r), written from its definition."""
    r = np.asarray(r, float)
    return (1 + a) * r**2 / (1 + a * r)


def unloading_integral(r, a):
    """∫0^r of that shape, by quadrature (independent of the kernel's closed form)."""
    return scipy.integrate.quad(lambda x: float(unloading_fraction(x, a)), 0.0, r, epsabs=0, epsrel=1e-13)[0]


def cycle_dissipation(ea, toe, a, peak):
    """Energy per unit rest length lost by loading virgin material to ε_p and unloading to slack:
    ∫0^εp T_b dε − T_b(εp)·εp·∫0^1 f."""
    return backbone_integral(ea, toe, peak) - float(backbone_closed(ea, toe, peak)) * peak * unloading_integral(1, a)


def drive(law_id, params, ea, path):
    """Tensions along a prescribed strain path, with the peak strain updated as the integrator does (the
    tension of a state uses the peak reached before it, then the peak takes the state's strain)."""
    peak = 0.0
    out = np.empty(len(path))
    for k, eps in enumerate(path):
        rate = 0.0 if k == 0 else (eps - path[k - 1])
        out[k] = tension(law_id, params, ea, eps, rate, peak)
        peak = max(peak, eps)
    return out


def loop_work(path, force):
    """∮ T dε by the trapezoid rule along the path (positive: energy taken in by the element)."""
    return float(np.sum(0.5 * (force[1:] + force[:-1]) * np.diff(path)))


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def write_toml(path, data: dict):
    """A configuration dict as TOML (every table inline: valid TOML, no writer package needed)."""
    path.write_text("\n".join(f"{k} = {toml_value(v)}" for k, v in data.items()) + "\n")
    return path


def section(name, length, density, ea, **extra) -> dict:
    """A line section with the given axial stiffness EA (N): area 1 mm², modulus EA/1e3 GPa."""
    return dict(name=name, length_m=float(length), linear_density_kg_per_m=float(density), area_mm2=1.0,
                modulus_GPa=ea / 1e3, **extra)


def energy_of(result) -> dict:
    return result.summary()["energy"]


def rocket_accelerations_at_start(cfg) -> np.ndarray:
    """(θ̈0, ẍ0, ÿ0) of the rocket at t = 0 from the kernel's right-hand side (rtns.core.equations.derivatives)
    on the Model that rtns builds from the configuration, off any launch rail."""
    system = rtns.build_system(cfg)
    model = make_model(cfg, system)
    y = initial_state(system)
    rates = np.empty_like(y)
    zeros = np.zeros(system.n_nodes - 1)
    integrators.evaluate(model, 0.0, y, system.node_kind.copy(), zeros, zeros, np.zeros(N_LATCHES, dtype=np.int64),
                         rates, integrators.new_work(model, y.size), 0)
    ndof = y.size // 2
    return rates[ndof:ndof + ROCKET_DOF]


# --- 1. tension law with load memory ------------------------------------------------------------------------

EA = 1.0e5
TOE = 0.01
A_FIG6 = law_arrays(MemoryLaw())[1][1]  # the schema's default: f(1/3) = 1/10, so a = −1/7


def test_memory_law_is_continuous_and_ignores_the_sign_of_the_strain_rate():
    p = memory_params(TOE)
    rng = np.random.default_rng(1)
    for _ in range(200):
        peak = rng.uniform(0.0, 0.08)
        eps = rng.uniform(-0.01, 0.1)
        # same strain and peak: the same tension whatever dl/dt (no branch switch at rest, unlike eq. 41)
        assert tension(MEMORY, p, EA, eps, +1.0, peak) == tension(MEMORY, p, EA, eps, -1.0, peak)
        assert tension(MEMORY, p, EA, eps, 0.0, peak) == tension(MEMORY, p, EA, eps, +1.0, peak)
    # no jump where the curves meet: at the toe's end, at the peak (unloading curve = backbone there), at 0.
    # Across ±δ (δ = 1e-9) a continuous curve changes by at most δ times its slopes there: EA on the backbone,
    # f'(1)·T_b(ε_p)/ε_p = (2 + a)/(1 + a)·T_b(ε_p)/ε_p (up to 2.2·EA here) at the top of the unloading curve;
    # a jump would be ~T_b.
    d = 1e-9
    for peak in (0.004, TOE, 0.03, 0.06):
        below = tension(MEMORY, p, EA, peak - d, -1.0, peak)
        above = tension(MEMORY, p, EA, peak + d, +1.0, peak)
        slopes = EA + (2 + p[1]) / (1 + p[1]) * float(backbone_closed(EA, TOE, peak)) / peak
        assert abs(above - below) <= 1.01 * slopes * d
        assert tension(MEMORY, p, EA, peak, -1.0, peak) == pytest.approx(float(backbone_closed(EA, TOE, peak)),
                                                                          rel=1e-14)
    assert abs(tension(MEMORY, p, EA, TOE + d, 1.0, 0.0) - tension(MEMORY, p, EA, TOE - d, 1.0, 0.0)) <= 2 * EA * d
    assert tension(MEMORY, p, EA, 1e-12, 1.0, 0.05) >= 0.0
    assert tension(MEMORY, p, EA, -0.01, 1.0, 0.05) == 0.0  # slack: tension only
    assert tension(MEMORY, p, EA, 0.0, 1.0, 0.05) == 0.0


def test_memory_law_toe_slope_rises_from_zero_to_EA():
    p = memory_params(TOE)

    def slope(eps, h=1e-7):  # central difference on virgin material (peak 0: the backbone)
        return (tension(MEMORY, p, EA, eps + h, 1.0, 0.0) - tension(MEMORY, p, EA, eps - h, 1.0, 0.0)) / (2 * h)

    # quadratic toe: dT/dε = EA·ε/ε_t, exact for a central difference on a parabola (round-off ~1e-6 rel.)
    assert slope(2e-7) / EA < 1e-4  # → 0 at zero strain
    for eps in (0.001, 0.005, 0.009):
        assert slope(eps) == pytest.approx(EA * eps / TOE, rel=1e-6)
    for eps in (0.0101, 0.02, 0.1):  # linear beyond the toe: slope EA
        assert slope(eps) == pytest.approx(EA, rel=1e-6)
    # and the backbone itself is the closed form (offset ε_t/2 beyond the toe)
    eps = np.linspace(-0.01, 0.1, 111)
    kernel = np.array([tension(MEMORY, p, EA, e, 1.0, 0.0) for e in eps])
    np.testing.assert_allclose(kernel, backbone_closed(EA, TOE, eps), rtol=1e-13, atol=1e-9)


def test_memory_law_figure6_cycles_one_tenth_at_one_third_and_back_on_the_backbone():
    p = memory_params(TOE)
    a = p[1]
    assert a == pytest.approx(-1 / 7, rel=1e-12)
    # Figure 6: load–unload cycles to increasing peaks, each from slack
    peaks = (0.005, 0.02, 0.04, 0.06)  # the first stays inside the toe
    legs = 4001
    path = np.concatenate([np.concatenate([np.linspace(0, ep, legs), np.linspace(ep, 0, legs)[1:]])
                           for ep in peaks])
    force = drive(MEMORY, p, EA, path)
    start = 0
    previous_peak = 0.0
    for ep in peaks:
        load = slice(start, start + legs)
        unload = slice(start + legs - 1, start + 2 * legs - 1)
        eps_l, t_l = path[load], force[load]
        eps_u, t_u = path[unload], force[unload]
        t_peak = float(backbone_closed(EA, TOE, ep))
        # reloading: the previous unloading curve up to the previous peak, then the backbone (to round-off)
        old = eps_l <= previous_peak
        if previous_peak > 0:
            t_prev = float(backbone_closed(EA, TOE, previous_peak))
            np.testing.assert_allclose(t_l[old], t_prev * unloading_fraction(eps_l[old] / previous_peak, a),
                                       rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(t_l[~old], backbone_closed(EA, TOE, eps_l[~old]), rtol=1e-12, atol=1e-9)
        assert t_l[-1] == pytest.approx(t_peak, rel=1e-12)  # back on the backbone at ε_p
        # unloading: T_peak·f(ε/ε_p), a tenth of the peak tension at a third of the peak strain (Figure 6)
        np.testing.assert_allclose(t_u, t_peak * unloading_fraction(eps_u / ep, a), rtol=1e-12, atol=1e-9)
        assert tension(MEMORY, p, EA, ep / 3, -1.0, ep) / t_peak == pytest.approx(0.1, rel=1e-12)
        assert np.all(t_u <= backbone_closed(EA, TOE, eps_u) + 1e-9)  # unloading below loading
        # the cycle's dissipation: the loop integral against the closed form (trapezoid error ~ h² ~ 1e-7 rel.)
        work = loop_work(path[start : start + 2 * legs - 1], force[start : start + 2 * legs - 1])
        expected = cycle_dissipation(EA, TOE, a, ep) - cycle_dissipation(EA, TOE, a, previous_peak)
        assert work == pytest.approx(expected, rel=1e-5)
        assert work > 0
        start += 2 * legs - 1
        previous_peak = ep
    # the first cycle from virgin material is exactly ∫T_b − T_b(εp)εp∫f; check it on its own too
    first = np.concatenate([np.linspace(0, 0.03, legs), np.linspace(0.03, 0, legs)[1:]])
    assert loop_work(first, drive(MEMORY, p, EA, first)) == pytest.approx(
        backbone_integral(EA, TOE, 0.03) - EA * (0.03 - TOE / 2) * 0.03 * unloading_integral(1, a), rel=1e-5
    )
    # a cycle below the peak already reached loses nothing: reloading retraces the unloading curve
    sub = np.concatenate([np.linspace(0, 0.05, legs), np.linspace(0.05, 0.0, legs)[1:],
                          np.linspace(0.0, 0.04, legs)[1:], np.linspace(0.04, 0.0, legs)[1:]])
    f = drive(MEMORY, p, EA, sub)
    second = slice(2 * legs - 2, None)
    assert abs(loop_work(sub[second], f[second])) < 1e-9 * EA * 0.05**2


def test_memory_law_stored_energy_is_the_area_under_the_unloading_curve():
    p = memory_params(TOE)
    a = p[1]
    cases = [  # (strain, peak before this state, rest length)
        (0.03, 0.05, 0.4), (0.05, 0.05, 0.25), (0.004, 0.008, 1.0), (0.006, 0.003, 0.5),  # last: new peak
        (0.02, 0.0, 0.3), (-0.01, 0.04, 0.2), (0.0, 0.0, 0.2),
    ]
    strain = np.array([c[0] for c in cases])
    peak = np.array([c[1] for c in cases])
    rest = np.array([c[2] for c in cases])
    m = len(cases)
    law_id = np.full(m, MEMORY)
    params = np.tile(np.array(p), (m, 1))
    stiffness = np.full(m, EA)
    energy = stored_energy(law_id, params, stiffness, rest, strain, peak)
    for k, (eps, pk, l0) in enumerate(cases):
        top = max(pk, eps)  # the present strain counts towards the peak
        if eps <= 0:
            assert energy[k] == 0.0
            continue
        grid = np.linspace(0.0, eps, 20001)
        unloading = np.array([tension(MEMORY, p, EA, e, -1.0, top) for e in grid])
        numeric = l0 * float(np.sum(0.5 * (unloading[1:] + unloading[:-1]) * np.diff(grid)))
        assert energy[k] == pytest.approx(numeric, rel=1e-6)  # trapezoid error ~ (1/20000)² relative
        assert energy[k] == pytest.approx(l0 * float(backbone_closed(EA, TOE, top)) * top
                                          * unloading_integral(eps / top, a), rel=1e-10)
    # linear and eq. (41) elements: ½EAε²l0 (the loading branch)
    lin = stored_energy(np.array([LINEAR, PAPER_HYSTERESIS]), np.zeros((2, 4)), np.full(2, EA), np.full(2, 0.5),
                        np.array([0.02, 0.02]), np.zeros(2))
    np.testing.assert_allclose(lin, 0.5 * EA * 0.02**2 * 0.5, rtol=1e-14)


@pytest.mark.parametrize("rounding", [0.1, 0.3, 0.6])
def test_memory_law_with_a_rounded_tip_leaves_the_peak_along_the_backbone(rounding):
    """tension_law.tip_rounding = w: below the peak the law blends from the backbone into the unloading curve
    over (1 − w)·ε_p … ε_p, so its slope just below a peak is the backbone's (C¹; the pointed tip, w = 0, has
    f'(1)·T_b(ε_p)/ε_p there, 1.3 × the toe's slope inside the toe and up to 2.2 × EA beyond it), equal to the
    pointed law below (1 − w)·ε_p, Figure 6's tenth at a third of the strain kept, and always between the
    unloading curve and the backbone; the energy it gives back is the area under it."""
    rounded = tuple(float(v) for v in law_arrays(MemoryLaw(toe_strain=TOE, tip_rounding=rounding))[1])
    pointed = memory_params(TOE)
    h = 1e-9
    for peak in (0.004, TOE, 0.03, 0.06):
        t_peak = float(backbone_closed(EA, TOE, peak))
        backbone_slope = EA * min(peak / TOE, 1.0)

        def slope_below(p):
            return (t_peak - tension(MEMORY, p, EA, peak - h, -1.0, peak)) / h

        assert slope_below(rounded) == pytest.approx(backbone_slope, rel=1e-4)
        assert slope_below(pointed) > 1.05 * backbone_slope
        assert tension(MEMORY, rounded, EA, peak / 3, -1.0, peak) / t_peak == pytest.approx(0.1, rel=1e-12)
        eps = np.linspace(0.0, peak, 301)
        r_force = np.array([tension(MEMORY, rounded, EA, e, -1.0, peak) for e in eps])
        p_force = np.array([tension(MEMORY, pointed, EA, e, -1.0, peak) for e in eps])
        below = eps <= (1.0 - rounding) * peak
        np.testing.assert_array_equal(r_force[below], p_force[below])
        assert np.all(r_force >= p_force - 1e-9) and np.all(r_force <= backbone_closed(EA, TOE, eps) + 1e-9)
        assert np.all(np.diff(r_force) >= 0.0)
        # the stored energy, at and below the peak, against quadrature of the kernel's own tension
        for strain in (peak, (1.0 - 0.5 * rounding) * peak, 0.5 * peak):
            numeric = scipy.integrate.quad(lambda e: tension(MEMORY, rounded, EA, e, -1.0, peak), 0.0, strain,
                                           points=[TOE] if TOE < strain else None, limit=200, epsabs=0.0,
                                           epsrel=1e-12)[0]
            stored = stored_energy(np.array([MEMORY]), np.array([rounded]), np.array([EA]), np.array([0.5]),
                                   np.array([strain]), np.array([peak]))[0]
            assert stored == pytest.approx(0.5 * numeric, rel=1e-9)
        assert energy_at_peak(MEMORY, rounded, EA, 0.5, peak) == pytest.approx(
            stored_energy(np.array([MEMORY]), np.array([rounded]), np.array([EA]), np.array([0.5]),
                          np.array([peak]), np.array([peak]))[0], rel=1e-12)


def rocket_on_one_element(law: dict, *, zeta=0.0, f_ref=10.0, f_sys=10.0, strain_static=0.01, t_end=0.5,
                          rocket_mass=10.0, length=1.0, density=0.1, damping_band_hz=None):
    """A rocket, no gravity, towing one element from its tail to a fixing point straight behind: along the
    axis, so no moment; node 0 rides with the rocket, node 1 is fixed: an exact one-degree-of-freedom
    oscillator of mass M + ½ρL and stiffness EA/L. A constant thrust F = EA·ε_s from rest at zero strain is
    a step load: the strain overshoots to 2ε_s undamped, exp(−πζ/√(1−ζ²)) less with damping ratio ζ."""
    md = 0.5 * density * length
    ea = (2 * math.pi * f_sys) ** 2 * (rocket_mass + md) * length
    data = dict(
        model="full", name="one-element",
        rocket=dict(mass_kg=rocket_mass, moment_of_inertia_kg_m2=1.0, centroid_to_tail_m=0.25, launch_angle_deg=0.0,
                    centroid_x_m=0.0, centroid_y_m=1.0),
        thrust=dict(kind="constant", thrust_N=strain_static * ea, burn_time_s=10.0),
        environment=dict(gravity_mps2=0.0),
        sections=[section("line", length, density, ea, segment_length_m=length, tension_law=law,
                          damping_ratio=zeta, damping_reference_frequency_hz=f_ref, damping_band_hz=damping_band_hz)],
        fixing_point=dict(x_m=-0.25 - length, y_m=1.0),
        numerics=dict(t_end_s=t_end, output_interval_s=1e-4, stop_at_landing=False),
    )
    return rtns.load_config(data), ea


@pytest.mark.parametrize("rounding", [0.0, 0.3])
def test_memory_law_run_books_the_cycle_area_as_hysteresis(rounding):
    # step load on the one-element oscillator: the first stretch follows the backbone to a peak ε_p, every
    # later swing stays on the elastic unloading curve, so the run dissipates exactly l0·[∫T_b − T_b εp ∫f]
    # (with a rounded tip, the area under its rounded curve instead of T_b εp ∫f)
    cfg, ea = rocket_on_one_element({"kind": "memory", "toe_strain": 0.01, "tip_rounding": rounding},
                                    strain_static=0.02)
    result = rtns.simulate(cfg)
    ds = result.dataset
    strain = (ds.rocket_x.values - ds.rocket_x.values[0]) / 1.0
    peak = float(strain.max())  # sampled every 0.1 ms, ω = 63 /s: the sampled peak is low by ~(ωΔt)²/2 = 2e-5
    row = tuple(float(v) for v in law_arrays(MemoryLaw(toe_strain=0.01, tip_rounding=rounding))[1])
    expected = 1.0 * (backbone_integral(ea, 0.01, peak) - energy_at_peak(MEMORY, row, ea, 1.0, peak))
    if rounding == 0.0:
        assert expected == pytest.approx(cycle_dissipation(ea, 0.01, A_FIG6, peak), rel=1e-12)
    e = energy_of(result)
    assert e["hysteresis_dissipated_J"] == pytest.approx(expected, rel=1e-3)
    assert abs(e["residual_fraction_of_thrust_work"]) < 1e-6  # RK4 at 1e-4 s on a 0.1 s period
    # the backbone carried it past the linear law's 2ε_s peak: the toe makes the first loading softer
    assert peak > 2 * 0.02


# --- 2. the paper's hysteresis law (eq. 41) -----------------------------------------------------------------


def test_paper_hysteresis_law_branches():
    law_id, row = law_arrays(PaperHysteresisLaw(hysteresis_coefficient=0.37))
    assert law_id == PAPER_HYSTERESIS
    p = tuple(float(v) for v in row)
    for eps in (1e-6, 0.01, 0.05):
        assert tension(law_id, p, EA, eps, +0.3, 0.0) == pytest.approx(EA * eps, rel=1e-15)  # stretching
        assert tension(law_id, p, EA, eps, 0.0, 0.0) == pytest.approx(EA * eps, rel=1e-15)  # dl/dt ≥ 0
        assert tension(law_id, p, EA, eps, -0.3, 0.0) == pytest.approx(0.37 * EA * eps, rel=1e-15)  # contracting
        assert tension(law_id, p, EA, eps, -0.3, 1.0) == pytest.approx(0.37 * EA * eps, rel=1e-15)  # no memory
    for rate in (-1.0, 0.0, 1.0):
        assert tension(law_id, p, EA, -0.02, rate, 0.0) == 0.0  # slack
        assert tension(LINEAR, (0.0,) * 4, EA, -0.02, rate, 0.0) == 0.0
    assert tension(LINEAR, (0.0,) * 4, EA, 0.02, -1.0, 0.0) == pytest.approx(EA * 0.02, rel=1e-15)


# --- 3. material damping ------------------------------------------------------------------------------------


@pytest.mark.parametrize("zeta", [0.01, 0.1, 0.3])
def test_maxwell_branch_loss_peaks_at_the_reference_frequency_with_the_damping_ratio(zeta):
    # complex modulus of the standard linear solid, E*/EA = 1 + k·iωτ/(1 + iωτ): tan δ = 2ζ at 75 Hz, its peak
    k, tau = maxwell_branch(zeta, 75.0)
    omega = 2 * math.pi * 75.0 * np.array([0.5, 0.9, 1.0, 1.1, 2.0])
    modulus = 1 + k * 1j * omega * tau / (1 + 1j * omega * tau)
    tan_delta = modulus.imag / modulus.real
    assert tan_delta[2] == pytest.approx(2 * zeta, rel=1e-12)
    assert np.all(tan_delta[[0, 1, 3, 4]] < tan_delta[2])


@pytest.mark.parametrize("zeta", [0.01, 0.05, 0.1, 0.3])
@pytest.mark.parametrize("band", [(5.0, 5000.0), (10.0, 100.0), (0.1, 1e5)])
def test_prony_series_holds_the_damping_ratio_across_its_band(zeta, band):
    k, tau = relaxation_spectrum(zeta, 75.0, band)
    assert np.all(k >= 0) and k.size == math.ceil(2 * math.log10(band[1] / band[0])) + 2
    inside = np.geomspace(*band, 200)
    np.testing.assert_allclose(loss_factor(k, tau, inside) / 2, zeta, rtol=0.05)
    # a decade beyond either end the loss has fallen away, as a finite series must
    assert np.all(loss_factor(k, tau, [band[0] / 30, band[1] * 30]) / 2 < 0.6 * zeta)
    # Kramers-Kronig: constant loss tan(πγ) = 2ζ comes with a modulus rising as f^(2γ) (Kjartansson 1979)
    def storage(f):
        wt = 2 * math.pi * f * tau
        return 1 + (k * wt**2 / (1 + wt**2)).sum()

    gamma = math.atan(2 * zeta) / math.pi
    assert storage(band[1]) / storage(band[0]) == pytest.approx((band[1] / band[0]) ** (2 * gamma), rel=0.1)


def test_relaxation_spectrum_without_a_band_is_the_single_peak():
    k, tau = relaxation_spectrum(0.1, 75.0)
    assert (k[0], tau[0]) == maxwell_branch(0.1, 75.0)
    k, _ = relaxation_spectrum(0.0, 75.0, (5.0, 5000.0))
    assert np.all(k == 0)  # no damping, no branch


def _linear_modes(cfg, ea):
    """State matrix of the one-element oscillator with its branches j (linear law, always taut): states
    (x, v, T_1 … T_K), m ẍ = F − (EA/L)·x − Σ T_j, dT_j/dt = k_j·ẋ − T_j/τ_j; and the forcing vector."""
    system = rtns.build_system(cfg)
    m = cfg.rocket.mass_kg + system.node_mass[0]
    kb, tau = system.branch_stiffness[0], system.branch_time[0]
    size = 2 + kb.size
    a = np.zeros((size, size))
    a[0, 1] = 1.0
    a[1, 0], a[1, 2:] = -ea / cfg.sections[0].length_m / m, -1.0 / m
    a[2:, 1] = kb
    a[2:, 2:] = np.diag(-1.0 / tau)
    forcing = np.zeros(size)
    forcing[1] = cfg.thrust.thrust_N / m
    return a, forcing


def _step_response(cfg, ea, times):
    """Exact step response of the one-element oscillator from rest."""
    a, forcing = _linear_modes(cfg, ea)
    particular = np.linalg.solve(a, -forcing)  # the static state
    return np.array([(scipy.linalg.expm(a * t) @ (-particular) + particular)[0] for t in times])


def _modal_damping_ratio(cfg, ea) -> float:
    a, _ = _linear_modes(cfg, ea)
    mode = max(np.linalg.eigvals(a), key=lambda s: s.imag)  # the oscillatory pair
    return -mode.real / abs(mode)


@pytest.mark.parametrize("f_sys", [10.0, 1000.0])
def test_a_broadband_material_damps_a_mode_at_its_damping_ratio_wherever_it_lies_in_the_band(f_sys):
    broadband, ea = rocket_on_one_element({"kind": "linear"}, zeta=0.05, f_sys=f_sys, rocket_mass=0.1,
                                          damping_band_hz=[5.0, 5000.0])
    assert _modal_damping_ratio(broadband, ea) == pytest.approx(0.05, rel=0.15)
    # one Maxwell peak at 75 Hz (the shipped belts' spectrum) damps a mode a decade away far less
    peak, ea = rocket_on_one_element({"kind": "linear"}, zeta=0.05, f_ref=75.0, f_sys=f_sys, rocket_mass=0.1)
    assert _modal_damping_ratio(peak, ea) < 0.35 * 0.05


@pytest.mark.parametrize("spectrum", [dict(f_ref=10.0), dict(damping_band_hz=[1.0, 100.0])], ids=["peak", "band"])
def test_viscoelastic_branch_step_response_converges_at_first_order_to_the_exact_solution(spectrum):
    # the branches are advanced by backward Euler after each RK4 step (rtns.core.damping): first order in dt
    cfg, ea = rocket_on_one_element({"kind": "linear"}, zeta=0.1, f_sys=10.0, t_end=0.3, **spectrum)
    errors = []
    for dt in (1e-4, 5e-5):
        run = rtns.simulate(cfg.model_copy(update={"numerics": cfg.numerics.model_copy(update={"dt_s": dt})}))
        ds = run.dataset
        x = ds.rocket_x.values - ds.rocket_x.values[0]
        exact = _step_response(cfg, ea, ds.time.values)
        errors.append(np.max(np.abs(x - exact)) / np.max(np.abs(exact)))
        e = energy_of(run)
        assert e["damping_dissipated_J"] > 0.0
        # the account closes to round-off with the energy the branches still hold counted as stored (left out,
        # the residual is that energy: 0.2 % of the dissipation with one branch, 2.7 % with the band)
        assert e["viscoelastic_stored_J"] > 0.0
        assert abs(e["residual_J"]) < 1e-9 * e["damping_dissipated_J"]
    # an undamped oscillator would overshoot to 2ε_s; the branch damps it, and the error halves with dt
    assert errors[1] < 3e-3
    assert 1.7 < errors[0] / errors[1] < 2.3


@pytest.fixture(scope="module")
def two_node_model():
    """The kernels' Model of a two-node chain (node 0 fixed, node 1 free), fields replaced per test."""
    data = dict(model="full",
                chain=dict(nodes=[dict(mass_kg=0.0, x_m=0.0, y_m=0.0, fixed=True), dict(mass_kg=2.0, x_m=1.0, y_m=0.0)],
                           segments=[dict(ea_N=EA, rest_length_m=1.0)]),
                environment=dict(gravity_mps2=0.0), numerics=dict(t_end_s=0.1))
    cfg = rtns.load_config(data)
    system = rtns.build_system(cfg)
    return make_model(cfg, system), system


def run_element_forces(model, pos, vel, kind=(kinds.FIXED, kinds.FREE), peak=0.0, branch=0.0, latches=(0, 0)):
    n = len(pos)
    node_force = np.zeros((n, 2))
    t = np.zeros(n - 1)
    s = np.zeros(n - 1)
    power = np.zeros(N_POWER)
    element_forces(model, np.asarray(pos, float), np.asarray(vel, float), np.asarray(kind, dtype=np.int64),
                   np.full(n - 1, peak), np.full(n - 1, branch), np.array(latches, dtype=np.int64),
                   np.zeros(n - 1, dtype=bool), node_force, t, s, power)
    return node_force, t, power


def test_the_element_leaving_the_mouth_is_tied_to_the_pile_until_the_line_breaks_away(two_node_model):
    """Latched: an ordinary element of the tie's rest length, its pull capped at the holding force (static
    friction); unlatched: the payout's hold-back H·min(1, v/v_slip) + λ·v², whatever its length: nothing
    when the line stops or goes back in."""
    model, _ = two_node_model
    hold, tie, density = 5.0, 0.4, 0.5
    slip = 0.05
    model = model._replace(mouth=Mouth(0.0, 0.0, hold, tie, slip), linear_density=np.array([density]))
    kind = (kinds.FREE, kinds.STOWED)
    for length, vx in ((0.39, 0.0), (0.4 + 1e-6, 0.0), (0.4 + 1e-5, -3.0), (0.5, 2.0), (0.45, 0.02)):
        pos, vel = [[0, 0], [length, 0]], [[-vx, 0], [0, 0]]  # the free node 0 moves away from the pile at vx
        stuck = min(max(EA * (length - tie) / tie, 0.0), hold)
        _, t, _ = run_element_forces(model, pos, vel, kind=kind, latches=(0, 1))
        assert t[0] == pytest.approx(stuck, rel=1e-12, abs=1e-12)
        _, t, _ = run_element_forces(model, pos, vel, kind=kind, latches=(0, 0))
        v = max(vx, 0.0)
        assert t[0] == pytest.approx(hold * min(1.0, v / slip) + density * v**2, rel=1e-12, abs=1e-12)


def test_element_loop_adds_the_branch_force_while_taut_and_never_pushes(two_node_model):
    model, _ = two_node_model
    rng = np.random.default_rng(7)
    for _ in range(300):
        eps = rng.uniform(-0.02, 0.02)
        vx = rng.uniform(-100.0, 100.0)
        branch = rng.uniform(-3000.0, 3000.0)
        force, t, power = run_element_forces(model, [[0, 0], [1 + eps, 0]], [[0, 0], [vx, 0]], branch=branch)
        expected = max(0.0, EA * eps + branch) if eps > 0 else 0.0  # slack: the branch carries nothing
        assert t[0] == pytest.approx(expected, rel=1e-12, abs=1e-9)
        assert force[1, 0] == pytest.approx(-expected, rel=1e-12, abs=1e-9)  # pulls the free node back
        # the elastic power is EAε·ε̇; the branch's share of the tension is booked as damping work
        assert power[P_ELASTIC] == pytest.approx(EA * max(eps, 0.0) * vx, rel=1e-12, abs=1e-9)
        assert power[P_DAMPING] == pytest.approx(-(expected - EA * max(eps, 0.0)) * vx, rel=1e-9, abs=1e-9)


# --- 4. aerodynamics ----------------------------------------------------------------------------------------

RHO = 1.225
D = 0.075
S = math.pi * D**2 / 4
CA, CNA, XCP = 0.5, 10.0, 0.10


def aero(theta, omega, vx, vy, wind=0.0, c_mq=0.0, xcp=XCP):
    return rocket_aerodynamics(theta, omega, vx, vy, wind, 0.5 * RHO, S, D, CA, CNA, xcp, c_mq)


def test_rocket_axial_drag_opposes_axial_motion_with_half_rho_S_CA_v2():
    for theta in (0.0, 0.3, -0.7, 2.0):
        for v in (5.0, 40.0):
            c, s = math.cos(theta), math.sin(theta)
            fx, fy, m = aero(theta, 0.0, v * c, v * s)
            # along the axis, backwards, no normal force and no moment at zero angle of attack
            assert fx == pytest.approx(-0.5 * RHO * S * CA * v**2 * c, rel=1e-12, abs=1e-12)
            assert fy == pytest.approx(-0.5 * RHO * S * CA * v**2 * s, rel=1e-12, abs=1e-12)
            assert m == pytest.approx(0.0, abs=1e-12)
    # flying backwards the drag still opposes the motion
    fx, _, _ = aero(0.0, 0.0, -10.0, 0.0)
    assert fx == pytest.approx(+0.5 * RHO * S * CA * 100.0, rel=1e-12)


def test_rocket_normal_force_at_angle_of_attack_gives_a_restoring_moment():
    v = 30.0
    for alpha_deg in (2.0, 5.0, 15.0):
        alpha = math.radians(alpha_deg)
        # velocity along +x, nose pitched up by α above it
        fx, fy, m = aero(alpha, 0.0, v, 0.0)
        normal = 0.5 * RHO * S * CNA * v**2 * math.sin(alpha)  # C_N = C_Nα sin α on |v|²
        axial = 0.5 * RHO * S * CA * v**2 * math.cos(alpha)
        # normal force along the body normal (−sin θ, cos θ): lift up; axial drag along −axis
        assert fy == pytest.approx(normal * math.cos(alpha) - axial * math.sin(alpha), rel=1e-12)
        assert fx == pytest.approx(-normal * math.sin(alpha) - axial * math.cos(alpha), rel=1e-12)
        assert m == pytest.approx(-XCP * normal, rel=1e-12)  # nose-down: restoring, x_cp > 0 is stable
        assert m < 0
        # the same attitude below the velocity turns the moment round; a CP ahead of the centroid destabilises
        assert aero(-alpha, 0.0, v, 0.0)[2] == pytest.approx(-m, rel=1e-12)
        assert aero(alpha, 0.0, v, 0.0, xcp=-XCP)[2] > 0


def test_rocket_pitch_rate_is_damped_at_zero_angle_of_attack():
    v, omega = 30.0, 2.0  # rad/s; the CP moves at x_cp·ω = 0.2 m/s across the axis
    _, fy, m = aero(0.0, omega, v, 0.0)
    cp_speed = math.hypot(v, XCP * omega)
    expected = -0.5 * RHO * S * CNA * cp_speed * XCP**2 * omega  # fins' damping: −½ρSC_Nα|v_cp| x_cp² ω
    assert m == pytest.approx(expected, rel=1e-12)
    assert m < 0 and aero(0.0, -omega, v, 0.0)[2] > 0  # opposes the rate either way
    assert fy == pytest.approx(0.5 * RHO * S * CNA * cp_speed * XCP * omega, rel=1e-12)  # the CP's lift
    # the body's C_mq adds ¼ρ|v|S d² C_mq ω (the standard M = ½ρv²Sd·C_mq·ωd/(2v))
    c_mq = -20.0
    extra = aero(0.0, omega, v, 0.0, c_mq=c_mq)[2] - m
    assert extra == pytest.approx(0.25 * RHO * v * S * D**2 * c_mq * omega, rel=1e-12)


def test_rocket_aerodynamics_dissipates_in_still_air_and_is_frame_independent():
    rng = np.random.default_rng(3)
    for _ in range(500):
        theta, omega = rng.uniform(-math.pi, math.pi), rng.uniform(-20, 20)
        vx, vy = rng.uniform(-50, 50, size=2)
        fx, fy, m = aero(theta, omega, vx, vy, c_mq=-5.0)
        # F·v_C + M·ω = F_axial·v_axial + F_normal·v_cp,normal + C_mq term: each ≤ 0 in still air
        assert fx * vx + fy * vy + m * omega <= 1e-12
        # rotating the whole scene by φ rotates the force and leaves the moment
        phi = rng.uniform(-math.pi, math.pi)
        c, s = math.cos(phi), math.sin(phi)
        gx, gy, gm = aero(theta + phi, omega, c * vx - s * vy, s * vx + c * vy, c_mq=-5.0)
        assert gx == pytest.approx(c * fx - s * fy, rel=1e-9, abs=1e-9)
        assert gy == pytest.approx(s * fx + c * fy, rel=1e-9, abs=1e-9)
        assert gm == pytest.approx(m, rel=1e-9, abs=1e-9)
    # only the air velocity counts: a rocket at rest in a 10 m/s wind feels what one flying at −10 m/s does
    assert aero(0.3, 0.0, 0.0, 0.0, wind=10.0) == pytest.approx(aero(0.3, 0.0, -10.0, 0.0), rel=1e-14)


@pytest.mark.parametrize("alpha_deg", [0.0, 8.0])
def test_coasting_rocket_built_from_a_configuration_feels_its_axial_and_normal_force(alpha_deg):
    """Through the Model a configuration builds (rocket.aerodynamics → the kernel), not the aerodynamics
    function alone: a rocket coasting at v along +x, nose α above its velocity, no thrust, no gravity, slack
    line, feels the axial force −q·S·C_A·cos α along its axis and the normal force q·S·C_Nα·sin α across it
    (C_N = C_Nα·α for small α), q = ½ρv², the latter at the centre of pressure x_cp behind the centroid: its
    accelerations are F/m and, for the moment −x_cp·F_N, M/J."""
    v, mass, inertia = 30.0, 4.0, 0.5
    alpha = math.radians(alpha_deg)
    table = dict(reference_diameter_m=D, axial_force_coefficient=CA, normal_force_slope_per_rad=CNA,
                 centre_of_pressure_behind_centroid_m=XCP)
    r = dict(rocket(mass=mass, inertia=inertia, pitch_deg=alpha_deg, y=10.0, vx=v), aerodynamics=table)
    theta_dd, x_dd, y_dd = rocket_accelerations_at_start(lone_rocket(r, numerics(0.1), gravity=0.0,
                                                                     air_density=RHO))
    q = 0.5 * RHO * v**2
    area = math.pi * D**2 / 4
    axial = -q * area * CA * math.cos(alpha)
    normal = q * area * CNA * math.sin(alpha)
    c, s = math.cos(alpha), math.sin(alpha)
    scale = 1e-12 * q * area * CNA  # round-off on the larger of the two forces
    assert mass * x_dd == pytest.approx(axial * c - normal * s, rel=1e-12, abs=scale)
    assert mass * y_dd == pytest.approx(axial * s + normal * c, rel=1e-12, abs=scale)
    assert inertia * theta_dd == pytest.approx(-XCP * normal, rel=1e-12, abs=scale * XCP)
    # the case tells the two coefficients apart: at zero incidence the drag alone, 20 times smaller than
    # C_Nα's q·S; at 8° the normal force is 2.8 times the axial one
    if alpha_deg == 0.0:
        assert y_dd == 0.0 and theta_dd == 0.0
    else:
        assert abs(normal) > 2 * abs(axial)


def test_wind_profile_power_law_and_none_below_ground():
    u, href, alpha = 8.0, 10.0, 0.14
    for y in (0.5, 2.0, 10.0, 40.0):
        assert wind_at(y, u, href, alpha) == pytest.approx(u * (y / href) ** alpha, rel=1e-14)
    assert wind_at(10.0, u, href, alpha) == pytest.approx(u, rel=1e-15)  # u_ref at the reference height
    assert wind_at(1e-9, u, href, 0.0) == u  # α = 0: constant, however low
    for y in (0.0, -0.01):
        assert wind_at(y, u, href, alpha) == 0.0
        assert wind_at(y, u, href, 0.0) == 0.0


def test_line_drag_normal_and_tangential():
    half_rho = 0.5 * RHO
    cn_w, ct_w, length = 1.2 * 0.01, 0.016 * 0.01, 0.5  # C_n·w, C_t·w of a 10 mm rope; 0.5 m element
    v = 12.0
    # broadside: ½ρ C_n w l v² against the motion, nothing along the element
    fx, fy = line_drag(1.0, 0.0, length, 0.0, v, half_rho, cn_w, ct_w)
    assert fx == pytest.approx(0.0, abs=1e-15)
    assert fy == pytest.approx(-half_rho * cn_w * length * v**2, rel=1e-14)
    # lengthwise: ½ρ C_t w l v², small
    fx, fy = line_drag(1.0, 0.0, length, v, 0.0, half_rho, cn_w, ct_w)
    assert fx == pytest.approx(-half_rho * ct_w * length * v**2, rel=1e-14)
    assert fy == pytest.approx(0.0, abs=1e-15)
    assert abs(fx) < 0.02 * half_rho * cn_w * length * v**2
    # oblique (element at 30°, flow at −40°): independent components on the normal and tangential speeds
    ux, uy = math.cos(math.radians(30)), math.sin(math.radians(30))
    rvx, rvy = v * math.cos(math.radians(-40)), v * math.sin(math.radians(-40))
    vt = rvx * ux + rvy * uy
    vn = -rvx * uy + rvy * ux
    fx, fy = line_drag(ux, uy, length, rvx, rvy, half_rho, cn_w, ct_w)
    ft = -half_rho * ct_w * length * abs(vt) * vt
    fn = -half_rho * cn_w * length * abs(vn) * vn
    assert fx == pytest.approx(ft * ux - fn * uy, rel=1e-12)
    assert fy == pytest.approx(ft * uy + fn * ux, rel=1e-12)
    # a bar's point drag
    bx, by = quadratic_drag(half_rho * 0.054, 3.0, -4.0)
    assert (bx, by) == pytest.approx((-half_rho * 0.054 * 5.0 * 3.0, half_rho * 0.054 * 5.0 * 4.0), rel=1e-14)


def test_line_drag_in_the_element_loop_is_shared_by_both_nodes(two_node_model):
    model, _ = two_node_model
    cn_w, ct_w = 2.0 * 0.2, 0.02 * 0.2
    model = model._replace(air_density=RHO, drag_normal_width=np.array([cn_w]), drag_tangential_width=np.array([ct_w]),
                           wind=(5.0, 10.0, 0.0))
    # a 1 m element at rest length (no tension) moving broadside at 10 m/s up through a 5 m/s wind, 3 m up
    pos = [[0.0, 3.0], [1.0, 3.0]]
    vel = [[0.0, 10.0], [0.0, 10.0]]
    force, t, power = run_element_forces(model, pos, vel, kind=(kinds.FREE, kinds.FREE))
    assert t[0] == 0.0
    rel = np.array([-5.0, 10.0])  # air velocity relative to the element: its own minus the wind
    fn = -0.5 * RHO * cn_w * 1.0 * abs(rel[1]) * rel[1]
    ft = -0.5 * RHO * ct_w * 1.0 * abs(rel[0]) * rel[0]
    np.testing.assert_allclose(force, [[ft / 2, fn / 2], [ft / 2, fn / 2]], rtol=1e-12)
    assert power[P_AERO] == pytest.approx(fn * 10.0, rel=1e-12)  # F·v of the element (the wind's push is along x)


# --- 5. ground contact --------------------------------------------------------------------------------------


def ground_chain(vx, y0, *, mu=0.5, t_end=0.6, f=30.0):
    """Two free nodes joined by a slack element (rest 3 m, 1 m apart: never taut), with ground contact."""
    nodes = [dict(mass_kg=1.0, x_m=0.0, y_m=y0, vx_mps=vx), dict(mass_kg=3.0, x_m=-1.0, y_m=y0, vx_mps=vx)]
    data = dict(model="full", name="ground",
                chain=dict(nodes=nodes, segments=[dict(ea_N=1e4, rest_length_m=3.0)]),
                ground=dict(contact_frequency_hz=f, damping_ratio=0.7, friction_coefficient=mu, slip_speed_mps=0.05),
                numerics=dict(t_end_s=t_end, output_interval_s=1e-3, stop_at_landing=False))
    return rtns.load_config(data)


def test_ground_resting_nodes_sink_g_over_omega_squared_whatever_their_mass():
    result = rtns.simulate(ground_chain(0.0, 0.0, t_end=0.5))
    sink = G / (2 * math.pi * 30.0) ** 2  # 0.276 mm
    y = result.dataset.node_y.values
    # 0.5 s = 15 periods at ζ = 0.7: settled to round-off
    np.testing.assert_allclose(y[-1], -sink, rtol=1e-6)
    assert y.min() > -1.2 * sink  # ζ = 0.7: overshoot e^{-πζ/√(1−ζ²)} = 4.6 %
    assert np.all(y <= 1e-12)  # dropped from y = 0 with no speed: never lifts off


def test_ground_friction_decelerates_a_sliding_node_at_mu_g_and_stops_it():
    sink = G / (2 * math.pi * 30.0) ** 2
    mu, v0 = 0.5, 2.0
    result = rtns.simulate(ground_chain(v0, -sink, mu=mu))
    ds = result.dataset
    t, vx, x = ds.time.values, ds.node_vx.values, ds.node_x.values
    for i in range(2):  # 1 kg and 3 kg: the same deceleration
        sliding = vx[:, i] > 0.5  # tanh(v/0.05) = 1 − 4e-9 here: full Coulomb friction
        slope = np.polyfit(t[sliding], vx[sliding, i], 1)[0]
        assert slope == pytest.approx(-mu * G, rel=1e-4)
        # stops, having slid v0²/(2μg) = 0.408 m; the tanh regularisation lets it creep ~v_reg²/(μg) = 0.5 mm more
        assert abs(vx[-1, i]) < 1e-3
        assert x[-1, i] - x[0, i] == pytest.approx(v0**2 / (2 * mu * G), abs=2e-3)
    e = energy_of(result)
    assert e["ground_dissipated_J"] == pytest.approx(0.5 * 4.0 * v0**2, rel=1e-6)  # all the kinetic energy
    assert abs(e["residual_J"]) < 1e-6


def test_ground_normal_force_never_pulls_down_and_friction_opposes_sliding():
    k, c = (2 * math.pi * 30) ** 2, 4 * math.pi * 30 * 0.7
    rng = np.random.default_rng(5)
    for _ in range(500):
        y, vx, vy = rng.uniform(-0.01, 0.01), rng.uniform(-3, 3), rng.uniform(-20, 20)
        fx, fy = ground_force(y, vx, vy, 2.0, k, c, 0.5, 0.05)
        assert fy >= 0.0
        if y >= 0:
            assert fx == 0.0 and fy == 0.0
        else:
            assert fy == pytest.approx(max(0.0, 2.0 * (-k * y - c * vy)), rel=1e-12, abs=1e-12)
            assert fx * vx <= 0.0 and abs(fx) <= 0.5 * fy + 1e-12
    # leaving the ground fast from just below it: the damper would pull, the contact gives nothing
    assert ground_force(-1e-4, 0.0, 5.0, 2.0, k, c, 0.5, 0.05) == (0.0, 0.0)


@pytest.mark.parametrize("end", ["nose", "tail"])
def test_ground_contact_moment_on_the_rocket_is_r_cross_f_at_the_end_that_slides(end):
    """A spinning rocket sliding forwards with one end 5 mm into the ground (the nose, pitched down; or the
    tail, pitched up), no air, no thrust, slack line: the ground pushes and rubs at that end only, at
    r = arm·(cos θ, sin θ) from the centroid (arm = +nose distance or −l0), so its moment about the centroid
    is r × F = r_x·F_y − r_y·F_x, friction's part included. F is what the kernel's accelerations say acts
    besides the weight, m·(ẍ, ÿ + g); its friction is −μ·F_y·tanh(v_x/v_reg) on the sliding speed of the
    end, v_C + ω × r."""
    mass, inertia, l0, nose, mu, slip = 4.0, 0.5, 0.5, 0.3, 0.5, 0.05
    pitch = math.radians(-20.0 if end == "nose" else 20.0)
    arm = nose if end == "nose" else -l0
    rx, ry = arm * math.cos(pitch), arm * math.sin(pitch)
    depth = 0.005
    vx, omega = 3.0, 0.5  # m/s, rad/s
    r = dict(rocket(mass=mass, inertia=inertia, l0=l0, pitch_deg=math.degrees(pitch), y=-depth - ry, vx=vx,
                    pitch_rate_deg=math.degrees(omega)), centroid_to_nose_m=nose)
    ground = dict(contact_frequency_hz=30.0, damping_ratio=0.7, friction_coefficient=mu, slip_speed_mps=slip)
    theta_dd, x_dd, y_dd = rocket_accelerations_at_start(lone_rocket(r, numerics(0.1), ground=ground))
    fx, fy = mass * x_dd, mass * (y_dd + G)
    other_end = (l0 + nose) * abs(math.sin(pitch)) - depth  # height of the other end: clear of the ground
    assert other_end > 0.1
    assert fy > mass * G  # the contact pushes up, harder than the weight (a penalty of 5 mm at 30 Hz)
    end_vx = vx - omega * ry
    assert fx == pytest.approx(-mu * fy * math.tanh(end_vx / slip), rel=1e-12)
    assert inertia * theta_dd == pytest.approx(rx * fy - ry * fx, rel=1e-12)
    # friction's share of the moment is no round-off here: 22 % (nose) and 15 % (tail)
    assert abs(ry * fx) > 0.1 * abs(rx * fy - ry * fx)


# --- 6. payout from the container ---------------------------------------------------------------------------

LAMBDA, HOLD, V0, SEG = 0.5, 50.0, 20.0, 0.25


def payout_config(*, zeta=0.0, dt=None, law="linear", damping_band_hz=None, holding_force=HOLD, rise=0.0,
                  t_end=0.3):
    """A 1000 kg rocket coasting at 20 m/s (no gravity, no thrust) pulls an 8 m rope (λ = 0.5 kg/m, 0.25 m
    segments, EA = 1e5 N) out of a container whose mouth is one segment behind the tail, so every node enters
    the line at the line's speed (no initial snatch); a 0.5 m anchor section goes on to the fixing point.
    Over 0.3 s the rocket pays out 6 m and slows by only 0.4 %. ``rise``: the rocket's upward speed (m/s)."""
    ea = 1e5
    mouth_x = 0.75 - SEG  # the tail is at x = 1.0 − 0.25
    numerics = dict(t_end_s=t_end, output_interval_s=1e-4, stop_at_landing=False)
    if dt is not None:
        numerics["dt_s"] = dt
    data = dict(
        model="full", name="payout",
        rocket=dict(mass_kg=1000.0, moment_of_inertia_kg_m2=1000.0, centroid_to_tail_m=0.25, launch_angle_deg=0.0,
                    centroid_x_m=1.0, centroid_y_m=1.0, initial_velocity_x_mps=V0, initial_velocity_y_mps=rise),
        environment=dict(gravity_mps2=0.0),
        mesh=dict(segment_length_m=SEG),
        sections=[section("rope", 8.0, LAMBDA, ea, tension_law={"kind": law}, damping_ratio=zeta,
                          damping_reference_frequency_hz=200.0, damping_band_hz=damping_band_hz),
                  section("anchor", 0.5, LAMBDA, ea, segment_length_m=0.5)],
        stowage=dict(sections=["rope"], mouth_x_m=mouth_x, mouth_y_m=1.0, holding_force_N=holding_force),
        fixing_point=dict(x_m=mouth_x - 0.5, y_m=1.0),
        numerics=numerics,
    )
    return rtns.load_config(data)


@pytest.fixture(scope="module")
def payout_run():
    return rtns.simulate(payout_config())


def test_payout_tension_at_the_rocket_is_holding_force_plus_lambda_v2(payout_run):
    ds = payout_run.dataset
    t, v = ds.time.values, ds.rocket_vx.values
    tow = ds.tension.values[:, 0]  # the element at the rocket's tail
    window = t > 0.05  # after the first few nodes, i.e. a line that has settled into steady payout
    expected = HOLD + LAMBDA * v[window] ** 2  # ≈ 250 N; the line's mass × dv/dt adds < 1 N
    # measured 0.998 at this step (0.993 as dt → 0): each entering node is paid out at the speed of the last
    # free node, which lags the line while the hold-back decelerates it, so the mean sits just below λV²;
    # the tension itself rings by ±100 N at every entry, hence a mean over 250 ms (20 entries) and 1.5 %
    assert tow[window].mean() / expected.mean() == pytest.approx(1.0, abs=0.015)


def test_payout_releases_stowed_nodes_in_order_at_the_line_speed(payout_run):
    ds = payout_run.dataset
    release = ds.release_time.values
    sections = ds.node_section.values
    rope = np.flatnonzero(sections == "rope")
    stowed_at_start = rope[1:]  # node 1 (at the mouth) to the rope's last node
    entered = release[stowed_at_start]
    entered = entered[np.isfinite(entered)]
    assert entered.size >= 20  # 6 m at 0.25 m
    assert np.all(np.diff(entered) > 0)  # strictly in order from the rocket
    assert np.all(np.isnan(release[stowed_at_start][entered.size:]))  # and none out of turn
    # one segment every l0/V = 12.5 ms (the rocket slows by 0.4 %; the step is 0.1 ms)
    np.testing.assert_allclose(np.diff(entered), SEG / ds.rocket_vx.values.mean(), atol=2e-4)
    # stowed nodes wait at the mouth, at rest, until their turn
    waiting = ds.node_vx.values[:, stowed_at_start[-1]]
    assert np.all(waiting == 0.0)


def test_payout_momentum_and_energy_balance(payout_run):
    ds = payout_run.dataset
    t = ds.time.values
    m = ds.node_mass.values
    p = 1000.0 * ds.rocket_vx.values + (m * ds.node_vx.values).sum(axis=1)
    # The container takes momentum only through the holding force; the λv² hold-back on the last free node
    # and the momentum m·v given to each entering node cancel node by node, so P0 − H·t − P(t) stays within
    # one node's momentum (m·V = 2.5 N·s) of zero and does not drift: it swings by one node between entries
    # (which side of zero depends only on whether the first node entered before the first sample)
    node_momentum = LAMBDA * SEG * V0
    deficit = p[0] - HOLD * t - p
    assert np.abs(deficit).max() <= 1.2 * node_momentum
    assert deficit.max() - deficit.min() <= 1.2 * node_momentum
    # energy: per metre paid out the hold-back does H + λV² of work and the node gets ½λV² of kinetic
    # energy, so H + ½λV² is lost (the classical inelastic pick-up loses half of λV²)
    v = ds.rocket_vx.values
    lost = np.trapezoid((HOLD + 0.5 * LAMBDA * v**2) * v, t)
    e = energy_of(payout_run)
    assert e["payout_dissipated_J"] == pytest.approx(lost, rel=0.02)  # measured −0.6 % (the lag above)
    assert abs(e["residual_J"]) < 1e-3 * e["payout_dissipated_J"]


def test_a_sideways_step_at_the_rocket_runs_into_the_paid_out_line_at_the_string_speed_and_not_to_the_mouth():
    """The rocket rises at w0 = 0.5 m/s from t = 0 while it pays the rope out at V = 20 m/s against a holding
    force of 5 N, so the line's tension is T = H + λV² (205 N). Relative to its material, a string carries a
    transverse step at c = √(T/λ) = 20.2 m/s: at time t the line's height above the mouth is the ramp
    w0·(t − σ/c) along the arc length σ from the tail. Relative to the mouth the step travels back at only
    c − V = 0.2 m/s (the effective tension T − λV² = H is what resists bending a line that moves along
    itself), so after 0.2 s, with 4 m of line out, the line leaving the mouth has not moved. A hold-back that
    lacked the momentum flux λV² (T ≈ H: c = 3.2 m/s) would give a ramp six times steeper."""
    w0, t_end = 0.5, 0.2
    ds = rtns.simulate(payout_config(holding_force=5.0, rise=w0, t_end=t_end)).dataset
    t = ds.time.values[-1]
    rope = np.flatnonzero(ds.node_section.values == "rope")
    released = ds.release_time.values[rope]
    out = rope[(rope == 0) | (np.isfinite(released) & (released <= t))]  # the tail node and those paid out
    x, y = ds.node_x.values[-1, out], ds.node_y.values[-1, out]
    sigma = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    rise = y - 1.0  # the mouth's height
    v = ds.rocket_vx.values[-1]
    c = math.sqrt((5.0 + LAMBDA * v**2) / LAMBDA)
    assert sigma[-1] > 0.9 * c * t  # the step has crossed nearly all the line that is out
    ramp = sigma < 0.7 * c * t  # clear of the step's front, which the chain's dispersion smears
    slope, at_tail = np.polyfit(sigma[ramp], rise[ramp], 1)
    assert at_tail == pytest.approx(w0 * t, rel=0.01)
    assert -w0 / slope == pytest.approx(c, rel=0.02)  # measured 20.21 against 20.20 m/s
    assert abs(rise[-1]) < 0.05 * w0 * t  # the last node out, beside the mouth: 3 mm of the tail's 0.1 m


def test_payout_element_carries_no_load_besides_the_hold_back():
    result = rtns.simulate(payout_config(zeta=0.1))  # the default (stable-step) dt = 1e-4 s
    ds = result.dataset
    t, v = ds.time.values, ds.rocket_vx.values
    window = t > 0.05
    ratio = ds.tension.values[window, 0].mean() / (HOLD + LAMBDA * v[window] ** 2).mean()
    m = ds.node_mass.values
    p = 1000.0 * v + (m * ds.node_vx.values).sum(axis=1)
    deficit = p[0] - HOLD * t - p
    linear = energy_of(rtns.simulate(payout_config()))
    # before the payout element was made to carry only the hold-back, its steel-like stiffness within a step
    # gave +4.1 % here, 5.4 N·s lost to the container and 5.5 J of "hysteresis" on a linear law; now measured
    # 0.998, |deficit| ≤ 2.48 N·s (one node's momentum, 2.5 N·s) and 2e-11 J
    assert ratio == pytest.approx(1.0, abs=0.015)
    assert np.abs(deficit).max() <= 1.2 * LAMBDA * SEG * V0
    assert abs(linear["hysteresis_dissipated_J"]) <= 1e-3 * linear["payout_dissipated_J"]
    assert abs(linear["residual_J"]) <= 1e-6 * linear["payout_dissipated_J"]


BAR = 2.0


def payout_with_bars_config(levels=0):
    """payout_config's coasting rocket pulling out 1.5 m of rope and then a two-unit net (2 m units at the
    same λ, 2 kg supporting bars at both ends and between the units), all stowed: three bars leave the pile,
    the last at 0.225 s, with a 3 m anchor lying slack behind it to the fixing point."""
    data = payout_config().model_dump(mode="json")
    rope, anchor = data["sections"]
    rope["length_m"] = 1.5
    net = dict(rope, name="net", length_m=2.0, units=2, supporting_bar_mass_kg=BAR)
    anchor["length_m"] = 3.0
    data["sections"] = [rope, net, anchor]
    data["stowage"]["sections"] = ["rope", "net"]
    data["mesh"]["bar_grading_levels"] = levels
    data["numerics"]["t_end_s"] = 0.29
    return rtns.load_config(data)


@pytest.mark.parametrize("levels", [0, 3])
def test_a_stowed_bar_enters_at_rest_and_momentum_is_conserved(levels):
    result = rtns.simulate(payout_with_bars_config(levels))
    ds = result.dataset
    bars = np.flatnonzero(ds.node_is_bar.values)
    assert bars.size == 3 and np.all(np.isfinite(ds.release_time.values[bars]))  # every bar has left the pile
    t = ds.time.values
    m = ds.node_mass.values
    p = 1000.0 * ds.rocket_vx.values + (m * ds.node_vx.values).sum(axis=1)
    # as for plain rope (test_payout_momentum_and_energy_balance): only the holding force takes momentum
    # out, while the line pays out; a bar that entered at the line's speed would add M·V = 40 N·s from
    # nothing, each. Measured: within 3.6 N·s (levels 0) and 2.6 N·s (levels 3), against one node's 2.5 N·s
    paying_out = np.minimum(t, np.nanmax(ds.release_time.values))
    deficit = p[0] - HOLD * paying_out - p
    assert np.abs(deficit).max() <= 2.0 * LAMBDA * SEG * V0
    # each bar's node leaves the pile with its belt share's momentum only (0.4 % and 6 % of the line's speed
    # here; the first sample, ≤ 0.1 ms later, has it a little faster), then its belt snatches it: on an
    # undamped belt it swings about the line's speed, which it keeps on average
    v_bar = ds.node_vx.values[:, bars]
    for i, entered in enumerate(ds.release_time.values[bars]):
        k = int(np.searchsorted(t, entered, side="right"))
        assert v_bar[k, i] < 0.15 * V0
    later = t > ds.release_time.values[bars[0]] + 0.03
    assert v_bar[later, 0].mean() == pytest.approx(ds.rocket_vx.values[later].mean(), rel=0.05)


def test_a_bar_leaves_the_pile_when_the_line_reaches_it_wherever_the_step_falls():
    """The payout rule is checked at the steps, so the line reaches a bar up to a step before the bar is
    released. Released where it would be had it left the pile on time (its belt already stretched by the
    line's advance since), the first bar's snatch does not depend on where the step falls: its release time
    and its motion over the 5 ms after agree at three steps. Put out at the hold-back's stretch instead, as if
    it had left at the step, the bar started its snatch up to a step late: release times 11 and 20 µs apart
    (a third and six tenths of the step) and its position by 0.22 and 0.39 mm."""
    def run(dt=None):
        data = payout_with_bars_config(levels=3).model_dump(mode="json")
        for s in data["sections"]:
            s["damping_ratio"] = 0.1  # as the prototype's belts: an undamped line rings at every entry
        if dt is not None:
            data["numerics"]["dt_s"] = dt
        return rtns.simulate(rtns.load_config(data))

    first = run()
    reference, dt = first.dataset, first.summary()["dt_s"]
    bar = int(np.flatnonzero(reference.node_is_bar.values)[0])
    entered = reference.release_time.values[bar]
    t = reference.time.values
    after = (t > entered) & (t < entered + 5e-3)
    for fraction in (0.37, 0.1):
        ds = run(dt * fraction).dataset
        # measured 0.014 and 0.017 µs (the step 33 µs)
        assert ds.release_time.values[bar] == pytest.approx(entered, abs=0.05 * dt)
        # measured 0.016 and 0.027 mm, against the 0.67 mm the line advances in a step
        gap = np.abs(ds.node_x.values[after, bar] - reference.node_x.values[after, bar]).max()
        assert gap < 0.1 * V0 * dt


def test_sub_stepping_the_graded_segments_lengthens_the_step_and_keeps_the_bars_snatches():
    """numerics.sub_step_bar_grading: Verlet sub-steps exactly the segments graded towards the bars, so the
    finest of them (L/8) no longer set the step; the bars leave the pile and are snatched as with every segment
    in the step, measured against plain Verlet at a quarter of its own step. Belts damped at 10 %, as the
    prototype's (sub-stepped sections with damping need no resonance cap)."""
    def run(sub_step, dt=None):
        data = payout_with_bars_config(levels=3).model_dump(mode="json")
        for section in data["sections"]:
            section["damping_ratio"] = 0.1
        data["numerics"].update(integrator="verlet", sub_step_bar_grading=sub_step, output_interval_s=5e-4)
        if dt is not None:
            data["numerics"]["dt_s"] = dt
        config = rtns.load_config(data)
        system = rtns.build_system(config)
        return system, make_model(config, system), rtns.simulate(config)

    _, _, plain = run(False)
    system, model, fast = run(True)
    _, _, reference = run(False, dt=plain.summary()["dt_s"] / 4)
    np.testing.assert_array_equal(model.sub_stepped, system.element_graded)
    assert system.element_graded.sum() == 6 * 4  # four graded pieces at each of the six unit ends at a bar
    # measured 5 x: 1.67e-4 against 3.33e-5 s, the 0.25 m segments' step against the L/8 ones'
    assert fast.summary()["dt_s"] > 4.0 * plain.summary()["dt_s"]
    bars = np.flatnonzero(plain.dataset.node_is_bar.values)
    # measured 0.12, 0.13 and 0.70 ms from the reference's (plain Verlet: within 0.02 ms), up to about four of
    # its steps: each event falls on a step
    np.testing.assert_allclose(fast.dataset.release_time.values[bars], reference.dataset.release_time.values[bars],
                               atol=5 * fast.summary()["dt_s"])
    # the rocket's speed after pulling them all out: 1.7e-3 m/s from the reference's (plain Verlet 3.9e-3; with
    # the graded segments' branches advanced once per step instead of with their sub-steps, 3.1e-3; with the
    # slow forces extrapolated, 3.0e-3)
    assert fast.dataset.rocket_vx.values[-1] == pytest.approx(reference.dataset.rocket_vx.values[-1], abs=2.5e-3)


def test_a_net_paid_out_needs_no_container_and_its_bars_wait_in_the_pile():
    from rtns.config.loading import preset_path, read_toml

    data = read_toml(preset_path("prototype"))
    del data["container"]
    system = rtns.build_system(rtns.load_config(data))
    assert np.all(system.node_kind[system.bar_nodes] == kinds.STOWED)
    data["stowage"]["sections"] = ["wire_rope", "front_transition"]  # the net's bars on rails need rails
    with pytest.raises(rtns.ConfigError, match="container"):
        rtns.load_config(data)


def test_bar_grading_halves_the_segments_towards_each_bar_and_keeps_lengths_and_masses():
    system = rtns.build_system(payout_with_bars_config(levels=3))
    rest = system.rest_length
    names = system.element_section
    net = rest[names == "net"]
    # a 2 m unit at 0.25 m: 0.125, 0.0625, 0.03125, 0.03125 at both ends around 6 whole segments
    unit = [0.03125, 0.03125, 0.0625, 0.125] + [0.25] * 6 + [0.125, 0.0625, 0.03125, 0.03125]
    np.testing.assert_allclose(net, unit * 2, rtol=1e-12)
    # the rope before the first bar and the anchor after the last are graded towards them; lengths are kept
    assert rest[names == "rope"][-1] == pytest.approx(0.03125, rel=1e-12)
    assert rest[names == "rope"].sum() == pytest.approx(1.5, rel=1e-12)
    np.testing.assert_allclose(rest[names == "anchor"], [0.0625, 0.0625, 0.125, 0.25] + [0.5] * 5, rtol=1e-12)
    # lumping: Σ λ·L plus the bars plus the tow fitting, half a segment on each end node
    total = sum(s.linear_density_kg_per_m * s.total_length_m for s in payout_with_bars_config().sections)
    assert system.node_mass.sum() == pytest.approx(total + 3 * BAR + 0.0, rel=1e-12)
    bars = system.bar_nodes
    np.testing.assert_allclose(system.node_mass[bars], BAR + LAMBDA * np.array([0.03125, 0.03125, 0.046875]),
                               rtol=1e-12)


def test_lumping_puts_half_of_each_segment_on_either_end_and_bars_and_fitting_on_their_nodes():
    """Section 2.3 and M_d of eq. (35): a segment's mass λ·l goes half to each of its two end nodes, a
    supporting bar's mass onto its node and the tow fitting's onto P (node 0), so the line holds Σλ·L + bars
    + fitting. mini_net, meshed at 0.25 m without grading: a 1.5 m rope (6 segments, λ = 0.05 kg/m), two
    0.5 m net units (2 segments each, λ = 0.3 kg/m) with 0.1 kg bars where the net starts, between its units
    and where it ends, then a 2 m retaining rope (8 segments, λ = 0.05 kg/m) to the fixing point."""
    fitting, bar, seg = 0.02, 0.1, 0.25
    data = mini_net()
    data["rocket"]["tow_fitting_mass_kg"] = fitting
    system = rtns.build_system(rtns.load_config(data))
    density = np.array([0.05] * 6 + [0.3] * 4 + [0.05] * 8)  # per segment, from the tail to the fixing point
    np.testing.assert_allclose(system.rest_length, seg, rtol=1e-12)
    bars = [6, 8, 10]
    np.testing.assert_array_equal(system.bar_nodes, bars)
    expected = np.zeros(density.size + 1)
    expected[:-1] += 0.5 * density * seg
    expected[1:] += 0.5 * density * seg
    expected[bars] += bar
    expected[0] += fitting
    np.testing.assert_allclose(system.node_mass, expected, rtol=1e-12)
    # the same, written out where sections meet: P, the first bar, the middle bar, the fixing point
    rope, net = 0.05 * seg, 0.3 * seg
    np.testing.assert_allclose(system.node_mass[[0, 6, 8, 18]],
                               [fitting + rope / 2, bar + rope / 2 + net / 2, bar + net, rope / 2], rtol=1e-12)
    total = 0.05 * 1.5 + 0.3 * 0.5 * 2 + 0.05 * 2.0 + 3 * bar + fitting
    assert system.node_mass.sum() == pytest.approx(total, rel=1e-12)


@pytest.mark.parametrize("band", [None, [10.0, 1e4]], ids=["peak", "band"])
def test_branch_update_conserves_momentum_and_only_dissipates(band):
    """relax_branches on a free chain moving at random solves backward Euler's equations, T_j⁺ = a_j·(T_j +
    k_j·h·dl/dt⁺) for each branch j, with dl/dt⁺ from the updated velocities and M·Δv = h·Σ ΔT·(±u), ΔT the
    change of the branches' sum; the forces are internal, so Σ m·v is unchanged; the kinetic energy it
    removes is booked (and is ≥ 0 as backward Euler guarantees)."""
    from rtns.core.damping import branch_relaxation, relax_branches

    cfg = payout_config(zeta=0.1, damping_band_hz=band)
    system = rtns.build_system(cfg)
    model = make_model(cfg, system)
    n = system.n_nodes
    rng = np.random.default_rng(3)
    kind = np.full(n, kinds.FREE, dtype=np.int64)
    ndof = 3 + 2 * n
    y = np.zeros(2 * ndof)
    x = np.cumsum(system.rest_length * (1 + rng.uniform(-0.01, 0.03, n - 1)))
    y[5:ndof:2] = x
    y[6:ndof:2] = rng.uniform(-0.01, 0.01, n - 1)
    y[ndof + 3:] = rng.normal(0.0, 5.0, 2 * n)
    parts = rng.uniform(0.0, 500.0, model.branch_stiffness.shape)
    assert parts.shape[1] == (1 if band is None else 8)
    branch = parts.sum(axis=1)
    energy = np.zeros(8)
    m = system.node_mass
    def momentum_and_kinetic_energy():
        vx, vy = y[ndof + 3::2], y[ndof + 4::2]
        return (m * vx).sum(), (m * vy).sum(), 0.5 * (m * (vx**2 + vy**2)).sum()

    before = momentum_and_kinetic_energy()
    branch_before, parts_before, v_before = branch.copy(), parts.copy(), y[ndof + 3:].reshape(n, 2).copy()
    h = 1e-4
    relax, inverse_compliance = branch_relaxation(model, h)
    relax_branches(model, y, kind, h, relax, inverse_compliance, 1.0 / m, branch, parts, energy, np.empty(n - 1),
                   np.empty(n - 1), np.empty(n - 1), np.empty((n - 1, 2)), np.empty(n - 1), np.zeros(n - 1, dtype=bool))
    after = momentum_and_kinetic_energy()
    pos, vel = y[3:ndof].reshape(n, 2), y[ndof + 3:].reshape(n, 2)
    chord = np.diff(pos, axis=0)
    length = np.hypot(chord[:, 0], chord[:, 1])
    unit = chord / length[:, None]
    loaded = (length > system.rest_length) & (model.branch_stiffness.sum(axis=1) > 0)
    assert 0 < loaded.sum() < n - 1  # both taut and slack elements
    ldot = np.einsum("ij,ij->i", unit, np.diff(vel, axis=0))
    a = 1.0 / (1.0 + h / model.branch_time)
    expected = np.where(loaded[:, None], a * (parts_before + model.branch_stiffness * h * ldot[:, None]), 0.0)
    np.testing.assert_allclose(parts, expected, rtol=1e-9, atol=1e-9 * np.abs(parts_before).max())
    np.testing.assert_allclose(branch, parts.sum(axis=1), rtol=1e-12)
    pull = np.zeros((n, 2))
    increment = np.where(loaded, branch - branch_before, 0.0)[:, None] * unit
    pull[:-1] += increment
    pull[1:] -= increment
    np.testing.assert_allclose(vel - v_before, h * pull / m[:, None], rtol=1e-9, atol=1e-12)
    assert after[0] == pytest.approx(before[0], abs=1e-9 * abs(before[2]) ** 0.5)
    assert after[1] == pytest.approx(before[1], abs=1e-9 * abs(before[2]) ** 0.5)
    assert energy[P_DAMPING] == pytest.approx(after[2] - before[2], rel=1e-12)


@pytest.mark.parametrize("band", [None, [10.0, 1e4]], ids=["peak", "band"])
def test_sub_stepped_branches_follow_a_steady_stretch_exactly_and_book_its_work(band):
    """Verlet's sub-steps advance a sub-stepped element's branches by the exact solution of
    dT_j/dt = k_j·dl/dt − T_j/τ_j over each sub-step's elongation (rtns.core.equations.fast_accelerations):
    under a steady stretch at rate v from rest, T_j(t) = k_j·τ_j·v·(1 − e^(−t/τ_j)) to round-off at any
    sub-step, whatever h/τ_j; the work the branches take in, ½·(T + T_last)·Δl per sub-step, is
    ∫ T_b·v dt to the trapezoid's O(h²); a slack element's branches are reset."""
    from rtns.core.equations import fast_accelerations
    from rtns.core.integrators import new_work

    cfg = payout_config(zeta=0.1, damping_band_hz=band)
    system = rtns.build_system(cfg)
    model = make_model(cfg, system)._replace(sub_stepped=np.ones(system.n_nodes - 1, dtype=bool))
    every = np.ones(system.n_nodes - 1, dtype=bool)
    model = model._replace(sub_stepped_rate=np.zeros(system.n_nodes - 1), sub_stepped_damped=every)  # all inside
    n = system.n_nodes
    kind = np.full(n, kinds.FREE, dtype=np.int64)
    ndof = 3 + 2 * n
    dt, substeps, steps, rate = 2e-4, 4, 60, 0.5  # m/s of stretch of element 0; the others stay slack
    w = new_work(model, 2 * ndof, dt, substeps)
    h = dt / substeps
    assert w.in_sub_steps.all()
    l0 = system.rest_length[0]

    def state(stretch):
        y = np.zeros(2 * ndof)
        y[3:ndof:2] = np.concatenate([[0.0], l0 + stretch, l0 + stretch + np.cumsum(0.9 * system.rest_length[1:])])
        return y

    parts = np.zeros_like(model.branch_stiffness)
    branch = np.zeros(n - 1)
    args = (kind, np.zeros(n - 1), branch, parts, w.lengths, w.decay, w.gain, w.inverse_mass, w.in_sub_steps,
            w.last_tension, w.work)
    out, forces, tension = np.zeros(2 * ndof), np.zeros((n, 2)), np.zeros(n - 1)
    elements = np.arange(n - 1)
    fast_accelerations(model, elements, state(np.array([0.0])), *args, False, out, forces, tension, 1.0)
    for k in range(1, steps * substeps + 1):
        fast_accelerations(model, elements, state(np.array([rate * k * h])), *args, True, out, forces, tension, 1.0)
    t = steps * dt
    k_j, tau = model.branch_stiffness[0], model.branch_time[0]
    exact = k_j * tau * rate * (1.0 - np.exp(-t / tau))
    assert tau.min() < 50 * h  # the stretch lasts several relaxation times of the fastest branch
    np.testing.assert_allclose(parts[0], exact, rtol=1e-10, atol=1e-12 * exact.max())
    assert branch[0] == pytest.approx(exact.sum(), rel=1e-10)
    assert np.all(parts[1:] == 0.0) and np.all(branch[1:] == 0.0)  # slack: nothing
    work = np.sum(k_j * tau * rate**2 * (t - tau * (1.0 - np.exp(-t / tau))))
    assert w.work[1] == pytest.approx(work, rel=1e-4)


# --- 7. launch rail -----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def prototype_start():
    cfg = rtns.load_config(preset="prototype", overrides=["numerics.t_end_s=0.2", "numerics.stop_at_landing=false"])
    return cfg, rtns.simulate(cfg)


def test_prototype_starts_at_rest_in_the_kernels_equilibrium_and_the_line_breaks_away_once(prototype_start):
    cfg, result = prototype_start
    summary = result.summary()
    # the draped state balances the forces that are integrated: the kernel's own t = 0 accelerations
    assert summary["initial_acceleration_mps2"] < 1e-6
    ds = result.dataset
    # tied to the pile, the line leaving the mouth pulls at most the holding force until it breaks away; then
    # the payout's hold-back takes over, λ·v² above it, and the first stowed node leaves the pile
    leaving = int(np.flatnonzero(np.isfinite(ds.release_time.values))[0]) - 1
    tension = ds.tension.values[:, leaving]
    hold = cfg.stowage.holding_force_N
    assert 0.0 <= tension[0] <= hold
    k = int(np.searchsorted(ds.time.values, float(ds.release_time.values[leaving + 1]))) - 1  # just before
    # λ·v² of the line's speed away from the mouth (the free node swings on the strap: 3.5 of its 5.2 m/s)
    away = np.array([ds.node_x.values[k, leaving] - ds.node_x.values[k, leaving + 1],
                     ds.node_y.values[k, leaving] - ds.node_y.values[k, leaving + 1]])
    away /= np.linalg.norm(away)
    speed = float(ds.node_vx.values[k, leaving] * away[0] + ds.node_vy.values[k, leaving] * away[1])
    assert speed > 1.0
    wire = cfg.section("wire_rope").linear_density_kg_per_m
    assert tension[k] == pytest.approx(hold + wire * speed**2, rel=0.05)


def test_launch_rail_holds_the_pitch_until_the_centroid_has_travelled_its_length(prototype_start):
    cfg, result = prototype_start
    ds = result.dataset
    events = {e["event"]: e["time_s"] for e in result.summary()["events"]}
    assert "rocket left the launch rail" in events
    exit_time = events["rocket left the launch rail"]
    r = cfg.rocket
    theta = math.radians(r.launch_angle_deg)
    t = ds.time.values
    dx, dy = ds.rocket_x.values - r.centroid_x_m, ds.rocket_y.values - r.centroid_y_m
    travelled = dx * math.cos(theta) + dy * math.sin(theta)
    across = -dx * math.sin(theta) + dy * math.cos(theta)
    pitch = ds.rocket_pitch_deg.values
    on = t < exit_time
    assert on.sum() > 10
    # on the rail: pitch exactly the launch angle (the rail sets θ̈ = 0 and θ̇ stays 0), motion along the rail
    assert np.all(pitch[on] == pitch[0]) and pitch[0] == pytest.approx(r.launch_angle_deg, abs=1e-12)
    assert np.all(ds.rocket_pitch_rate_deg_per_s.values[on] == 0.0)
    assert np.abs(across[on]).max() < 1e-9
    # it leaves when the centroid has travelled the rail's length (checked each step: within one step's
    # travel, ~24 m/s × 62 µs = 1.5 mm; the time is interpolated between 1 ms samples, error ≪ 1 mm)
    length = cfg.launch_rail.length_m
    assert travelled[on].max() < length <= travelled[~on].min()
    assert np.interp(exit_time, t, travelled) == pytest.approx(length, abs=3e-3)
    # and then the tow turns it: the pitch moves off the launch angle
    assert np.abs(pitch[t > exit_time + 0.02] - pitch[0]).max() > 0.1


def test_launch_rail_accelerates_the_rocket_and_its_tow_point_as_one_body():
    """On the rail the rocket keeps its pitch θ and the tow point P (mass M_d, held at the tail, eq. 10)
    moves with it: with a constant thrust F and a slack line, thrust, both weights and the inertia of
    m0 + M_d give the along-rail acceleration a = F/(m0 + M_d) − g·sin θ, so the centroid travels ½·a·t² and
    leaves a rail of length L at √(2L/a)."""
    mass, fitting, thrust, length, pitch_deg = 4.0, 1.0, 100.0, 0.5, 30.0
    dt = 1e-4
    r = rocket(mass=mass, pitch_deg=pitch_deg, y=1.0, fitting_mass=fitting)
    result = rtns.simulate(lone_rocket(r, numerics(0.3, dt=dt, output_interval=1e-3),
                                       thrust=dict(kind="constant", thrust_N=thrust, burn_time_s=10.0),
                                       launch_rail=dict(length_m=length)))
    ds = result.dataset
    theta = math.radians(pitch_deg)
    accel = thrust / (mass + fitting) - G * math.sin(theta)  # 15.1 m/s²; 18.9 with m0 alone
    exit_time = math.sqrt(2 * length / accel)
    t = ds.time.values
    dx, dy = ds.rocket_x.values - r["centroid_x_m"], ds.rocket_y.values - r["centroid_y_m"]
    on = t < exit_time
    assert on.sum() > 200
    # RK4 integrates a constant acceleration exactly: round-off only
    travelled = dx * math.cos(theta) + dy * math.sin(theta)
    np.testing.assert_allclose(travelled[on], 0.5 * accel * t[on] ** 2, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(-dx[on] * math.sin(theta) + dy[on] * math.cos(theta), 0.0, atol=1e-14)
    # the rail is left at the first step that starts with the centroid past its length
    events = {e["event"]: e["time_s"] for e in result.summary()["events"]}
    assert 0.0 <= events["rocket left the launch rail"] - exit_time < dt


# --- 8. energy account --------------------------------------------------------------------------------------


@pytest.mark.parametrize("slow_forces", ["impulse", "extrapolated"])
def test_prototype_energy_account_closes_and_every_loss_is_a_loss(slow_forces):
    cfg = rtns.load_config(preset="prototype", overrides=["numerics.t_end_s=0.6", "numerics.stop_at_landing=false",
                                                          f"numerics.slow_forces={slow_forces}"])
    e = energy_of(rtns.simulate(cfg))
    assert e["thrust_work_J"] > 1e4  # 1176 N over ~11 m
    # the residual is integration error and event jumps: measured 5.9e-4 with impulses, −8.9e-4 extrapolated
    # (8.7 and −13.1 J, mostly from the payout entries above; 1e-6 with them removed). Extrapolated, the slow
    # forces act through the sub-steps: with the steel's elastic work and its branches' sampled at the step's
    # ends instead of summed over the sub-steps, it read −0.10 at 0.15 m segments (hysteresis 1645 J against
    # 245 J)
    assert abs(e["residual_fraction_of_thrust_work"]) < 0.01
    for key in ("hysteresis_dissipated_J", "damping_dissipated_J", "aerodynamic_dissipated_J", "payout_dissipated_J",
                "ground_dissipated_J"):
        assert e[key] >= 0.0, key
    for key in ("hysteresis_dissipated_J", "damping_dissipated_J", "aerodynamic_dissipated_J", "payout_dissipated_J"):
        assert e[key] > 1.0, key  # each mechanism is switched on in the preset and active by 0.6 s
    total = sum(v for k, v in e.items() if k.endswith("_J") and k not in ("thrust_work_J", "residual_J"))
    assert total + e["residual_J"] == pytest.approx(e["thrust_work_J"], rel=1e-12)


# --- 9. bad physics input -----------------------------------------------------------------------------------

BAD_PHYSICS = [
    ("prototype", "sections.net.normal_drag_coefficient=-1", "sections.2.normal_drag_coefficient",
     "≥ 0"),
    ("prototype", "sections.wire_rope.tangential_drag_coefficient=-0.01", "sections.0.tangential_drag_coefficient",
     "≥ 0"),
    ("prototype", "rocket.aerodynamics.axial_force_coefficient=-0.5", "rocket.aerodynamics.axial_force_coefficient",
     "≥ 0"),
    ("prototype", "sections.net.supporting_bar_drag_area_m2=-0.1", "sections.2.supporting_bar_drag_area_m2",
     "≥ 0"),
    ("prototype", "launch_rail.length_m=100", "launch_rail.length_m", "not shorter than the whole towed line"),
    ("prototype", "ground.friction_coefficient=-0.1", "ground.friction_coefficient", "≥ 0"),
    ("prototype", "sections.net.damping_ratio=-0.1", "sections.2.damping_ratio", "≥ 0"),
    ("prototype", "rocket.tow.damping_ratio=-0.1", "damping_ratio", "≥ 0"),
    ("prototype", "ground.damping_ratio=-0.1", "ground.damping_ratio", "≥ 0"),
    ("prototype", "rocket.aerodynamics.pitch_damping_coefficient=0.5", "rocket.aerodynamics.pitch_damping_coefficient",
     "≤ 0"),
    ("prototype", "environment.air_density_kg_m3=-1", "environment.air_density_kg_m3", "≥ 0"),
    ("prototype", "stowage.holding_force_N=-5", "stowage.holding_force_N", "≥ 0"),
    ("paper-prototype", "ground.friction_coefficient=0.5", "model = 'paper'", "ground"),
    ("paper-prototype", "environment.air_density_kg_m3=1.2", "model = 'paper'", "air_density"),
]


@pytest.mark.parametrize(("preset", "override", "field", "reason"), BAD_PHYSICS)
def test_bad_physics_input_is_a_config_error_naming_the_field(preset, override, field, reason):
    with pytest.raises(rtns.ConfigError) as err:
        rtns.build_system(rtns.load_config(preset=preset, overrides=[override]))
    message = str(err.value)
    assert field in message and reason in message, message


@pytest.mark.parametrize(("preset", "override"), [BAD_PHYSICS[k][:2] for k in (0, 4, 5, 6, 9, 12)])
def test_cli_bad_physics_input_exits_2_and_writes_nothing(tmp_path, capsys, preset, override):
    out = tmp_path / "out"
    out.mkdir()
    assert main(["simulate", "--preset", preset, "--set", override, "--out", str(out), "--quiet", "--no-plots"]) == 2
    assert "rtns:" in capsys.readouterr().err
    assert not any(out.iterdir())


def test_paper_model_rejects_a_memory_law_in_a_chain():
    data = dict(model="paper",
                chain=dict(nodes=[dict(mass_kg=0.0, x_m=0.0, y_m=0.0, fixed=True),
                                  dict(mass_kg=1.0, x_m=0.0, y_m=-1.0)],
                           segments=[dict(ea_N=1e4, rest_length_m=1.0, tension_law={"kind": "memory"})]))
    with pytest.raises(rtns.ConfigError, match="memory"):
        rtns.load_config(data)


# --- 10. until rest -----------------------------------------------------------------------------------------


def mini_net() -> dict:
    """A 1 kg rocket pulling a 1.5 m rope, a two-unit net (three 0.1 kg bars on container rails) and a 2 m
    retaining rope to a fixing point on the ground: launched, landed and laid out within ~1.2 s."""
    def sec(name, length, density, **extra):
        return section(name, length, density, 1e4, damping_ratio=0.1, damping_reference_frequency_hz=20.0, **extra)

    return dict(
        model="full", name="mini-net",
        rocket=dict(mass_kg=1.0, moment_of_inertia_kg_m2=0.02, centroid_to_tail_m=0.15, centroid_to_nose_m=0.15,
                    launch_angle_deg=30.0, centroid_x_m=0.3, centroid_y_m=1.2),
        thrust=dict(kind="constant", thrust_N=60.0, burn_time_s=0.3),
        ground=dict(contact_frequency_hz=30.0, damping_ratio=0.7, friction_coefficient=0.5, slip_speed_mps=0.05),
        mesh=dict(segment_length_m=0.25),
        container=dict(first_bar_x_m=0.0, rail_height_m=1.0, bar_spacing_m=0.2),
        sections=[sec("rope", 1.5, 0.05), sec("net", 0.5, 0.3, units=2, supporting_bar_mass_kg=0.1),
                  sec("retaining", 2.0, 0.05)],
        fixing_point=dict(x_m=-1.5, y_m=0.0),
        numerics=dict(t_end_s=20.0, output_interval_s=1e-3, until_rest=True, rest_speed_mps=0.05),
    )


def test_until_rest_stops_when_still_and_reports_the_layout():
    result = rtns.simulate(rtns.load_config(mini_net()))
    s = result.summary()
    ds = result.dataset
    assert s["stopped"] == "at rest"
    events = {e["event"]: e["time_s"] for e in s["events"]}
    assert events["system at rest"] > events["rocket landed"]
    assert float(ds.time[-1]) == pytest.approx(events["system at rest"], abs=1e-12)  # the last sample
    assert events["system at rest"] < 19.0  # well before t_end
    # still: every node and the rocket below the rest speed
    speeds = np.hypot(ds.node_vx.values[-1], ds.node_vy.values[-1])
    assert speeds.max() <= 0.05 and float(ds.rocket_speed[-1]) <= 0.05
    lay = s["laid_out"]
    assert len(lay["bar_x_m"]) == len(lay["bar_y_m"]) == 3
    # bars lie on the ground: sunk g/ω² = 0.28 mm (within 1 %, they are still)
    np.testing.assert_allclose(lay["bar_y_m"], -G / (2 * math.pi * 30.0) ** 2, rtol=0.01)
    np.testing.assert_allclose(lay["unit_rest_length_m"], [0.5, 0.5], rtol=1e-12)
    # a unit's bar-to-bar distance is at most its (barely stretched) length
    assert all(0.0 < r <= 1.01 for r in lay["unit_stretch_ratio"])
    assert lay["final_range_m"] == pytest.approx(float(ds.rocket_x[-1]), rel=1e-12)
    # without until_rest the same run stops at the landing and reports no layout
    landed = rtns.simulate(rtns.load_config(mini_net() | {"numerics": dict(t_end_s=20.0, output_interval_s=1e-3)}))
    assert landed.summary()["stopped"] == "landed" and landed.summary()["laid_out"] is None


def test_cli_until_rest_writes_the_layout(tmp_path):
    data = mini_net()
    data["numerics"] = dict(t_end_s=20.0, output_interval_s=1e-3)  # the flag, not the file, asks for rest
    path = write_toml(tmp_path / "mini.toml", data)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--until-rest", "--out", str(out), "--quiet", "--no-plots"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stopped"] == "at rest"
    assert summary["laid_out"] is not None and len(summary["laid_out"]["bar_x_m"]) == 3
    with xr.open_dataset(out / "result.nc") as ds:
        assert ds.attrs["stopped"] == "at rest"
        assert float(ds.time[-1]) == pytest.approx(summary["events"][-1]["time_s"], abs=1e-12)


COARSE_PROTOTYPE = ["mesh.segment_length_m=0.5", "mesh.bar_grading_levels=1",
                    "sections.wire_rope.segment_length_m=0.5", "numerics.t_end_s=0.12"]


@pytest.mark.parametrize(
    ("wind", "same_as"),
    [(["environment.wind_speed_mps=3.0", "environment.wind_direction_deg=180.0"], -3.0),
     (["environment.wind_speed_mps=1.0", "environment.wind_gust_mps=2.0"], 3.0),
     (["environment.wind_speed_mps=4.0", "environment.wind_direction_deg=60.0"], 2.0)],
)
def test_wind_direction_and_gust_give_the_launch_plane_wind(wind, same_as):
    """The 2-D model flies in (mean + gust)·cos(direction): a headwind is a negative wind, a gust adds to the
    mean, a wind 60° off the launch plane pushes half as hard."""
    def flown(overrides):
        return rtns.simulate(rtns.load_config(preset="prototype", overrides=COARSE_PROTOTYPE + overrides)).summary()

    scattered, plain = flown(wind), flown([f"environment.wind_speed_mps={same_as!r}"])
    for key in ("apex_m", "max_speed_mps", "max_wire_rope_tension_N", "statics_residual_N"):
        assert scattered[key] == pytest.approx(plain[key], rel=1e-9, abs=1e-12), key
    still = flown([])
    assert scattered["max_speed_mps"] != pytest.approx(still["max_speed_mps"], rel=1e-6)  # the wind is felt
