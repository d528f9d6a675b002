"""Scenario and vehicle files: loading and validation (ROS-free).

All validation goes through :class:`crane_sim.config.Section`; a broken rule
raises :class:`crane_sim.config.ConfigError` naming the file, the dotted key and
the rule, before anything runs. Unknown keys are rejected.

The ``dynamics`` section of the vehicle file and the ``load`` and ``solver``
sections of the scenario belong to the dynamics part: they are handed to
``crane_sim.dynamics_params`` when that module exists, else kept as raw dicts.
"""
from __future__ import annotations

import importlib
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from crane_sim.config import ConfigError, Section, load_yaml_mapping
from crane_sim.track import Segment, Track

#: m, smallest accepted curve radius (far below any railway curve; the conical-tread
#: kinematics needs R >> contact distance)
MIN_RADIUS = 20.0
#: m, largest accepted superelevation (EN 13803 limits cant to 0.18-0.20 m)
MAX_SUPERELEVATION = 0.2
#: m, largest accepted initial lateral offset (the conical tread is about +-50 mm wide
#: around the nominal contact point; beyond that the model has no meaning)
MAX_INITIAL_OFFSET = 0.05
#: rad, largest accepted initial yaw relative to the track
MAX_INITIAL_YAW = 0.05


@dataclass(frozen=True)
class VehicleGeometry:
    """Wheelset and bogie geometry (``geometry`` section of the vehicle file), SI."""

    wheel_radius: float
    """m, nominal rolling radius r0 at the centered position (r_in of (18))."""
    taper: float
    """-, cone taper delta of the treads (18)-(19)."""
    contact_distance: float
    """m, lateral distance 2b between the nominal contact points."""
    axle_box_half_spacing: float
    """m, lateral half-distance between the primary springs of a wheelset."""
    axle_spacings: tuple[float, float, float]
    """m, distances between consecutive axles of a 4-axle bogie, front to rear."""
    bogie_distance: float
    """m, longitudinal distance between the front and rear bogies' driving axles."""
    hinge_offset: float
    """m, longitudinal distance from a bogie's driving axle back to its spherical hinge."""

    @property
    def wheelset_offsets(self) -> np.ndarray:
        """(8,) m, distance of each wheelset behind wheelset 0 along the track."""
        bogie = np.concatenate([[0.0], np.cumsum(self.axle_spacings)])
        return np.concatenate([bogie, self.bogie_distance + bogie])

    @property
    def bogie_wheelbase(self) -> float:
        """m, distance from the first to the last axle of one bogie."""
        return float(sum(self.axle_spacings))


@dataclass(frozen=True)
class Vehicle:
    name: str
    geometry: VehicleGeometry
    dynamics: Any
    """result of ``dynamics_params.load_dynamics_parameters`` (raw dict or None
    while that module does not exist)."""
    source: Path


@dataclass(frozen=True)
class InitialConditions:
    """Initial state of the two driving wheelsets (front bogie, rear bogie)."""

    lateral_offset: tuple[float, float]
    """m, centre offset from the centerline, + left."""
    yaw: tuple[float, float]
    """rad, yaw relative to the track tangent, + left (counter-clockwise)."""


@dataclass(frozen=True)
class Leveling:
    enabled: bool
    law: str
    """``paper``, ``pid`` or ``none``."""


@dataclass(frozen=True)
class Scenario:
    track: Track
    vehicle: Vehicle
    speed: float
    """m/s, constant forward speed."""
    ts: float
    """s, sampling period of the leveling sensors."""
    duration: float
    """s, simulated time (default: wheelset 0 runs from s = 0 to the track end)."""
    initial_conditions: InitialConditions
    leveling: Leveling
    load: Any
    """``dynamics_params.load_load_case`` result, raw dict or None."""
    solver: Any
    """``dynamics_params.load_solver_options`` result, raw dict or None."""
    source: Path
    faults: tuple = ()
    """``crane_sim.faults.SensorFault`` items of the ``faults:`` section (sensor faults the
    plant injects; empty: none)."""


