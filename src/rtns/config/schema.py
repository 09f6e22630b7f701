"""Validated description of a rocket-towed system (pydantic models).

Everything a run needs is in one :class:`SystemConfig`. Units are SI in every field; the only angles are the
fields named ``*_deg`` (degrees, converted once in :mod:`rtns.system.assembly`). Unknown keys, NaN, infinities,
non-positive masses, lengths and moduli are rejected here, at the boundary, with a message naming the field.

Two ways to describe the towed line:

* ``sections`` (the rocket-towed net form): an ordered list of line sections from the rocket's tail to the
  fixing point — wire rope, front transition, net (units separated by supporting bars), back transition,
  retaining rope — meshed automatically, laid in the container and solved for its draped state (eq. 43).
* ``chain`` (the plain-chain form, for textbook cases): explicit nodes (mass, position, velocity, fixed or
  held) and the segments between consecutive nodes (EA, rest length, tension law), with or without a rocket.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, model_validator

# Upper bounds are physical, generous by orders of magnitude: a value past them is a typo, and would
# otherwise overflow or stall the run instead of being refused here.
Coordinate = Annotated[float, Field(ge=-1e5, le=1e5, description="m")]
Speed = Annotated[float, Field(ge=-1e4, le=1e4, description="m/s")]
Length = Annotated[float, Field(ge=1e-6, le=1e5, description="m")]
Coefficient = Annotated[float, Field(ge=0, le=1e3)]
DampingRatio = Annotated[float, Field(ge=0, le=10)]
Frequency = Annotated[float, Field(ge=1e-3, le=1e6, description="Hz")]
Name = Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z_][A-Za-z0-9_\-]*$")]


class Strict(BaseModel):
    """Base: unknown keys and non-finite numbers are errors."""

    # strict: `true` is not 1 kg and "4.0" is not a number (integers still pass as floats)
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_assignment=True, strict=True)


# --- tension laws -------------------------------------------------------------------------------------------


class LinearLaw(Strict):
    """Tension-only linear elasticity, eq. (39): T = EA·ε for ε > 0, else 0."""

    kind: Literal["linear"] = "linear"


class PaperHysteresisLaw(Strict):
    """The paper's hysteresis law, eq. (41), exactly as printed: EA·ε while stretching (dl/dt ≥ 0), a·EA·ε
    while contracting (dl/dt < 0), 0 when slack."""

    kind: Literal["paper_hysteresis"] = "paper_hysteresis"
    hysteresis_coefficient: float = Field(gt=0, le=1, description="a in eq. (41): net 0.37, retaining rope 0.23")


class MemoryLaw(Strict):
    """Load-memory law for woven belts and fabric ropes (rtns.physics.tension): a pre-tightening toe on
    first loading, unloading and reloading below the largest strain reached along a softer curve."""

    kind: Literal["memory"] = "memory"
    toe_strain: float = Field(
        0.01, ge=0, le=0.5, description="strain over which the slack weave tightens (slope 0 → EA); nylon webbing ~1 %"
    )
    unloading_stress_ratio: float = Field(
        0.1, gt=0, lt=1 / 3,
        description="fraction of the peak stress left at a third of the peak strain on unloading (Figure 6: 1/10)",
    )
    tip_rounding: float = Field(
        0.0, ge=0, le=0.6,
        description="fraction of the peak strain below the peak over which unloading leaves the backbone smoothly "
        "before it follows the unloading curve (0: a pointed tip, the unloading curve from the peak itself)",
    )


TensionLaw = Annotated[Union[LinearLaw, PaperHysteresisLaw, MemoryLaw], Field(discriminator="kind")]


# --- rocket and motor ---------------------------------------------------------------------------------------


class RocketAerodynamics(Strict):
    """Rocket aerodynamics relative to the air (rtns.physics.aerodynamics)."""

    reference_diameter_m: float = Field(gt=0, le=10, description="body diameter d; reference area S = πd²/4")
    axial_force_coefficient: Coefficient = Field(description="C_A on S")
    normal_force_slope_per_rad: Coefficient = Field(description="C_Nα on S, fins and body together")
    centre_of_pressure_behind_centroid_m: float = Field(
        ge=-100, le=100, description="x_cp; > 0 is statically stable"
    )
    pitch_damping_coefficient: float = Field(
        0.0, ge=-1e4, le=0, description="C_mq of the body beyond the fins' own"
    )


class RigidTow(Strict):
    """The paper's tow point: the first lumped mass held rigidly at the tail (eq. 10)."""

    kind: Literal["rigid"] = "rigid"


