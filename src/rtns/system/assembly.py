"""System assembly: a validated configuration becomes the arrays the kernels integrate.

The towed line is a chain of lumped masses (Section 2.3): each segment's mass is split half to each of its
end nodes, a supporting bar's mass is added to its node, and element k joins nodes k and k+1. Node 0 is the
tow point P at the rocket's tail; with a rocket it is carried rigidly (eq. 10) and its mass is M_d of eq. (35).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rtns.config.loading import ConfigError
from rtns.config.schema import SystemConfig
from rtns.core import kinds
from rtns.physics import tension, thrust
from rtns.system.statics import StaticsError, solve_draped_state


@dataclass(frozen=True)
class RocketBody:
    mass: float
    inertia: float
    tail_distance: float  # l0
    pitch: float  # θ0 (rad)
    centroid: np.ndarray  # (2,)
    velocity: np.ndarray  # (2,)
    pitch_rate: float  # rad/s

    def axis(self) -> np.ndarray:
        return np.array([math.cos(self.pitch), math.sin(self.pitch)])

    def tail(self) -> np.ndarray:
        return self.centroid - self.tail_distance * self.axis()

    def tail_velocity(self) -> np.ndarray:
        return self.velocity + self.tail_distance * self.pitch_rate * np.array(
            [math.sin(self.pitch), -math.cos(self.pitch)]
        )


@dataclass(frozen=True)
class System:
    """Everything the integrator needs, as arrays in SI units, plus names for the results."""

    node_mass: np.ndarray
    node_position: np.ndarray
    node_velocity: np.ndarray
    node_kind: np.ndarray
    node_section: np.ndarray  # section name of each node (a bar node takes the section it starts)
    node_is_bar: np.ndarray
    rest_length: np.ndarray
    axial_stiffness: np.ndarray
    law_id: np.ndarray
    law_params: np.ndarray
    element_section: np.ndarray
    rocket: RocketBody | None
    thrust_times: np.ndarray
    thrust_forces: np.ndarray
    gravity: float
    tow_elements: np.ndarray  # the first section: the wire rope
    retaining_elements: np.ndarray  # the last section when it ends at a fixing point
    statics_residual_N: float | None = None
    statics_iterations: int | None = None
    section_names: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_nodes(self) -> int:
        return self.node_mass.size

    @property
    def bar_nodes(self) -> np.ndarray:
        return np.flatnonzero(self.node_is_bar)

    @property
    def burnout_s(self) -> float | None:
        return thrust.burnout_time(self.thrust_times, self.thrust_forces)


def build_system(config: SystemConfig) -> System:
    """Assemble the chain, lay it out and solve its initial draped state."""
    times, forces = _thrust_table(config)
    rocket = _rocket_body(config)
    parts = _chain_parts(config) if config.chain is not None else _line_parts(config, rocket)
    position = parts["position"]
    if parts["solve_statics"]:
        anchored = parts["anchored"]
        try:
            solution = solve_draped_state(
                position, parts["node_mass"], parts["rest_length"], parts["axial_stiffness"],
                config.environment.gravity_mps2, anchored,
            )
        except StaticsError as err:
            raise ConfigError(f"initial draped state (eq. 43): {err}") from None
        position, residual, iterations = solution.position, solution.residual_N, solution.newton_iterations
    else:
        residual = iterations = None
    return System(
        node_mass=parts["node_mass"],
        node_position=position,
        node_velocity=parts["velocity"],
        node_kind=parts["kind"],
        node_section=np.array(parts["node_section"]),
        node_is_bar=parts["is_bar"],
        rest_length=parts["rest_length"],
        axial_stiffness=parts["axial_stiffness"],
        law_id=parts["law_id"],
        law_params=parts["law_params"],
        element_section=np.array(parts["element_section"]),
        rocket=rocket,
        thrust_times=times,
        thrust_forces=forces,
        gravity=config.environment.gravity_mps2,
        tow_elements=parts["tow_elements"],
        retaining_elements=parts["retaining_elements"],
        statics_residual_N=residual,
        statics_iterations=iterations,
        section_names=tuple(parts["section_names"]),
    )


def _thrust_table(config: SystemConfig) -> tuple[np.ndarray, np.ndarray]:
    spec = config.thrust
    if spec.kind == "constant":
        return thrust.constant_table(spec.thrust_N, spec.burn_time_s)
    if spec.kind == "table":
        try:
            times, forces = thrust.read_thrust_file(spec.file)
        except thrust.ThrustFileError as err:
            raise ConfigError(f"thrust.file: {err}") from None
        return times, forces * spec.scale
    return thrust.no_thrust_table()


def _rocket_body(config: SystemConfig) -> RocketBody | None:
    r = config.rocket
    if r is None:
        return None
    return RocketBody(
        mass=r.mass_kg,
        inertia=r.moment_of_inertia_kg_m2,
        tail_distance=r.centroid_to_tail_m,
        pitch=math.radians(r.launch_angle_deg),
        centroid=np.array([r.centroid_x_m, r.centroid_y_m]),
        velocity=np.array([r.initial_velocity_x_mps, r.initial_velocity_y_mps]),
        pitch_rate=math.radians(r.initial_pitch_rate_deg_per_s),
    )


def _law_rows(laws) -> tuple[np.ndarray, np.ndarray]:
    ids, rows = zip(*(tension.law_arrays(law) for law in laws))
    return np.array(ids, dtype=np.int64), np.vstack(rows)


def _line_parts(config: SystemConfig, rocket: RocketBody) -> dict:
    """Mesh the sections from the tow point to the fixing point and place the anchors."""
    rest, stiff, laws, elem_section = [], [], [], []
    node_mass = [config.rocket.tow_fitting_mass_kg]
    node_section, is_bar = [config.sections[0].name], [False]
    held_sections = set(config.release.held_sections)
    held_nodes = []
    for s in config.sections:
        target = s.segment_length_m or config.mesh.segment_length_m
        n_seg = max(1, round(s.length_m / target))
        seg_len = s.length_m / n_seg
        if s.supporting_bar_mass_kg is not None:
            node_mass[-1] += s.supporting_bar_mass_kg
            is_bar[-1] = True
            node_section[-1] = s.name
        for _ in range(s.units):
            for k in range(n_seg):
                half = 0.5 * s.linear_density_kg_per_m * seg_len
                node_mass[-1] += half
                node_mass.append(half)
                node_section.append(s.name)
                is_bar.append(False)
                if s.name in held_sections:
                    held_nodes.append(len(node_mass) - 1)
                rest.append(seg_len)
                stiff.append(s.axial_stiffness_N)
                laws.append(s.tension_law)
                elem_section.append(s.name)
            if s.supporting_bar_mass_kg is not None:
                node_mass[-1] += s.supporting_bar_mass_kg
                is_bar[-1] = True
    n = len(node_mass)
    is_bar = np.array(is_bar)
    position = np.zeros((n, 2))
    position[0] = rocket.tail()
    position[-1] = (config.fixing_point.x_m, config.fixing_point.y_m)
    bars = np.flatnonzero(is_bar)
    if bars.size:
        c = config.container
        position[bars, 0] = c.first_bar_x_m - c.bar_spacing_m * np.arange(bars.size)
        position[bars, 1] = c.rail_height_m
    anchored = np.zeros(n, dtype=bool)
    anchored[[0, n - 1]] = True
    anchored[bars] = True
    rest_a = np.array(rest)
    _check_spans(position, anchored, rest_a, np.array(elem_section))
    kind = np.full(n, kinds.FREE, dtype=np.int64)
    if config.release.hold_supporting_bars:
        kind[bars] = kinds.HELD
    kind[held_nodes] = kinds.HELD
    kind[0] = kinds.ATTACHED
    kind[-1] = kinds.FIXED
    velocity = np.zeros((n, 2))
    velocity[0] = rocket.tail_velocity()
    law_id, law_params = _law_rows(laws)
    sections = [s.name for s in config.sections]
    elem_section_a = np.array(elem_section)
    return dict(
        node_mass=np.array(node_mass),
        position=position,
        velocity=velocity,
        kind=kind,
        node_section=node_section,
        is_bar=is_bar,
        rest_length=rest_a,
        axial_stiffness=np.array(stiff),
        law_id=law_id,
        law_params=law_params,
        element_section=elem_section,
        tow_elements=np.flatnonzero(elem_section_a == sections[0]),
        retaining_elements=np.flatnonzero(elem_section_a == sections[-1]) if len(sections) > 1 else np.zeros(0, int),
        anchored=anchored,
        solve_statics=True,
        section_names=sections,
    )


def _check_spans(position, anchored, rest_length, element_section, max_strain=0.02):
    """A span whose anchors lie farther apart than its line can stretch is an impossible layout."""
    anchors = np.flatnonzero(anchored)
    for a, b in zip(anchors[:-1], anchors[1:]):
        chord = float(np.hypot(*(position[b] - position[a])))
        length = float(rest_length[a:b].sum())
        if chord > length * (1.0 + max_strain):
            names = ", ".join(dict.fromkeys(element_section[a:b]))
            raise ConfigError(
                f"impossible layout: the line between nodes {a} and {b} ({names}) is {length:.3f} m long but "
                f"its ends are {chord:.3f} m apart before launch (more than {max_strain:.0%} stretch); "
                "lengthen the section or move the container, rocket or fixing point"
            )


def _chain_parts(config: SystemConfig) -> dict:
    chain = config.chain
    n = len(chain.nodes)
    position = np.array([[p.x_m, p.y_m] for p in chain.nodes])
    velocity = np.array([[p.vx_mps, p.vy_mps] for p in chain.nodes])
    kind = np.array(
        [kinds.FIXED if p.fixed else kinds.HELD if p.held else kinds.FREE for p in chain.nodes], dtype=np.int64
    )
    if chain.attach_to_rocket:
        body = _rocket_body(config)
        gap = float(np.hypot(*(position[0] - body.tail())))
        if gap > 1e-6 * max(1.0, body.tail_distance):
            raise ConfigError(
                f"chain.nodes.0: an attached node must sit at the rocket's tail {body.tail().tolist()} "
                f"(it is {gap:.3g} m away)"
            )
        kind[0] = kinds.ATTACHED
        velocity[0] = body.tail_velocity()
    law_id, law_params = _law_rows([s.tension_law for s in chain.segments])
    rest = np.array([s.rest_length_m for s in chain.segments])
    anchored = kind != kinds.FREE
    if chain.solve_statics and not (anchored[0] and anchored[-1]):
        raise ConfigError("chain.solve_statics: both end nodes must be fixed, held or attached")
    return dict(
        node_mass=np.array([p.mass_kg for p in chain.nodes]),
        position=position,
        velocity=velocity,
        kind=kind,
        node_section=["chain"] * n,
        is_bar=np.zeros(n, dtype=bool),
        rest_length=rest,
        axial_stiffness=np.array([s.ea_N for s in chain.segments]),
        law_id=law_id,
        law_params=law_params,
        element_section=["chain"] * (n - 1),
        tow_elements=np.arange(n - 1),
        retaining_elements=np.zeros(0, dtype=int),
        anchored=anchored,
        solve_statics=chain.solve_statics,
        section_names=["chain"],
    )
