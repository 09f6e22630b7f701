"""Tension laws of the force elements, eqs. (39)–(41), and a law with load memory.

One interface for every law: the configuration's law becomes an integer id and a row of parameters
(:func:`law_arrays`); the kernel :func:`tension` maps (strain, strain rate, peak strain) to the elastic
tension and :func:`stored_energy` gives the energy the element would return on unloading; the first-loading
curve over arrays (:func:`loading_tension` with its slope, :func:`loading_energy`, :func:`loading_strains`)
is what the draped state balances (rtns.system.statics). A new law adds an id, its parameter row and one
branch in each.

Laws:

* ``LINEAR`` (eq. 39): T = EA·ε for ε > 0, else 0.
* ``PAPER_HYSTERESIS`` (eq. 41, exactly as printed): EA·ε while stretching, a·EA·ε while contracting
  (dl/dt < 0). Discontinuous in time: at rest, round-off flips the branch.
* ``MEMORY``: continuous in strain, no dependence on the sign of dl/dt. A backbone with a pre-tightening toe,
      T_b(ε) = EA·ε²/(2ε_t)  for ε < ε_t,   EA·(ε − ε_t/2) beyond
  (slope rising smoothly from 0 to EA over the toe strain ε_t), followed on first loading; below the largest
  strain ε_p reached so far, unloading and reloading follow the softer curve
      T_u(ε) = T_b(ε_p)·f(ε/ε_p),   f(r) = (1 + a)·r² / (1 + a·r),
  rejoining the backbone at ε_p. f(1) = 1, f rises monotonically, f(r) ≤ r (below the backbone), and a is set
  by the stress ratio ρ left at a third of the peak strain, f(1/3) = ρ: a = (9ρ − 1)/(1 − 3ρ); ρ = 1/10,
  the paper's Figure 6 after cycling, gives a = −1/7. (A power law r^n with n = ln 10/ln 3 fits the same
  point; the rational form costs a division instead of a pow(), a third of a full step's time.) Each new
  peak dissipates the area between the two curves. With a tip rounding w > 0 the unloading leaves the peak
  along the backbone: for ε_p·(1 − w) < ε < ε_p the tension is T_u + S(ξ)·(T_b(ε) − T_u), ξ = (ε/ε_p − 1 + w)/w,
  S = 3ξ² − 2ξ³, so the law is C¹ at the peak and equal to the pointed one below (1 − w)·ε_p (Figure 6's point
  at a third of the peak strain is kept for w < 2/3). At the pointed tip the unloading tangent, f'(1)·T_b/ε_p
  (1.8 EA at the prototype net's strains), differs from the backbone's EA: every small oscillation about a
  peak switches between them within a step; with linear belts the 4 m wire-rope variant's step series
  converges at once, with this law at first order, and rounded over w = 0.3 it dropped by four, over 0.1,
  0.2 and 0.5 not (docs/modelling-log.md, twelfth session). w is not measured: a test's loops from several
  peaks at the flight's rates would give it.

Material damping is a viscoelastic (Maxwell) branch in parallel with the law, a spring k·EA in series with
a dashpot of relaxation time τ — with the elastic law, the standard linear solid. Its force T_b obeys

    dT_b/dt = k·EA·dε/dt − T_b/τ,

added to the law's tension while the element is taut (the total never pushes); rtns.core.damping integrates
it. Its loss factor tan δ(ω) = k·ωτ / (1 + (1 + k)·ω²τ²) peaks at ω = 1/(τ√(1 + k)), where
tan δ = k/(2√(1 + k)); :func:`maxwell_branch` places that peak, as a damping ratio ζ = tan δ/2, at the reference frequency. Unlike
a Kelvin–Voigt dashpot (T_d = β·EA·dε/dt), whose stress answers a velocity jump with an unbounded spike
and whose damping grows without limit with frequency, the branch stiffens by at most k·EA at high frequency:
a bar's snatch stays a finite, mesh-independent pulse (docs/modelling-log.md, 2026-12-15).

One branch's loss spans about a decade: ten times above its peak ζ has fallen to a fifth. Polymers (the
nylon webbing) lose about the same fraction per cycle over many decades instead. :func:`relaxation_spectrum`
gives such a material a Prony series, branches j in parallel (each as above, k_j·EA with τ_j, two a decade),
whose loss factor

    tan δ(ω) = Σ k_j·ωτ_j/(1 + ω²τ_j²) / (1 + Σ k_j·ω²τ_j²/(1 + ω²τ_j²))

is 2ζ across a frequency band. Constant loss cannot come without dispersion (Kramers–Kronig): the modulus
then rises across the band, by about the factor (f_high/f_low)^(4ζ/π) (ζ = 0.05 over three decades: 1.5).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize
from numba import njit

LINEAR = 0
PAPER_HYSTERESIS = 1
MEMORY = 2

N_LAW_PARAMS = 4


def law_arrays(law) -> tuple[int, np.ndarray]:
    """(id, parameter row) of a configured tension law (a :mod:`rtns.config.schema` law model)."""
    params = np.zeros(N_LAW_PARAMS)
    if law.kind == "linear":
        return LINEAR, params
    if law.kind == "paper_hysteresis":
        params[0] = law.hysteresis_coefficient
        return PAPER_HYSTERESIS, params
    if law.kind == "memory":
        ratio = law.unloading_stress_ratio
        params[0] = law.toe_strain
        params[1] = (9.0 * ratio - 1.0) / (1.0 - 3.0 * ratio)  # a of f(r) = (1 + a) r² / (1 + a r)
        params[2] = law.tip_rounding
        params[3] = 0.5 / law.toe_strain if law.toe_strain > 0.0 else 0.0  # the toe's EA·ε²/(2ε_t), a product
        return MEMORY, params
    raise ValueError(f"unknown tension law {law.kind!r}")


def maxwell_branch(damping_ratio: float, reference_frequency_hz: float) -> tuple[float, float]:
    """(k, τ) of the Maxwell branch whose loss peak is ζ = ``damping_ratio`` at ``reference_frequency_hz``:
    k/(4√(1 + k)) = ζ, i.e. k = (q² + √(q⁴ + 4q²))/2 with q = 4ζ, and τ = 1/(ω_ref·√(1 + k))."""
    q = 4.0 * damping_ratio
    k = 0.5 * (q * q + np.sqrt(q**4 + 4.0 * q * q))
    return float(k), float(1.0 / (2.0 * np.pi * reference_frequency_hz * np.sqrt(1.0 + k)))


BRANCHES_PER_DECADE = 2  # the fitted loss factor then stays within 5 % of the target inside the band


def relaxation_spectrum(damping_ratio: float, reference_frequency_hz: float,
                        band_hz: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(k_j, τ_j) of the material's viscoelastic branches: without a band, the one :func:`maxwell_branch` whose
    loss peaks at the reference frequency; with ``band_hz``, a Prony series whose damping ratio tan δ/2 is
    ``damping_ratio`` from band_hz[0] to band_hz[1]: relaxation frequencies 1/(2πτ_j) spaced evenly in log
    from half a spacing below the band to half a spacing above it, k_j ≥ 0 by non-negative least squares on
    the linear condition Σ k_j·(g_j − 2ζ·h_j) = 2ζ (g_j, h_j the loss and storage terms of the formula above)
    at 40 frequencies a decade across the band, each weighted by 1/E' from the fit before (so that the error
    in tan δ, not in the loss modulus, is what is least)."""
    if damping_ratio <= 0.0:
        return np.zeros(1), np.ones(1)
    if band_hz is None:
        k, tau = maxwell_branch(damping_ratio, reference_frequency_hz)
        return np.array([k]), np.array([tau])
    low, high = band_hz
    decades = math.log10(high / low)
    count = math.ceil(decades * BRANCHES_PER_DECADE) + 2
    beyond = 10.0 ** (0.5 / BRANCHES_PER_DECADE)  # half a spacing past either end, so the edges keep their loss
    tau = 1.0 / (2.0 * np.pi * np.geomspace(low / beyond, high * beyond, count))
    omega = 2.0 * np.pi * np.geomspace(low, high, max(40, math.ceil(40 * decades)))[:, None]
    wt = omega * tau
    loss, storage = wt / (1.0 + wt * wt), wt * wt / (1.0 + wt * wt)
    rows, target = loss - 2.0 * damping_ratio * storage, np.full(omega.shape[0], 2.0 * damping_ratio)
    modulus = np.ones(omega.shape[0])
    for _ in range(4):  # the residual is E'' − 2ζE'; weighted by 1/E' it is E'·(tan δ − 2ζ)/E', the relative one
        k, _ = scipy.optimize.nnls(rows / modulus[:, None], target / modulus)
        modulus = 1.0 + storage @ k
    return k, tau