class BridleTow(Strict):
    """A swivel on a short strap: a tension-only spring-damper from the tail to the first lumped mass."""

    kind: Literal["bridle"] = "bridle"
    length_m: float = Field(gt=0, le=100)
    stiffness_N_per_m: float = Field(gt=0, le=1e10)
    damping_ratio: DampingRatio = Field(description="of the strap's mode with the tow fitting's mass")


TowAttachment = Annotated[Union[RigidTow, BridleTow], Field(discriminator="kind")]


class Rocket(Strict):
    mass_kg: float = Field(ge=1e-3, le=1e5)
    moment_of_inertia_kg_m2: float = Field(
        ge=1e-6, le=1e6, description="J0 about the centroid (Table 1 prints N·m²; it is kg·m²)"
    )
    centroid_to_tail_m: Length = Field(description="l0: centroid C to the tow point P at the tail, eq. (10)")
    launch_angle_deg: float = Field(gt=-90, lt=90, description="initial pitch θ0 above the horizontal")
    centroid_x_m: Coordinate
    centroid_y_m: Coordinate
    tow_fitting_mass_kg: float = Field(0.0, ge=0, le=1e4, description="mass lumped at P besides half the first segment")
    initial_velocity_x_mps: Speed = 0.0
    initial_velocity_y_mps: Speed = 0.0
    initial_pitch_rate_deg_per_s: float = Field(0.0, ge=-1e5, le=1e5)
    centroid_to_nose_m: Length = Field(0.25, description="for ground contact at the nose")
    aerodynamics: RocketAerodynamics | None = None
    tow: TowAttachment = Field(default_factory=RigidTow)


class NoThrust(Strict):
    kind: Literal["none"] = "none"


class ScaledThrust(Strict):
    """Motor-to-motor scatter of a thrust curve: its thrust and its time axis scaled (rtns.system.assembly)."""

    scale: float = Field(1.0, gt=0, le=100, description="multiplies every thrust value")
    burn_time_scale: float = Field(
        1.0, gt=0, le=100, description="multiplies every time of the curve: stretches the burn, the thrust values kept"
    )


class ConstantThrust(ScaledThrust):
    """Constant thrust F along the rocket axis for burn_time_s (Table 1: 1176 N for 1.8 s), eq. (36)."""

    kind: Literal["constant"] = "constant"
    thrust_N: float = Field(gt=0, le=1e8)
    burn_time_s: float = Field(gt=0, le=1e4)


class TableThrust(ScaledThrust):
    """Thrust-time table: a CSV file (time_s, thrust_N) or a RASP ``.eng`` motor file. Relative paths are taken
    from the configuration file's folder; thrust is linear between points and zero outside them."""

    kind: Literal["table"] = "table"
    file: str = Field(min_length=1)


Thrust = Annotated[Union[NoThrust, ConstantThrust, TableThrust], Field(discriminator="kind")]


# --- the towed line -----------------------------------------------------------------------------------------


