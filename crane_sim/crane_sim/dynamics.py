"""Numeric side of the 7-DOF crane dynamics (the symbolic model is in ``dynamics_model``).

:class:`CraneDynamics` packs the vehicle geometry, the ``dynamics:`` parameters
and the load into the model's parameter vector, turns a
:class:`~crane_sim.motion.WheelsetMotion` plus gamma into the model's input
vectors, and offers ``accel`` (q'' from M q'' = F), the static equilibrium,
the force-element outputs, the energies and one Dormand-Prince step evaluated
inside CasADi (one call per step).
"""
from __future__ import annotations

import hashlib
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from crane_sim import dynamics_model as model
from crane_sim.dynamics_params import GRAVITY, DynamicsParameters, LoadCase, combined_chassis
from crane_sim.motion import WheelsetMotion

N_Q = model.N_Q
N_U = model.N_U
N_CHANNELS = 40
"""wheelset input channels: 8 wheelsets x (x, y, z, yaw, roll)."""

Q_NAMES = ("front_bogie_vertical", "front_bogie_pitch", "front_bogie_roll",
           "rear_bogie_vertical", "rear_bogie_pitch", "rear_bogie_roll", "arc_plate_roll")
"""the 7 generalized coordinates (85), REP-103 senses (m, rad)."""

WHEEL_LIFT_SMOOTHING = 50.0
"""N, width of the smooth bound on a primary spring's tension (see wheel_lift)."""


def gamma_from_retraction(d: float | np.ndarray, h_g: float):
    """(75): chassis rotation relative to the arc plates, rad, + left side up."""
    return np.arcsin(np.asarray(d) / h_g)