def loss_factor(k: np.ndarray, tau: np.ndarray, frequency_hz) -> np.ndarray:
    """tan δ of the branches (k_j, τ_j) in parallel with a unit spring, at each frequency."""
    wt = 2.0 * np.pi * np.asarray(frequency_hz, float)[..., None] * np.asarray(tau)
    return (wt / (1.0 + wt * wt)) @ k / (1.0 + (wt * wt / (1.0 + wt * wt)) @ k)


@njit(cache=True, inline="always")
def backbone(params, axial_stiffness, strain):
    """First-loading curve of the memory law: quadratic toe, then linear (slope EA)."""
    toe = params[0]
    if strain <= 0.0:
        return 0.0
    if strain < toe:
        return axial_stiffness * strain * strain * params[3]
    return axial_stiffness * (strain - 0.5 * toe)


@njit(cache=True, inline="always")
def unloading_curve(params, axial_stiffness, r, peak_strain):
    """The memory law's pointed unloading curve T_b(ε_p)·f(r) at r = ε/ε_p, f(r) = (1 + a)·r²/(1 + a·r)."""
    a = params[1]
    return backbone(params, axial_stiffness, peak_strain) * (1.0 + a) * r * r / (1.0 + a * r)


@njit(cache=True, inline="always")
def tip_excess(params, axial_stiffness, strain, r, unloading):
    """What a rounded tip adds to the unloading curve's tension ``unloading`` at ε = r·ε_p: S(ξ)·(T_b(ε) − T_u),
    S = 3ξ² − 2ξ³, ξ = (r − 1 + w)/w, for r > 1 − w; 0 below and for a pointed tip (w = 0)."""
    rounding = params[2]
    if r <= 1.0 - rounding:
        return 0.0
    xi = (r - 1.0 + rounding) / rounding
    return xi * xi * (3.0 - 2.0 * xi) * (backbone(params, axial_stiffness, strain) - unloading)