class Section(Strict):
    """One stretch of the towed line. With ``units`` > 1 the section is that many identical units, each
    ``length_m`` long; with ``supporting_bar_mass_kg`` a rigid bar (a point mass in 2-D) sits at the start of the
    section and at the end of every unit, so a six-unit net carries seven bars."""

    name: Name
    length_m: Length = Field(description="rest length of the section, or of one unit when units > 1")
    linear_density_kg_per_m: float = Field(ge=1e-6, le=1e4, description="a fishing line's 1e-5 kg/m and up")
    area_mm2: float = Field(gt=0, le=1e6, description="load-bearing cross-section (the four belts together for the net)")
    modulus_GPa: float = Field(gt=0, le=1e5, description="diamond's is 1200; more stands in for a rigid line")
    tension_law: TensionLaw = Field(default_factory=LinearLaw)
    units: int = Field(1, ge=1, le=10_000)
    supporting_bar_mass_kg: float | None = Field(None, ge=0, le=1e4)
    segment_length_m: float | None = Field(None, ge=1e-4, le=1e5, description="overrides mesh.segment_length_m here")
    damping_ratio: float = Field(
        0.0, ge=0, le=0.5, description="material damping ratio ζ, the peak of the viscoelastic branch's loss"
    )
    damping_reference_frequency_hz: float = Field(75.0, gt=0, le=1e6, description="where that peak lies")
    damping_band_hz: list[Frequency] | None = Field(
        None, min_length=2, max_length=2,
        description="instead of one peak at damping_reference_frequency_hz (then unused): the damping ratio "
        "held across this band (low, high), a Prony series of branches two a decade "
        "(rtns.physics.tension.relaxation_spectrum)"
    )
    bending_stiffness_N_m2: float = Field(
        0.0, ge=0, le=1e6, description="EI of the line: a rotational spring EI/l̄ at each joint inside the section"
    )
    bending_damping_N_m2_s: float = Field(
        0.0, ge=0, le=1e4, description="c_b of the line's bending loss: a rotational dashpot c_b/l̄ at each joint "
        "inside the section (rtns.physics.bending; integrated implicitly, rtns.core.damping.relax_joints)"
    )
    drag_width_m: float = Field(0.0, ge=0, le=100, description="characteristic width w for line drag")
    normal_drag_coefficient: Coefficient = Field(0.0, description="C_n on w per unit length")
    tangential_drag_coefficient: Coefficient = Field(0.0, description="C_t on w per unit length")
    supporting_bar_drag_area_m2: float = Field(0.0, ge=0, le=100, description="C_d·A of each supporting bar")

    @model_validator(mode="after")
    def _band_in_order(self):
        if self.damping_band_hz is not None:
            low, high = self.damping_band_hz
            if not low < high:
                raise ValueError(f"damping_band_hz: the low end ({low:g} Hz) must lie below the high end ({high:g} Hz)")
        return self

    def segment_count(self, mesh_segment_length_m: float) -> int:
        """Equal segments in one unit: its own segment length, else the mesh's (before any grading at bars)."""
        return max(1, round(self.length_m / (self.segment_length_m or mesh_segment_length_m)))

    @property
    def axial_stiffness_N(self) -> float:
        return self.modulus_GPa * 1e9 * self.area_mm2 * 1e-6

    @property
    def total_length_m(self) -> float:
        return self.length_m * self.units


class Container(Strict):
    """Where the supporting bars hang before launch: on rails at one height, equally spaced, the first bar
    (nearest the rocket) in front and the others behind it (towards -x)."""

    first_bar_x_m: Coordinate = 0.0
    rail_height_m: Coordinate
    bar_spacing_m: Length


class FixingPoint(Strict):
    x_m: Coordinate
    y_m: Coordinate


class ChainNode(Strict):
    mass_kg: float = Field(ge=0, le=1e9, description="a heavy node stands in for a fixed one")
    x_m: Coordinate
    y_m: Coordinate
    vx_mps: Speed = 0.0
    vy_mps: Speed = 0.0
    fixed: bool = False
    held: bool = Field(False, description="held in place until the release rule frees it")


class ChainSegment(Strict):
    ea_N: float = Field(gt=0, le=1e12)
    rest_length_m: float = Field(ge=1e-6, le=1e5)
    tension_law: TensionLaw = Field(default_factory=LinearLaw)


class Chain(Strict):
    """Explicit chain: segment k joins nodes k and k+1."""

    nodes: list[ChainNode] = Field(min_length=2)
    segments: list[ChainSegment] = Field(min_length=1)
    attach_to_rocket: bool = Field(False, description="node 0 is the rocket's tow point P (eq. 10)")
    solve_statics: bool = Field(False, description="move free nodes to static equilibrium first (eq. 43)")

    @model_validator(mode="after")
    def _consistent(self) -> "Chain":
        if len(self.segments) != len(self.nodes) - 1:
            raise ValueError(
                f"chain has {len(self.nodes)} nodes, so it needs {len(self.nodes) - 1} segments, "
                f"not {len(self.segments)}"
            )
        for i, node in enumerate(self.nodes):
            if node.mass_kg == 0 and not node.fixed and not (i == 0 and self.attach_to_rocket):
                raise ValueError(f"nodes.{i}.mass_kg: a free node needs a positive mass")
        return self


