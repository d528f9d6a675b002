"""Parameters of the 7-DOF crane dynamics, and their loaders.

Three loaders are called (lazily) by the scenario loader:

* :func:`load_dynamics_parameters` -- the vehicle file's ``dynamics:`` section;
* :func:`load_load_case` -- the scenario's ``load:`` section;
* :func:`load_solver_options` -- the scenario's ``solver:`` section.

All quantities SI. Body-fixed vectors are in REP-103 body axes (x forward,
y left, z up). Reference points:

* bogie frame and arc plate: the centre of their spherical hinge;
* chassis (with car body) and load: the *chassis origin*, the centre of the
  chassis deck, ``chassis_origin_height`` above the midpoint of the two hinge
  centres (measured along the arc plates' z axis).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from crane_sim.config import ConfigError, Section

GRAVITY = 9.81
"""m/s^2, gravitational acceleration used throughout the model."""


@dataclass(frozen=True)
class RigidBody:
    """Mass properties of one rigid body."""

    mass: float
    """kg."""
    inertia: tuple[float, float, float]
    """kg m^2, principal moments (roll, pitch, yaw) about the centre of gravity, body axes."""
    cg: tuple[float, float, float]
    """m, centre of gravity relative to the body's reference point, body axes."""


@dataclass(frozen=True)
class DynamicsParameters:
    """The vehicle's ``dynamics:`` section, validated."""

    wheelset_mass: float
    """kg; half of its weight is the wheel weight that bounds a primary spring's tension."""
    bogie_frame: RigidBody
    """reference point: the spherical hinge centre."""
    hinge_height: float
    """m, h_b of (56): hinge centre above the driving wheelset's axle centre."""
    arc_plate: RigidBody
    """reference point: the spherical hinge centre."""
    chassis: RigidBody
    """chassis with car body (without load); reference point: the chassis origin."""
    chassis_origin_height: float
    """m, chassis deck centre above the hinge-centre line (arc plate z)."""
    arc_centre_height: float
    """m, the leveling arc's centre (axis of gamma) above the hinge-centre line."""
    primary_stiffness: float
    """N/m, vertical stiffness of the primary spring at one axle box."""
    primary_damping: float
    """N s/m, viscous damping parallel to each primary spring (0: paper's model)."""
    wheel_lift: bool
    """if true, a primary spring's tension is bounded by the wheel weight (wheel lift)."""
    secondary_coil_stiffness: float
    """N/m, one secondary coil spring."""
    secondary_pad_stiffness: float
    """N/m, its rubber pad (in series with the coil)."""
    secondary_damping: float
    """N s/m, viscous damping parallel to each secondary spring."""
    secondary_longitudinal_half_spacing: float
    """m, secondary springs at x = +-this from the hinge centre."""
    secondary_lateral_half_spacing: float
    """m, secondary springs at y = +-this from the hinge centre."""
    hinge_stiffness: float
    """N m/rad, k0: small-angle stiffness of the hinge's stiffening rotational spring."""
    hinge_damping: float
    """N m s/rad, viscous damping on the hinge swing."""
    hinge_swing_limit: float
    """rad, the hinge's maximum swing angle (paper: 1.5 deg)."""
    arc_radius: float
    """m, R of (73)."""
    cylinder_length: float
    """m, L_g of (73)."""
    cylinder_offset: float
    """m, h0 of (74)."""
    stroke_limit: float
    """m, |d| <= stroke_limit."""
    rate_limit: float
    """m/s, |d'| <= rate_limit."""

    @property
    def secondary_stiffness(self) -> float:
        """N/m, coil and pad in series."""
        kc, kp = self.secondary_coil_stiffness, self.secondary_pad_stiffness
        return kc * kp / (kc + kp)

    @property
    def theta0(self) -> float:
        """rad, (73): initial angle of the leveling arc."""
        return math.asin(0.5 * self.cylinder_length / self.arc_radius)

    @property
    def h_g(self) -> float:
        """m, (74): lever of the cylinder about the arc centre; gamma = asin(d / h_g)."""
        return self.arc_radius * math.cos(self.theta0) + self.cylinder_offset

    @property
    def wheel_weight(self) -> float:
        """N, weight of one wheel (half a wheelset)."""
        return 0.5 * self.wheelset_mass * GRAVITY


@dataclass(frozen=True)
class LoadCase:
    """The scenario's ``load:``: a rigid load fixed to the chassis."""

    mass: float = 0.0
    """kg."""
    cg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """m, relative to the chassis origin, chassis axes (x forward, y left, z up)."""
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """kg m^2, principal moments about the load's own centre of gravity."""


@dataclass(frozen=True)
class SolverOptions:
    """The scenario's ``solver:``."""

    method: str = "RK45"
    """'RK45' (built-in Dormand-Prince, one CasADi call per step) or 'scipy-RK45',
    'scipy-DOP853', 'scipy-LSODA', 'scipy-Radau', 'scipy-BDF' (scipy.integrate.solve_ivp)."""
    rtol: float = 1e-3
    atol: float = 1e-4
    max_step: float | None = None
    """s, optional upper bound of the step."""