@njit(cache=True, inline="always")
def tension(law_id, params, axial_stiffness, strain, strain_rate, peak_strain):
    """Elastic tension (N) of one element.

    ``params`` is the law's parameter row as a tuple of floats (scalars, not an array view: passing arrays
    into a kernel costs reference counting on every call), ``strain`` = (l − l0)/l0, ``strain_rate`` =
    (dl/dt)/l0, ``peak_strain`` the largest strain reached before this step (memory law only).
    """
    if law_id == MEMORY:
        if strain <= 0.0:
            return 0.0
        if strain >= peak_strain:
            return backbone(params, axial_stiffness, strain)
        r = strain / peak_strain
        unloading = unloading_curve(params, axial_stiffness, r, peak_strain)
        return unloading + tip_excess(params, axial_stiffness, strain, r, unloading)
    # written without early returns: strains hover around zero in slack spans, and unpredictable branches
    # cost more than the arithmetic
    force = axial_stiffness * max(strain, 0.0)
    if law_id == PAPER_HYSTERESIS and strain_rate < 0.0:
        force *= params[0]
    return force


@njit(cache=True)
def loading_strain(law_id, params, axial_stiffness, force):
    """Strain at which an element on its loading branch (no memory yet) carries ``force``."""
    if force <= 0.0:
        return 0.0
    if law_id == MEMORY:
        toe = params[0]
        if force < 0.5 * axial_stiffness * toe:
            return np.sqrt(2.0 * toe * force / axial_stiffness)
        return force / axial_stiffness + 0.5 * toe
    return force / axial_stiffness


@njit(cache=True)
def unloading_area(r, a):
    """∫0^r s²/(1 + a·s) ds, the unloading curve's area in units of T_peak·ε_peak/(1 + a)."""
    x = a * r
    if abs(x) < 1e-3:  # the closed form cancels: its series to O(x⁴)
        return r**3 * (1.0 / 3.0 - x / 4.0 + x * x / 5.0 - x**3 / 6.0)
    return (0.5 * x * x - x + np.log1p(x)) / a**3


_GAUSS_POINTS, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(8)