def motion_channels(motion: WheelsetMotion) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(40,) position-level channels and their first and second derivatives."""
    def pack(pos, yaw, roll):
        return np.concatenate([np.asarray(pos, float), np.asarray(yaw, float)[:, None],
                               np.asarray(roll, float)[:, None]], axis=1).reshape(-1)
    return (pack(motion.position, motion.yaw, motion.roll),
            pack(motion.velocity, motion.yaw_rate, motion.roll_rate),
            pack(motion.acceleration, motion.yaw_acceleration, motion.roll_acceleration))


def gamma_motion(d: float, d_rate: float, h_g: float) -> tuple[float, float, float]:
    """gamma, gamma', gamma'' for a retraction moving at constant rate ((104)-(107)).

    (108) states gamma'' = 0; the exact value d'^2 sin(gamma) / (h_g^2 cos^3 gamma)
    is used instead (it follows from (107) with d'' = 0 (106)).
    """
    gamma = math.asin(d / h_g)
    c = math.cos(gamma)
    return gamma, d_rate / (h_g * c), d_rate ** 2 * math.sin(gamma) / (h_g ** 2 * c ** 3)


def quintic_hermite(y0, v0, a0, y1, v1, a1, span: float) -> np.ndarray:
    """Coefficients (n, 6) of p(tau) = sum c_k tau^k matching value, rate and
    acceleration at tau = 0 and tau = span (exact for quintic signals)."""
    y0, v0, a0, y1, v1, a1 = (np.asarray(v, float) for v in (y0, v0, a0, y1, v1, a1))
    T = span
    dy = y1 - y0
    c3 = (20 * dy - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T ** 2) / (2 * T ** 3)
    c4 = (-30 * dy + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T ** 2) / (2 * T ** 4)
    c5 = (12 * dy - 6 * (v1 + v0) * T + (a1 - a0) * T ** 2) / (2 * T ** 5)
    return np.stack([y0, v0, 0.5 * a0, c3, c4, c5], axis=1)


@dataclass(frozen=True)
class ForceOutputs:
    """Force-element and sensor outputs at one instant (SI, REP-103)."""

    primary_force: np.ndarray
    """(8, 2) N, primary spring force per wheelset [left, right], compression +."""
    secondary_force: np.ndarray
    """(2, 4) N, secondary springs per plate [front-left, front-right, rear-left, rear-right]."""
    hinge_angle: np.ndarray
    """(2,) rad, swing angle of the front and rear spherical hinge."""
    chassis_roll: float
    chassis_pitch: float
    arc_plate_roll: float
    linkage_angle: float
    chassis_cg: np.ndarray
    """(3,) m, world position of the chassis-with-load centre of gravity."""


class CraneDynamics:
    """The crane model for one vehicle and load case."""

    def __init__(self, geometry, params: DynamicsParameters, load: LoadCase | None = None):
        self.geometry = geometry
        self.params = params
        self.load = load or LoadCase()
        self.h_g = params.h_g
        self.functions = model.build()
        self.p = self._parameter_vector()
        self._dopri = None

    # -- parameters ---------------------------------------------------------------
    def _parameter_vector(self) -> np.ndarray:
        g, prm = self.geometry, self.params
        offsets = np.asarray(g.wheelset_offsets, float)
        if offsets.shape != (8,):
            raise ValueError("geometry.wheelset_offsets must have shape (8,)")
        m_h, cg_h, inertia_h = combined_chassis(prm.chassis, self.load)
        x_s, y_s = prm.secondary_longitudinal_half_spacing, prm.secondary_lateral_half_spacing
        values = {
            "g": GRAVITY,
            "m_b": prm.bogie_frame.mass, "h_b": prm.hinge_height,
            "L_h": float(g.hinge_offset), "b_box": float(g.axle_box_half_spacing),
            "m_e": prm.arc_plate.mass, "m_h": m_h,
            "Ixx_h": inertia_h[0, 0], "Iyy_h": inertia_h[1, 1], "Izz_h": inertia_h[2, 2],
            "Ixy_h": inertia_h[0, 1], "Ixz_h": inertia_h[0, 2], "Iyz_h": inertia_h[1, 2],
            "z_deck": prm.chassis_origin_height, "z_arc": prm.arc_centre_height,
            "k_p": prm.primary_stiffness, "c_p": prm.primary_damping,
            "lift_weight": prm.wheel_weight if prm.wheel_lift else 0.0,
            "lift_width": WHEEL_LIFT_SMOOTHING,
            "k_s": prm.secondary_stiffness, "c_s": prm.secondary_damping, "x_s": x_s, "y_s": y_s,
            "k_h": prm.hinge_stiffness, "c_h": prm.hinge_damping,
            "sigma_lim": 2 * math.sin(0.5 * prm.hinge_swing_limit),
        }
        for i in range(8):
            values[f"off{i}"] = offsets[i]
        for tag, body in (("b", prm.bogie_frame), ("e", prm.arc_plate)):
            for axis, value in zip("xyz", body.inertia):
                values[f"I{axis}{axis}_{tag}"] = value
            for axis, value in zip("xyz", body.cg):
                values[f"cg{axis}_{tag}"] = value
        for axis, value in zip("xyz", cg_h):
            values[f"cg{axis}_h"] = value
        return np.array([values[name] for name in model.PARAMETER_NAMES], float)

    @property
    def total_mass(self) -> float:
        """kg, everything the rails carry: wheelsets, frames, plates, chassis and load."""
        prm = self.params
        return (8 * prm.wheelset_mass + 2 * prm.bogie_frame.mass + 2 * prm.arc_plate.mass
                + prm.chassis.mass + self.load.mass)

    # -- inputs -------------------------------------------------------------------
    def inputs(self, motion: WheelsetMotion, gamma=0.0, gamma_rate=0.0, gamma_acc=0.0):
        """Model input vectors (u, u', u'') from the wheelset motion and gamma."""
        pos, vel, acc = motion_channels(motion)
        return (np.append(pos, gamma), np.append(vel, gamma_rate), np.append(acc, gamma_acc))

    # -- evaluations --------------------------------------------------------------
    def accel(self, q, qd, u, ud, udd) -> np.ndarray:
        """q'' (7,) from M q'' = F (97)."""
        return self.functions["accel"](q, qd, u, ud, udd, self.p).full().reshape(-1)

    def mass_force(self, q, qd, u, ud, udd):
        M, F = self.functions["mass_force"](q, qd, u, ud, udd, self.p)
        return M.full(), F.full().reshape(-1)

    def energy(self, q, qd, u, ud) -> tuple[float, float]:
        """(T, V), J: kinetic energy and potential (gravity + springs + hinge)."""
        T, V = self.functions["energy"](q, qd, u, ud, np.zeros(N_U), self.p)
        return float(T), float(V)

    def outputs(self, q, qd, u, ud) -> ForceOutputs:
        out = self.functions["outputs"](q, qd, u, ud, np.zeros(N_U), self.p)
        (primary, secondary, hinge, _moment, roll, pitch, plate_roll, linkage,
         _compression, cg, _rise) = out
        return ForceOutputs(
            primary_force=primary.full().reshape(8, 2),
            secondary_force=secondary.full().reshape(2, 4),
            hinge_angle=hinge.full().reshape(-1),
            chassis_roll=float(roll), chassis_pitch=float(pitch),
            arc_plate_roll=float(plate_roll), linkage_angle=float(linkage),
            chassis_cg=cg.full().reshape(-1))

    def static_equilibrium(self, u, q0=None, tol: float = 1e-9, max_iter: int = 50) -> np.ndarray:
        """q with F(q, 0, u, 0, 0) = 0 by Newton's method (damped on divergence)."""
        q = np.zeros(N_Q) if q0 is None else np.array(q0, float)
        fn = self.functions["static"]
        for _ in range(max_iter):
            F, J = fn(q, u, self.p)
            F, J = F.full().reshape(-1), J.full()
            dq = np.linalg.solve(J, -F)
            # limit the step: angles are small, vertical displacement is decimetres at most
            scale = max(1.0, np.max(np.abs(dq)) / 0.05)
            q = q + dq / scale
            if np.max(np.abs(dq)) < tol:
                break
        return q

    # -- one Dormand-Prince step inside CasADi ------------------------------------------
    def dopri_function(self) -> ca.Function:
        """``step(x, tau, h, coeffs, d0, d_rate, p) -> (x_new, err)``.

        One Dormand-Prince 5(4) step of x = [q, q'] from period time ``tau`` with step
        ``h``; the wheelset channels follow the quintic ``coeffs`` (40, 6) in period
        time and d moves linearly ``d0 + d_rate tau``. ``err`` is x5 - x4.
        """
        if self._dopri is None:
            self._dopri = _dopri_cache.get(self.h_g)
            if self._dopri is None:
                dopri = _build_dopri(self.functions["accel"], self.h_g)
                self._dopri = _dopri_cache[self.h_g] = _compiled(dopri) or dopri
        return self._dopri


_dopri_cache: dict[float, ca.Function] = {}

CODEGEN_ENV = "CRANE_SIM_CODEGEN"
"""set to 0 to evaluate the step with CasADi's virtual machine instead of compiled C."""


def _compiled(function: ca.Function) -> ca.Function | None:
    """The function as compiled C (gcc, -O2), cached on disk by the code's hash.

    About 5x faster than CasADi's virtual machine. Returns None (caller falls back
    to the virtual machine) when disabled, or when no C compiler works.
    """
    if os.environ.get(CODEGEN_ENV, "1") == "0" or shutil.which("gcc") is None:
        return None
    try:
        with tempfile.TemporaryDirectory() as tmp:
            gen = ca.CodeGenerator("crane_dopri.c")
            gen.add(function)
            gen.generate(tmp + os.sep)
            code = Path(tmp, "crane_dopri.c").read_bytes()
            digest = hashlib.sha256(code + ca.__version__.encode()).hexdigest()[:16]
            cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "crane_sim"
            cache.mkdir(parents=True, exist_ok=True)
            library = cache / f"{function.name()}_{digest}.so"
            if not library.exists():
                partial = Path(tmp, library.name)
                subprocess.run(["gcc", "-shared", "-fPIC", "-O2", str(Path(tmp, "crane_dopri.c")),
                                "-o", str(partial), "-lm"], check=True, capture_output=True,
                               timeout=300)
                shutil.move(str(partial), library)   # atomic enough: same name, same content
        return ca.external(function.name(), str(library))
    except (OSError, subprocess.SubprocessError, RuntimeError):
        return None


_DP_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_DP_A = ((),
         (1 / 5,),
         (3 / 40, 9 / 40),
         (44 / 45, -56 / 15, 32 / 9),
         (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
         (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
         (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84))
_DP_B5 = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0)
_DP_B4 = (5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40)


def _build_dopri(accel: ca.Function, h_g: float) -> ca.Function:
    x = ca.MX.sym("x", 2 * N_Q)
    tau0 = ca.MX.sym("tau")
    h = ca.MX.sym("h")
    coeffs = ca.MX.sym("coeffs", N_CHANNELS, 6)
    d0 = ca.MX.sym("d0")
    d_rate = ca.MX.sym("d_rate")
    p = ca.MX.sym("p", model.N_P)

    def inputs_at(tau):
        powers = ca.vertcat(1, tau, tau ** 2, tau ** 3, tau ** 4, tau ** 5)
        d_powers = ca.vertcat(0, 1, 2 * tau, 3 * tau ** 2, 4 * tau ** 3, 5 * tau ** 4)
        dd_powers = ca.vertcat(0, 0, 2, 6 * tau, 12 * tau ** 2, 20 * tau ** 3)
        gamma = ca.asin((d0 + d_rate * tau) / h_g)
        c = ca.cos(gamma)
        gamma_rate = d_rate / (h_g * c)
        gamma_acc = d_rate ** 2 * ca.sin(gamma) / (h_g ** 2 * c ** 3)
        return (ca.vertcat(coeffs @ powers, gamma), ca.vertcat(coeffs @ d_powers, gamma_rate),
                ca.vertcat(coeffs @ dd_powers, gamma_acc))

    def rhs(tau, state):
        u, ud, udd = inputs_at(tau)
        qdd = accel(state[:N_Q], state[N_Q:], u, ud, udd, p)
        return ca.vertcat(state[N_Q:], qdd)

    stages = []
    for i in range(7):
        xi = x
        for a, k in zip(_DP_A[i], stages):
            if a != 0.0:
                xi = xi + h * a * k
        stages.append(rhs(tau0 + _DP_C[i] * h, xi))
    x5 = x + h * sum(b * k for b, k in zip(_DP_B5, stages) if b != 0.0)
    x4 = x + h * sum(b * k for b, k in zip(_DP_B4, stages) if b != 0.0)
    return ca.Function("dopri_step", [x, tau0, h, coeffs, d0, d_rate, p], [x5, x5 - x4],
                       ["x", "tau", "h", "coeffs", "d0", "d_rate", "p"], ["x_new", "err"])