SOLVER_METHODS = ("RK45", "scipy-RK45", "scipy-DOP853", "scipy-LSODA", "scipy-Radau", "scipy-BDF")


def _vector3(sec: Section, name: str, default=..., *, nonneg: bool = False) -> tuple[float, float, float]:
    value = sec.raw(name, default)
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise sec.error(name, f"must be a list of 3 numbers (got {value!r})")
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise sec.error(f"{name}[{i}]", f"must be a finite number (got {v!r})")
        if nonneg and v < 0:
            raise sec.error(f"{name}[{i}]", f"must be >= 0 (got {v:g})")
        out.append(float(v))
    return tuple(out)


def _rigid_body(sec: Section, name: str) -> RigidBody:
    body = sec.section(name)
    result = RigidBody(mass=body.number("mass", gt=0),
                       inertia=_vector3(body, "inertia", nonneg=True),
                       cg=_vector3(body, "cg"))
    if not all(v > 0 for v in result.inertia):
        raise body.error("inertia", "every principal moment must be > 0")
    body.done()
    return result


def load_dynamics_parameters(section: Section) -> DynamicsParameters:
    """Validate the vehicle file's ``dynamics:`` section (unknown keys rejected)."""
    sec = section
    primary = sec.section("primary_spring")
    secondary = sec.section("secondary_spring")
    hinge = sec.section("hinge")
    leveling = sec.section("leveling")
    params = DynamicsParameters(
        wheelset_mass=sec.number("wheelset_mass", gt=0),
        bogie_frame=_rigid_body(sec, "bogie_frame"),
        hinge_height=sec.number("hinge_height", gt=0),
        arc_plate=_rigid_body(sec, "arc_plate"),
        chassis=_rigid_body(sec, "chassis"),
        chassis_origin_height=sec.number("chassis_origin_height"),
        arc_centre_height=sec.number("arc_centre_height"),
        primary_stiffness=primary.number("stiffness", gt=0),
        primary_damping=primary.number("damping", 0.0, ge=0),
        wheel_lift=primary.boolean("wheel_lift", True),
        secondary_coil_stiffness=secondary.number("coil_stiffness", gt=0),
        secondary_pad_stiffness=secondary.number("pad_stiffness", gt=0),
        secondary_damping=secondary.number("damping", 0.0, ge=0),
        secondary_longitudinal_half_spacing=secondary.number("longitudinal_half_spacing", gt=0),
        secondary_lateral_half_spacing=secondary.number("lateral_half_spacing", gt=0),
        hinge_stiffness=hinge.number("stiffness", gt=0),
        hinge_damping=hinge.number("damping", 0.0, ge=0),
        hinge_swing_limit=math.radians(hinge.number("swing_limit_deg", 1.5, gt=0, le=10)),
        arc_radius=leveling.number("arc_radius", gt=0),
        cylinder_length=leveling.number("cylinder_length", gt=0),
        cylinder_offset=leveling.number("cylinder_offset"),
        stroke_limit=leveling.number("stroke_limit", gt=0),
        rate_limit=leveling.number("rate_limit", gt=0),
    )
    for sub in (primary, secondary, hinge):
        sub.done()
    if params.cylinder_length >= 2 * params.arc_radius:
        raise leveling.error("cylinder_length", "must be < 2 * arc_radius for (73)")
    leveling.done()
    if params.h_g <= params.stroke_limit:
        raise leveling.error("stroke_limit", f"must be < h_g = {params.h_g:.3f} m so that (75) is defined")
    sec.done()
    return params


def load_load_case(section: Section) -> LoadCase:
    """Validate the scenario's ``load:`` section (mass kg, cg m on the chassis)."""
    sec = section
    case = LoadCase(mass=sec.number("mass", 0.0, ge=0),
                    cg=_vector3(sec, "cg", (0.0, 0.0, 0.0)),
                    inertia=_vector3(sec, "inertia", (0.0, 0.0, 0.0), nonneg=True))
    sec.done()
    return case


def load_solver_options(section: Section) -> SolverOptions:
    """Validate the scenario's ``solver:`` section."""
    sec = section
    max_step = sec.raw("max_step", None)
    if max_step is not None:
        max_step = sec.number("max_step", gt=0)
    options = SolverOptions(method=sec.string("method", "RK45", choices=SOLVER_METHODS),
                            rtol=sec.number("rtol", 1e-3, gt=0, lt=1),
                            atol=sec.number("atol", 1e-4, gt=0),
                            max_step=max_step)
    sec.done()
    return options


def combined_chassis(chassis: RigidBody, load: LoadCase) -> RigidBody | tuple:
    """Chassis (with car body) and load as one rigid body about the chassis origin.

    Returns ``(mass, cg (3,), inertia (3, 3) about the combined cg, chassis axes)``.
    """
    m1, m2 = chassis.mass, load.mass
    c1, c2 = np.asarray(chassis.cg), np.asarray(load.cg)
    mass = m1 + m2
    cg = (m1 * c1 + m2 * c2) / mass
    inertia = np.diag(chassis.inertia) + np.diag(load.inertia)
    for m, c in ((m1, c1), (m2, c2)):
        r = c - cg
        inertia = inertia + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))  # parallel axes
    return mass, cg, inertia