def _dynamics_params():
    """The dynamics part's parameter module, or None while it does not exist."""
    try:
        return importlib.import_module("crane_sim.dynamics_params")
    except ModuleNotFoundError as exc:
        if exc.name != "crane_sim.dynamics_params":
            raise
        return None


def _delegate(sec: Section, name: str, loader: str):
    """Hand an optional section to ``dynamics_params.<loader>`` (or keep it raw)."""
    if not sec.has(name):
        sec.raw(name, None)
        return None
    module = _dynamics_params()
    if module is None or not hasattr(module, loader):
        value = sec.raw(name)
        if not isinstance(value, dict):
            raise sec.error(name, f"must be a mapping (got {type(value).__name__})")
        return value
    return getattr(module, loader)(sec.section(name))


# --------------------------------------------------------------------- track
def parse_track(sec: Section, knot_spacing: float = 0.5) -> Track:
    """``track`` section -> :class:`Track` (all rules checked, with key paths)."""
    gauge = sec.number("gauge", gt=0.5, lt=2.0)
    segments: list[Segment] = []
    items = sec.sections("segments")
    for item in items:
        kind = item.string("type", choices=("straight", "transition", "circular"))
        length = item.number("length", gt=0.0)
        if kind == "circular":
            radius = item.number("radius", gt=0.0)
            if radius < MIN_RADIUS:
                raise item.error("radius", f"must be >= {MIN_RADIUS:g} m (got {radius:g})")
            direction = item.string("direction", choices=("left", "right"))
            superelevation = item.number("superelevation", 0.0, ge=0.0)
            if superelevation >= gauge:
                raise item.error("superelevation", f"must be below the gauge {gauge:g} m "
                                 f"(got {superelevation:g})")
            if superelevation > MAX_SUPERELEVATION:
                raise item.error("superelevation", f"must be <= {MAX_SUPERELEVATION:g} m "
                                 f"(got {superelevation:g})")
            segments.append(Segment(kind, length, radius, direction, superelevation))
        else:
            for key in ("radius", "direction", "superelevation"):
                if item.has(key):
                    why = ("a transition takes it from its neighbours" if kind == "transition"
                           else "a straight has none")
                    raise item.error(key, f"not allowed on a {kind} segment ({why})")
            segments.append(Segment(kind, length))
        item.done()
    for i in range(1, len(segments)):
        if segments[i].type == "transition" and segments[i - 1].type == "transition":
            raise items[i].error("type", "a transition cannot follow a transition "
                                 "(its start curvature would be undefined)")
    sec.done()
    return Track(segments, gauge, knot_spacing=knot_spacing)


# ------------------------------------------------------------------- vehicle
def parse_geometry(sec: Section) -> VehicleGeometry:
    raw = sec.raw("axle_spacings")
    if not isinstance(raw, list) or len(raw) != 3:
        raise sec.error("axle_spacings", "must be a list of 3 axle distances (4-axle bogie)")
    spacing_sec = Section({str(i): v for i, v in enumerate(raw)}, sec.file, sec.key("axle_spacings"))
    spacings = []
    for i in range(3):
        value = spacing_sec.raw(str(i))
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or not 0.5 <= value <= 5.0:
            raise ConfigError(sec.file, f"{sec.key('axle_spacings')}[{i}]",
                              f"must be a number in [0.5, 5] m (got {value!r})")
        spacings.append(float(value))
    geometry = VehicleGeometry(
        wheel_radius=sec.number("wheel_radius", gt=0.2, lt=0.8),
        taper=sec.number("taper", gt=0.0, le=0.2),
        contact_distance=sec.number("contact_distance", gt=0.5, lt=2.5),
        axle_box_half_spacing=sec.number("axle_box_half_spacing", gt=0.2, lt=1.5),
        axle_spacings=tuple(spacings),
        bogie_distance=sec.number("bogie_distance", gt=0.0, lt=50.0),
        hinge_offset=sec.number("hinge_offset", ge=0.0),
    )
    if geometry.bogie_distance <= geometry.bogie_wheelbase:
        raise sec.error("bogie_distance", "must exceed the bogie wheelbase "
                        f"{geometry.bogie_wheelbase:g} m (sum of axle_spacings), else the "
                        f"bogies overlap (got {geometry.bogie_distance:g})")
    if geometry.hinge_offset > geometry.bogie_wheelbase:
        raise sec.error("hinge_offset", "must lie within the bogie (<= sum of axle_spacings "
                        f"{geometry.bogie_wheelbase:g} m, got {geometry.hinge_offset:g})")
    sec.done()
    return geometry