# --- run settings -------------------------------------------------------------------------------------------


class Environment(Strict):
    gravity_mps2: float = Field(9.80665, ge=0, le=100)
    air_density_kg_m3: float = Field(0.0, ge=0, le=100, description="0: no aerodynamics (the paper)")
    wind_speed_mps: float = Field(0.0, ge=-200, le=200, description="horizontal, + along the launch direction")
    wind_direction_deg: float = Field(
        0.0, ge=-180, le=180,
        description="where the wind blows to, from the launch direction (0: tailwind, 180: headwind); the 2-D "
        "model feels its component in the launch plane, cos(direction) of it",
    )
    wind_gust_mps: float = Field(
        0.0, ge=-200, le=200,
        description="a gust's excess over wind_speed_mps, held through the flight: a flight (1.5-3 s) is "
        "shorter than a gust (the 3 s gust of wind codes), so it flies in one quasi-steady wind",
    )
    wind_reference_height_m: Length = 10.0
    wind_profile_exponent: float = Field(0.0, ge=0, le=1, description="u = u_ref (y/y_ref)^α; 0: constant")


    @property
    def launch_plane_wind_mps(self) -> float:
        """The wind the 2-D model flies in at the reference height: mean and gust, along the launch plane."""
        return (self.wind_speed_mps + self.wind_gust_mps) * math.cos(math.radians(self.wind_direction_deg))


class Ground(Strict):
    """Ground contact at y = 0 for every node and the rocket (rtns.physics.ground)."""

    contact_frequency_hz: float = Field(30.0, gt=0, le=1e4)
    damping_ratio: DampingRatio = 0.7
    friction_coefficient: float = Field(0.5, ge=0, le=10)
    slip_speed_mps: float = Field(0.05, gt=0, le=100)


class LaunchRail(Strict):
    """The rocket slides along its launch direction, pitch fixed, for this length."""

    length_m: Length


class Stowage(Strict):
    """Sections stowed in the container and paid out through its mouth (rtns.core.equations): a stowed node
    enters the line at the mouth, at the line's speed, once the free part reaches it; until then the line
    leaving the mouth is held back by the holding force plus λ·v² (the momentum given to the paid-out
    material)."""

    sections: list[Name] = Field(min_length=1)
    mouth_x_m: Coordinate
    mouth_y_m: Coordinate
    holding_force_N: float = Field(0.0, ge=0, le=1e7)
    slip_speed_mps: float = Field(
        0.05, gt=0, le=100, description="the holding force builds up over this payout speed (regularised Coulomb friction), so "
        "a line that stops is held, not pulled back into the container",
    )
    initial_slack_m: float = Field(
        0.0, ge=0, le=1e5,
        description="line out of the mouth before launch beyond the straight distance from the tow point "
        "(the bridle's strap included): 0 lays it taut; the rest waits in the container",
    )


class Mesh(Strict):
    segment_length_m: float = Field(
        0.25, ge=1e-4, le=1e5, description="target segment length; each section is split evenly"
    )
    bar_grading_levels: int = Field(
        0, ge=0, le=10,
        description="halve the segments on either side of every supporting bar this many times towards it "
        "(L/2, L/4, …): resolves the bar's snatch, whose time M/√(EA·λ) is a few ms",
    )


class Release(Strict):
    """Initial constraint principle (Section 3.3.2), made explicit.

    A held node stays fixed until the x-component of its resultant force (tension + gravity, never the
    constraint force) exceeds ``threshold_N`` plus the rail friction ``rail_friction_coefficient`` times the
    downward load it puts on its rails; then it is free for good. The paper's bare "> 0" rule is
    ``threshold_N = 0, rail_friction_coefficient = 0``; round-off then frees interior bars, whose draped belts
    pull almost equally both ways, so the default keeps a small dry friction on the rails.
    """

    threshold_N: float = Field(0.0, ge=0, le=1e7)
    rail_friction_coefficient: float = Field(0.3, ge=0, le=10)
    hold_supporting_bars: bool = True
    held_sections: list[Name] = Field(default_factory=list, description="sections whose every node is held too")


