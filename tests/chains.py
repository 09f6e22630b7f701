"""Builders and invariants shared by the theory-tier tests.

Every test describes its case with the plain-chain form of the configuration (``chain``: explicit nodes and
segments), built here so that no test copies a configuration dictionary. Only rtns's public API is used:
``rtns.load_config``, ``rtns.simulate``, ``rtns.build_system`` and the result's ``dataset``.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

import rtns

G = 9.80665  # the schema's default gravity, m/s²


# --- configuration pieces ----------------------------------------------------------------------------------


def node(mass, x, y, vx=0.0, vy=0.0, *, fixed=False, held=False) -> dict:
    return dict(mass_kg=float(mass), x_m=float(x), y_m=float(y), vx_mps=float(vx), vy_mps=float(vy),
                fixed=bool(fixed), held=bool(held))


def linear_law() -> dict:
    return {"kind": "linear"}


def hysteresis_law(a: float) -> dict:
    return {"kind": "paper_hysteresis", "hysteresis_coefficient": float(a)}


def segment(ea, rest_length, law: dict | None = None) -> dict:
    return dict(ea_N=float(ea), rest_length_m=float(rest_length), tension_law=law or linear_law())


def numerics(t_end, *, dt=None, output_interval=1e-3, integrator="rk4", safety_factor=None,
             stop_at_landing=False) -> dict:
    out = dict(integrator=integrator, t_end_s=float(t_end), output_interval_s=float(output_interval),
               stop_at_landing=bool(stop_at_landing))
    if dt is not None:
        out["dt_s"] = float(dt)
    if safety_factor is not None:
        out["safety_factor"] = float(safety_factor)
    return out


def rocket(*, mass=4.0, inertia=0.5, l0=0.5, pitch_deg=0.0, x=0.0, y=0.0, vx=0.0, vy=0.0, pitch_rate_deg=0.0,
           fitting_mass=0.0) -> dict:
    return dict(mass_kg=mass, moment_of_inertia_kg_m2=inertia, centroid_to_tail_m=l0, launch_angle_deg=pitch_deg,
                centroid_x_m=x, centroid_y_m=y, tow_fitting_mass_kg=fitting_mass, initial_velocity_x_mps=vx,
                initial_velocity_y_mps=vy, initial_pitch_rate_deg_per_s=pitch_rate_deg)


def rocket_tail(r: dict) -> np.ndarray:
    """Tow point P = C − l0·(cos θ0, sin θ0), eq. (10)."""
    th = np.radians(r["launch_angle_deg"])
    return np.array([r["centroid_x_m"], r["centroid_y_m"]]) - r["centroid_to_tail_m"] * np.array(
        [np.cos(th), np.sin(th)]
    )


def config(nodes: Sequence[dict], segments: Sequence[dict], *, gravity=G, num: dict, solve_statics=False,
           rocket_table: dict | None = None, release: dict | None = None, name="theory-test"):
    """A validated SystemConfig of the plain-chain form (``rocket_table`` given: node 0 is its tow point).

    The theory tier runs the paper's model on purpose: no air, no ground, no damping (each is opt-in)."""
    data = dict(
        name=name,
        model="paper",
        environment=dict(gravity_mps2=float(gravity), air_density_kg_m3=0.0),
        numerics=num,
        chain=dict(nodes=list(nodes), segments=list(segments), solve_statics=solve_statics,
                   attach_to_rocket=rocket_table is not None),
    )
    if rocket_table is not None:
        data["rocket"] = rocket_table
        data["thrust"] = {"kind": "none"}
    if release is not None:
        data["release"] = release
    return rtns.load_config(data)


def lone_rocket(r: dict, num: dict, *, gravity=G, air_density=0.0, **tables):
    """A validated SystemConfig (model = "full") of a rocket whose line never pulls: node 0, its tow point,
    holds the rocket table's tow fitting mass (M_d of eq. 35) and is joined to a fixed node a metre or so
    above the tail by one segment 1 km long at rest, slack for good. ``tables``: further top-level tables
    (thrust, ground, launch_rail); the rocket's own ``aerodynamics`` goes in ``r``."""
    tail = rocket_tail(r)
    anchor = (tail[0], abs(tail[1]) + 1.0)  # at or above the ground, which [ground] requires of an anchor
    data = dict(
        name="lone-rocket",
        model="full",
        environment=dict(gravity_mps2=float(gravity), air_density_kg_m3=float(air_density)),
        numerics=num,
        rocket=r,
        chain=dict(nodes=[node(r["tow_fitting_mass_kg"], *tail), node(0.0, *anchor, fixed=True)],
                   segments=[segment(1.0e3, 1.0e3)], attach_to_rocket=True),
    )
    data.update(tables)
    return rtns.load_config(data)