def load_vehicle(path: str | Path) -> Vehicle:
    path = Path(path)
    sec = Section(load_yaml_mapping(path), path)
    name = sec.string("name")
    geometry = parse_geometry(sec.section("geometry"))
    dynamics = _delegate(sec, "dynamics", "load_dynamics_parameters")
    sec.done()
    return Vehicle(name, geometry, dynamics, path)


# ------------------------------------------------------------------ scenario
def _initial_conditions(sec: Section | None) -> InitialConditions:
    offsets, yaws = [], []
    for bogie in ("front_bogie", "rear_bogie"):
        if sec is None or not sec.has(bogie):
            if sec is not None:
                sec.raw(bogie, None)
            offsets.append(0.0)
            yaws.append(0.0)
            continue
        b = sec.section(bogie)
        offsets.append(b.number("lateral_offset", 0.0, ge=-MAX_INITIAL_OFFSET,
                                le=MAX_INITIAL_OFFSET))
        yaws.append(b.number("yaw", 0.0, ge=-MAX_INITIAL_YAW, le=MAX_INITIAL_YAW))
        b.done()
    if sec is not None:
        sec.done()
    return InitialConditions(tuple(offsets), tuple(yaws))


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (and the vehicle file it names)."""
    path = Path(path)
    sec = Section(load_yaml_mapping(path), path)
    track = parse_track(sec.section("track"))

    vehicle_name = sec.string("vehicle")
    # normalized, so that error messages name the file plainly (no "scenarios/../")
    vehicle_path = Path(os.path.normpath(path.parent / vehicle_name))
    if not vehicle_path.is_file():
        raise sec.error("vehicle", f"vehicle file not found: {vehicle_path}")
    vehicle = load_vehicle(vehicle_path)
    gauge = track.gauge
    cd = vehicle.geometry.contact_distance
    if not gauge < cd < gauge + 0.2:
        raise ConfigError(vehicle_path, "geometry.contact_distance",
                          f"must lie between the gauge {gauge:g} m of {path} and gauge + 0.2 m "
                          f"(the running lines sit on the rail heads; got {cd:g})")

    if sec.has("speed") and sec.has("speed_kmh"):
        raise sec.error("speed_kmh", "give either speed (m/s) or speed_kmh, not both")
    if sec.has("speed_kmh"):
        speed = sec.number("speed_kmh", gt=0.0, le=160.0) / 3.6
    else:
        speed = sec.number("speed", gt=0.0, le=44.5)
    ts = sec.number("ts", gt=0.0, le=1.0)
    default_duration = track.length / speed
    duration = sec.number("duration", default_duration, gt=0.0)
    if duration > 3600.0:
        raise sec.error("duration", f"must be <= 3600 s (got {duration:g})")
    if duration < ts:
        raise sec.error("duration", f"must be at least one sampling period ts = {ts:g} s "
                        f"(got {duration:g})")
    init = _initial_conditions(sec.section("initial_conditions") if sec.has("initial_conditions")
                               else None)
    if not sec.has("initial_conditions"):
        sec.raw("initial_conditions", None)

    lev = sec.section("leveling")
    enabled = lev.boolean("enabled")
    law = lev.string("law", "paper" if enabled else "none", choices=("paper", "pid", "none"))
    if enabled and law == "none":
        raise lev.error("law", "must be paper or pid when leveling is enabled")
    lev.done()

    load = _delegate(sec, "load", "load_load_case")
    solver = _delegate(sec, "solver", "load_solver_options")
    from crane_sim.faults import parse_faults
    faults = parse_faults(sec.raw("faults", None), path, sec.key("faults"), ts)
    sec.done()
    return Scenario(track, vehicle, speed, ts, duration, init, Leveling(enabled, law),
                    load, solver, path, faults)