class Numerics(Strict):
    integrator: Literal["rk4", "symplectic_euler", "verlet"] = "rk4"
    sub_stepped_sections: list[Name] = Field(
        default_factory=list,
        description="verlet only: sections whose elements' elastic forces are integrated with sub-steps "
        "inside each step (multiple time stepping), so that their stiffness does not set the step",
    )
    sub_step_bar_grading: bool = Field(
        False,
        description="verlet only: sub-step the segments that mesh.bar_grading_levels shortens next to each bar "
        "too, so that the finest of them (L/2^levels) do not set the step",
    )
    slow_forces: Literal["impulse", "extrapolated"] = Field(
        "impulse",
        description="verlet with sub-stepped sections: how the nodes of sub-stepped elements take the other "
        "forces over a step; 'extrapolated': held at their value at the step's start through the sub-steps, "
        "the change over the step added at its end; 'impulse': half a kick at each end of the step (r-RESPA), "
        "which resonates near whole multiples of the sub-stepped modes' half period; nothing without them",
    )
    verlet_evaluations: Literal[1, 2] = Field(
        1,
        description="verlet: evaluations of the whole model a step; 1: the closing evaluation, at the end "
        "velocities predicted to O(dt²) and after the material damping's update, opens the next step; 2: the "
        "next step evaluates anew and the damping is updated after the step (always so with slow_forces "
        "'impulse' and sub-stepped sections)",
    )
    dt_s: float | None = Field(
        None, ge=1e-12, le=1.0, description="fixed step; None: the stable-step rule (rtns.core.stepping)"
    )
    safety_factor: float = Field(0.5, ge=0.01, le=1, description="fraction of the integrator's stability limit")
    t_end_s: float = Field(10.0, gt=0, le=1e5)
    output_interval_s: float = Field(1e-3, ge=1e-7, le=1e3)
    stop_at_landing: bool = True
    until_rest: bool = Field(False, description="go on after landing until every node is still")
    rest_speed_mps: float = Field(0.05, gt=0, le=100, description="'still': no node faster than this")
    max_strain: float = Field(1.0, gt=0, le=100, description="a strain above this is a numerical blow-up, not physics")


MAX_NODES = 200_000  # ~50 MB of state per stage; far past any mesh that converges (prototype: ~400)
MAX_SAMPLED_VALUES = 300_000_000  # output rows × values per row: 2.4 GB of float64