def uniform_chain(points, *, density, ea, rest_length=None, law: dict | None = None, fixed: Iterable[int] = (),
                  velocities=None, extra_mass: dict[int, float] | None = None) -> tuple[list, list]:
    """Nodes and segments of a uniform line of linear density ``density`` (kg per unstretched m) through
    ``points`` (n, 2): each segment's mass lumped half to each end (as rtns meshes its sections).

    ``rest_length``: one value per segment (default: the distances between consecutive points, i.e. a
    line laid exactly at rest length); ``extra_mass``: kg added to chosen nodes (a puller, a bar)."""
    points = np.asarray(points, float)
    n = points.shape[0]
    if rest_length is None:
        rest_length = np.hypot(*np.diff(points, axis=0).T)
    rest_length = np.broadcast_to(np.asarray(rest_length, float), (n - 1,))
    mass = np.zeros(n)
    mass[:-1] += 0.5 * density * rest_length
    mass[1:] += 0.5 * density * rest_length
    for i, m in (extra_mass or {}).items():
        mass[i] += m
    velocities = np.zeros((n, 2)) if velocities is None else np.asarray(velocities, float)
    fixed = set(int(i) % n for i in fixed)
    nodes = [node(mass[i], *points[i], *velocities[i], fixed=i in fixed) for i in range(n)]
    segments = [segment(ea, rest_length[k], law) for k in range(n - 1)]
    return nodes, segments


def straight(n_segments, length, start=(0.0, 0.0), direction=(1.0, 0.0)) -> np.ndarray:
    """n_segments + 1 equally spaced points on a straight line of ``length`` from ``start``."""
    s = np.linspace(0.0, length, n_segments + 1)
    return np.asarray(start, float) + np.outer(s, np.asarray(direction, float) / np.hypot(*direction))


# --- invariants from a result's dataset ---------------------------------------------------------------------


def element_strain(ds) -> np.ndarray:
    """(time, element) engineering strain (l − l0)/l0 from the sampled node positions."""
    dx = np.diff(ds.node_x.values, axis=1)
    dy = np.diff(ds.node_y.values, axis=1)
    return np.hypot(dx, dy) / ds.rest_length.values - 1.0


def elastic_energy(ds, ea) -> np.ndarray:
    """Σ ½·EA·ε²·l0 over the taut elements (the linear law's potential, zero when slack)."""
    eps = np.clip(element_strain(ds), 0.0, None)
    return (0.5 * np.asarray(ea) * eps**2 * ds.rest_length.values).sum(axis=1)


def node_energy(ds, gravity) -> np.ndarray:
    """Kinetic plus gravity potential energy of all the lumped masses (node 0 included)."""
    m = ds.node_mass.values
    kinetic = 0.5 * (m * (ds.node_vx.values**2 + ds.node_vy.values**2)).sum(axis=1)
    return kinetic + gravity * (m * ds.node_y.values).sum(axis=1)


def rocket_energy(ds, r: dict, gravity) -> np.ndarray:
    """½m|v_C|² + ½J θ̇² + m g y_C of the rigid rocket (its tow point P is a node, counted in node_energy)."""
    omega = np.radians(ds.rocket_pitch_rate_deg_per_s.values)
    return (0.5 * r["mass_kg"] * (ds.rocket_vx.values**2 + ds.rocket_vy.values**2)
            + 0.5 * r["moment_of_inertia_kg_m2"] * omega**2 + r["mass_kg"] * gravity * ds.rocket_y.values)


def momentum(ds, rocket_mass=0.0) -> np.ndarray:
    """(time, 2) total linear momentum: rocket centroid (if any) plus every node."""
    m = ds.node_mass.values
    p = np.stack([(m * ds.node_vx.values).sum(axis=1), (m * ds.node_vy.values).sum(axis=1)], axis=1)
    if rocket_mass:
        p += rocket_mass * np.stack([ds.rocket_vx.values, ds.rocket_vy.values], axis=1)
    return p


def crossing_time(t, signal, level) -> float:
    """First time the sampled ``signal`` reaches ``level`` (upwards), linearly interpolated; NaN if never."""
    above = np.flatnonzero(signal >= level)
    if above.size == 0:
        return float("nan")
    k = above[0]
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - signal[k - 1]) * (t[k] - t[k - 1]) / (signal[k] - signal[k - 1]))