@njit(cache=True)
def tip_area(params, axial_stiffness, strain, peak_strain):
    """∫ :func:`tip_excess` ds from (1 − w)·ε_p to ε (N, per unit rest length): what a rounded tip adds to the
    area under the unloading curve up to the strain ε ≤ ε_p (8-point Gauss–Legendre; 0 for w = 0)."""
    start = (1.0 - params[2]) * peak_strain
    if params[2] <= 0.0 or strain <= start:
        return 0.0
    half = 0.5 * (strain - start)
    total = 0.0
    for k in range(_GAUSS_POINTS.size):
        s = start + half * (1.0 + _GAUSS_POINTS[k])
        r = s / peak_strain
        total += _GAUSS_WEIGHTS[k] * tip_excess(params, axial_stiffness, s, r,
                                                unloading_curve(params, axial_stiffness, r, peak_strain))
    return half * total


@njit(cache=True)
def energy_at_peak(law_id, params, axial_stiffness, rest_length, strain):
    """:func:`stored_energy` of one element whose present strain is its peak."""
    if strain <= 0.0:
        return 0.0
    if law_id == MEMORY:
        a = params[1]
        pointed = backbone(params, axial_stiffness, strain) * strain * (1.0 + a) * unloading_area(1.0, a)
        return rest_length * (pointed + tip_area(params, axial_stiffness, strain, strain))
    return 0.5 * axial_stiffness * strain * strain * rest_length


# first loading (the backbone without memory) over arrays of elements: the draped state's law and tangent
# (rtns.system.statics) and the energy account


def loading_tension(strain, stiffness, toe):
    """T(ε) and dT/dε on first loading: 0 while slack, EA·ε²/(2ε_t) on the toe, EA·(ε − ε_t/2) beyond."""
    strain = np.asarray(strain, float)
    safe_toe = np.where(toe > 0, toe, 1.0)
    on_toe = strain < toe
    taut = strain > 0
    force = np.where(on_toe, stiffness * strain * strain / (2.0 * safe_toe), stiffness * (strain - 0.5 * toe))
    slope = np.where(on_toe, stiffness * strain / safe_toe, stiffness)
    return np.where(taut, force, 0.0), np.where(taut, slope, 0.0)


def loading_energy(strain, stiffness, toe, rest_length):
    """Elastic energy l0·∫T dε stored on first loading (J)."""
    strain = np.asarray(strain, float)
    safe_toe = np.where(toe > 0, toe, 1.0)
    toe_part = stiffness * strain**3 / (6.0 * safe_toe)
    beyond = stiffness * (toe**2 / 6.0 + 0.5 * (strain**2 - toe**2) - 0.5 * toe * (strain - toe))
    return rest_length * np.where(strain > 0, np.where(strain < toe, toe_part, beyond), 0.0)


def loading_strains(force, stiffness, toe):
    """Inverse of :func:`loading_tension` for T ≥ 0 (:func:`loading_strain` over arrays)."""
    force = np.maximum(np.asarray(force, float), 0.0)
    on_toe = force < 0.5 * stiffness * toe
    return np.where(on_toe, np.sqrt(2.0 * toe * force / stiffness), force / stiffness + 0.5 * toe)


def stored_energy(law_id, params, axial_stiffness, rest_length, strain, peak_strain):
    """Energy (J) each element would give back on unloading to slack (arrays over elements).

    Linear and eq. (41): ½·EA·ε²·l0 (the loading branch; eq. 41's unloading returns less, which the energy
    account books as hysteresis). Memory law: the area under the current unloading curve,
    l0·T_b(ε_p)·ε_p·(1 + a)·∫0^(ε/ε_p) s²/(1 + a s) ds, with ε_p the peak including the present strain, plus
    what a rounded tip adds (:func:`tip_area`).
    """
    strain = np.maximum(np.asarray(strain, float), 0.0)
    energy = 0.5 * axial_stiffness * strain**2 * rest_length
    memory = np.asarray(law_id) == MEMORY
    if np.any(memory):
        p = params[memory]
        eps = strain[memory]
        peak = np.maximum(peak_strain[memory], eps)
        toe, a, ea = p[:, 0], p[:, 1], axial_stiffness[memory]
        t_peak, _ = loading_tension(peak, ea, toe)
        ratio = np.divide(eps, peak, out=np.zeros_like(eps), where=peak > 0)
        area = np.array([unloading_area(r, ak) for r, ak in zip(ratio, a)])
        tip = np.array([tip_area(row, e, x, pk) for row, e, x, pk in zip(p, ea, eps, peak)])
        energy[memory] = rest_length[memory] * (t_peak * peak * (1.0 + a) * area + tip)
    return energy