class SystemConfig(Strict):
    name: str = "unnamed"
    description: str = ""
    model: Literal["paper", "full"] = "paper"
    rocket: Rocket | None = None
    thrust: Thrust = Field(default_factory=NoThrust)
    environment: Environment = Field(default_factory=Environment)
    mesh: Mesh = Field(default_factory=Mesh)
    release: Release = Field(default_factory=Release)
    numerics: Numerics = Field(default_factory=Numerics)
    sections: list[Section] | None = Field(None, min_length=1)
    container: Container | None = None
    fixing_point: FixingPoint | None = None
    chain: Chain | None = None
    ground: Ground | None = None
    launch_rail: LaunchRail | None = None
    stowage: Stowage | None = None

    @model_validator(mode="after")
    def _layout(self) -> "SystemConfig":
        if (self.sections is None) == (self.chain is None):
            raise ValueError("give exactly one of 'sections' (towed line) or 'chain' (explicit nodes)")
        if self.chain is not None:
            if self.chain.attach_to_rocket and self.rocket is None:
                raise ValueError("chain.attach_to_rocket: needs a [rocket] table")
            return self
        if self.rocket is None:
            raise ValueError("rocket: a towed line ('sections') needs a [rocket] table")
        if self.fixing_point is None:
            raise ValueError("fixing_point: a towed line ('sections') must end at a fixing point")
        names = [s.name for s in self.sections]
        if len(set(names)) != len(names):
            raise ValueError(f"sections: names must be unique, got {names}")
        for path, listed in (("release.held_sections", self.release.held_sections),
                             ("numerics.sub_stepped_sections", self.numerics.sub_stepped_sections)):
            for name in listed:
                if name not in names:
                    raise ValueError(f"{path}: no section named {name!r} (sections: {names})")
        if self.numerics.sub_stepped_sections and self.numerics.integrator != "verlet":
            raise ValueError(
                f"numerics.sub_stepped_sections: only the verlet integrator sub-steps sections, not "
                f"{self.numerics.integrator!r}; set it to [] or numerics.integrator to \"verlet\""
            )
        if self.numerics.sub_step_bar_grading and self.numerics.integrator != "verlet":
            raise ValueError(
                f"numerics.sub_step_bar_grading: only the verlet integrator sub-steps, not "
                f"{self.numerics.integrator!r}; set it to false or numerics.integrator to \"verlet\""
            )
        stowed = set(self.stowage.sections) if self.stowage else set()
        on_rails = [s.name for s in self.sections if s.supporting_bar_mass_kg is not None and s.name not in stowed]
        if on_rails and self.container is None:
            raise ValueError(f"container: sections with supporting bars on rails ({on_rails}) need a [container]")
        if self.rocket.centroid_y_m <= 0:
            raise ValueError("rocket.centroid_y_m: the rocket must start above the ground (y > 0)")
        if self.launch_rail is not None:
            reach = sum(s.total_length_m for s in self.sections)
            if self.launch_rail.length_m >= reach:
                raise ValueError(
                    f"launch_rail.length_m: {self.launch_rail.length_m} m is not shorter than the whole towed "
                    f"line ({reach:.3g} m): the rocket would never leave the rail"
                )
        if self.stowage is not None:
            stowed = self.stowage.sections
            if stowed != names[: len(stowed)]:
                raise ValueError(
                    f"stowage.sections: must be the first sections in order from the rocket, got {stowed} "
                    f"(sections: {names})"
                )
        return self

    @model_validator(mode="after")
    def _size(self) -> "SystemConfig":
        """Refuse a run too large to hold in memory before anything is allocated, naming what makes it so."""
        if self.chain is not None:
            nodes, biggest = len(self.chain.nodes), "chain.nodes"
        else:
            counts = {}
            for i, s in enumerate(self.sections or []):
                graded = 2 * self.mesh.bar_grading_levels if s.supporting_bar_mass_kg is not None else 0
                counts[i] = s.units * (s.segment_count(self.mesh.segment_length_m) + graded)
            nodes = sum(counts.values()) + 1
            worst = max(counts, key=counts.get)
            s = self.sections[worst]
            biggest = (f"sections.{worst} ({s.name}): {s.units} unit(s) of {s.length_m:g} m in segments of "
                       f"{s.segment_length_m or self.mesh.segment_length_m:g} m (mesh.segment_length_m)")
        if nodes > MAX_NODES:
            raise ValueError(f"the mesh would have {nodes:.3g} nodes, more than {MAX_NODES:,}; the most from {biggest}")
        rows = self.numerics.t_end_s / self.numerics.output_interval_s
        if rows * (4 * nodes + 8) > MAX_SAMPLED_VALUES:
            raise ValueError(
                f"numerics.output_interval_s: {rows:.3g} samples of {nodes} nodes up to numerics.t_end_s would not "
                f"fit in memory (more than {MAX_SAMPLED_VALUES:.1e} values); sample less often or end sooner"
            )
        return self

    @model_validator(mode="after")
    def _paper_model_is_the_papers(self) -> "SystemConfig":
        """model = "paper" is the paper's model exactly: none of the physics it lacks may be switched on."""
        if self.model != "paper":
            return self
        extras = []
        if self.environment.air_density_kg_m3 > 0:
            extras.append("environment.air_density_kg_m3 > 0 (aerodynamics)")
        for key in ("ground", "launch_rail", "stowage"):
            if getattr(self, key) is not None:
                extras.append(key)
        if self.rocket is not None and (self.rocket.aerodynamics is not None or self.rocket.tow.kind != "rigid"):
            extras.append("rocket.aerodynamics or a bridle tow")
        for i, s in enumerate(self.sections or []):
            if s.tension_law.kind == "memory" or s.damping_ratio > 0 or s.bending_stiffness_N_m2 > 0 \
                    or s.bending_damping_N_m2_s > 0:
                extras.append(f"sections.{i}: memory law, damping or bending")
        for i, s in enumerate(self.chain.segments if self.chain else []):
            if s.tension_law.kind == "memory":
                extras.append(f"chain.segments.{i}: memory law")
        if extras:
            raise ValueError(f"model = 'paper' has none of: {'; '.join(extras)}. Set model = 'full' to use them")
        return self

    def section(self, name: str) -> Section:
        for s in self.sections or []:
            if s.name == name:
                return s
        raise KeyError(name)
