"""Numeric side of the 7-DOF crane dynamics (the symbolic model is in ``dynamics_model``).

:class:`CraneDynamics` packs the vehicle geometry, the ``dynamics:`` parameters
and the load into the model's parameter vector, turns a
:class:`~crane_sim.motion.WheelsetMotion` plus gamma into the model's input
vectors, and offers ``accel`` (q'' from M q'' = F), the static equilibrium,
the force-element outputs, the energies and one Dormand-Prince step evaluated
inside CasADi (one call per step).
"""
from __future__ import annotations

import ctypes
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
    out = np.empty((dy.shape[0], 6))
    out[:, 0] = y0
    out[:, 1] = v0
    out[:, 2] = 0.5 * a0
    out[:, 3] = (20 * dy - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T ** 2) / (2 * T ** 3)
    out[:, 4] = (-30 * dy + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T ** 2) / (2 * T ** 4)
    out[:, 5] = (12 * dy - 6 * (v1 + v0) * T + (a1 - a0) * T ** 2) / (2 * T ** 5)
    return out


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
        (primary, secondary, hinge, _moment, roll, pitch, plate_roll, linkage,
         _compression, cg, _rise) = self._outputs_raw(q, qd, u, ud)
        return ForceOutputs(
            primary_force=primary.reshape(8, 2), secondary_force=secondary.reshape(2, 4),
            hinge_angle=hinge.reshape(-1), chassis_roll=float(roll[0, 0]),
            chassis_pitch=float(pitch[0, 0]), arc_plate_roll=float(plate_roll[0, 0]),
            linkage_angle=float(linkage[0, 0]), chassis_cg=cg.reshape(-1))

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

    # -- Dormand-Prince over one sampling period ---------------------------------------
    def dopri_function(self) -> ca.Function:
        """``step(x, k_start, tau, h, coeffs, d0, d_rate, p) -> (x_new, err, k_end)``.

        One Dormand-Prince 5(4) step of x = [q, q'] from period time ``tau`` (s) with step
        ``h`` (s); ``k_start`` is x' at (tau, x) (first-same-as-last: the previous accepted
        step's ``k_end``), ``k_end`` is x' at (tau + h, x_new). The wheelset channels
        follow the quintic ``coeffs`` (40, 6) in period time and d moves linearly
        ``d0 + d_rate tau`` (m). ``err`` is x5 - x4.
        """
        return self.period_integrator().step

    def period_integrator(self) -> "PeriodIntegrator":
        """The adaptive Dormand-Prince integrator of one sampling period (compiled C when
        a C compiler works; built once per process and h_g)."""
        if self._dopri is None:
            self._dopri = _integrator_cache.get(self.h_g)
            if self._dopri is None:
                self._dopri = _integrator_cache[self.h_g] = PeriodIntegrator(self.functions,
                                                                             self.h_g)
        return self._dopri

    def _outputs_raw(self, q, qd, u, ud):
        """The 11 outputs of the ``outputs`` function as numpy arrays (compiled if available)."""
        compiled = self.period_integrator().outputs_c
        if compiled is not None:
            return compiled(q, qd, u, ud, _ZERO_U, self.p)
        return [o.full() for o in self.functions["outputs"](q, qd, u, ud, _ZERO_U, self.p)]


_ZERO_U = np.zeros(N_U)

_integrator_cache: dict[float, "PeriodIntegrator"] = {}

CODEGEN_ENV = "CRANE_SIM_CODEGEN"
"""set to 0 to evaluate the step with CasADi's virtual machine instead of compiled C."""

MAX_STEPS_PER_PERIOD = 100000
"""attempted steps after which an integration of one period counts as failed."""


@dataclass
class PeriodResult:
    """Outcome of integrating one sampling period."""

    x: np.ndarray | None
    """(14,) [q, q'] at the period end; None if the integration failed."""
    step_size: float
    """s, proposed first step of the next period (0: none learned yet)."""
    accepted: int
    """accepted steps."""
    rejected: int
    """rejected steps."""
    rhs_evaluations: int
    """evaluations of x' = f(t, x) (7 stages, the last one reused by the next step)."""


class PeriodIntegrator:
    """Adaptive Dormand-Prince 5(4) over one sampling period.

    Step control: RMS norm of err / (atol + rtol max(|x|, |x_new|)), accept at <= 1,
    factor 0.9 norm^(-1/5) within [0.2, 5], steps at most ``max_step``; the last accepted
    step's size (unless clipped to the period end) seeds the next period. First same as
    last: the 7th stage of an accepted step is the next step's first, so a step costs 6
    evaluations after the first one of the period.

    With a C compiler the whole period loop runs in C (``crane_dopri_period``, generated
    with the CasADi code of the step and called through ctypes): one call per period.
    Without one (or with CRANE_SIM_CODEGEN=0) the same loop runs in Python around
    CasADi's virtual machine.
    """

    def __init__(self, functions: dict, h_g: float):
        self.step = _build_dopri(functions["accel"], h_g)
        self.rhs = _build_rhs(functions["accel"], h_g)
        self.outputs_c = None
        self._period_c = None
        library = _compiled([self.step, self.rhs, functions["outputs"]], _PERIOD_DRIVER_C)
        if library is not None:
            path, handle = library
            self.step = ca.external(self.step.name(), path)
            self.rhs = ca.external(self.rhs.name(), path)
            self.outputs_c = _CFunction(handle, functions["outputs"])
            self._period_c = handle.crane_dopri_period
            self._period_c.restype = ctypes.c_int
            self._period_c.argtypes = [ctypes.c_void_p] * 7
            self._buffers = dict(x0=np.zeros(2 * N_Q), ends=np.zeros((6, N_CHANNELS)),
                                 settings=np.zeros(6), p=np.zeros(model.N_P),
                                 x_out=np.zeros(2 * N_Q), step_size=np.zeros(1),
                                 counts=np.zeros(3, np.int64))
            b = self._buffers
            self._pointers = [b[k].ctypes.data for k in ("x0", "ends", "settings", "p",
                                                         "x_out", "step_size", "counts")]

    @property
    def compiled(self) -> bool:
        """True when the period loop runs in compiled C."""
        return self._period_c is not None

    def __call__(self, x0, ends, d0: float, d_rate: float, p, ts: float, rtol: float,
                 atol: float, max_step: float, step_size: float | None,
                 force_python: bool = False) -> PeriodResult:
        """Integrate x0 over (0, ts) s. ``ends`` = (p0, v0, a0, p1, v1, a1): the 40 wheelset
        channels (``motion_channels``) and their rates at the period start and end, joined
        by quintic Hermite polynomials (``quintic_hermite``); d = d0 + d_rate tau (m, m/s);
        ``p`` the parameter vector."""
        if self._period_c is not None and not force_python:
            b = self._buffers
            b["x0"][:] = x0
            b["ends"][:] = ends
            b["settings"][:] = (d0, d_rate, ts, rtol, atol, max_step)
            b["p"][:] = p
            b["step_size"][0] = step_size or 0.0
            status = self._period_c(*self._pointers)
            accepted, rejected, nfev = (int(v) for v in b["counts"])
            return PeriodResult(b["x_out"].copy() if status == 0 else None,
                                float(b["step_size"][0]), accepted, rejected, nfev)
        coeffs = quintic_hermite(*ends, ts)
        return self._python_period(x0, coeffs, d0, d_rate, p, ts, rtol, atol, max_step,
                                   step_size or 0.0)

    def _python_period(self, x0, coeffs, d0, d_rate, p, ts, rtol, atol, max_step, step_size):
        """The loop of ``crane_dopri_period`` in Python (one CasADi call per step)."""
        x = np.asarray(x0, float)
        k = self.rhs(x, 0.0, coeffs, d0, d_rate, p).full().reshape(-1)
        accepted = rejected = 0
        nfev = 1
        h = min(step_size or 0.25 * ts, max_step)
        tau = 0.0
        for _ in range(MAX_STEPS_PER_PERIOD):
            if tau >= ts - 1e-12:
                return PeriodResult(x, step_size, accepted, rejected, nfev)
            h = min(h, ts - tau)
            out_x, out_err, out_k = self.step(x, k, tau, h, coeffs, d0, d_rate, p)
            nfev += 6
            x_new = out_x.full().reshape(-1)
            err = out_err.full().reshape(-1)
            scale = atol + rtol * np.maximum(np.abs(x), np.abs(x_new))
            norm = math.sqrt(float(np.sum((err / scale) ** 2)) / len(x))
            if not math.isfinite(norm):
                norm = 1e10
            if norm <= 1.0:
                tau += h
                x, k = x_new, out_k.full().reshape(-1)
                accepted += 1
                factor = 5.0 if norm == 0 else min(5.0, 0.9 * norm ** -0.2)
                if h < ts - tau or tau >= ts - 1e-12:   # do not learn from a clipped last step
                    step_size = min(h * factor, max_step)
                h = min(h * factor, max_step)
            else:
                rejected += 1
                h = h * max(0.2, 0.9 * norm ** -0.2)
                if h < 1e-10:
                    break
        return PeriodResult(None, step_size, accepted, rejected, nfev)


class _CFunction:
    """A CasADi-generated C function called through ctypes with preallocated buffers;
    much less call overhead than ``ca.external``. Returns dense (rows, cols) arrays."""

    def __init__(self, handle, function: ca.Function):
        name = function.name()
        self._fn = getattr(handle, name)
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        for i in range(function.n_in()):
            if not function.sparsity_in(i).is_dense():
                raise RuntimeError(f"{name}: input {i} is not dense")
        self._in_shapes = [function.size_in(i) for i in range(function.n_in())]
        self._in = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self._sparsity_out = [function.sparsity_out(i) for i in range(function.n_out())]
        self._out = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        self._out_shapes = [(sp.size2(), sp.size1()) if sp.is_dense() else None
                            for sp in self._sparsity_out]
        self._arg = (ctypes.c_void_p * max(1, function.sz_arg()))(
            *[a.ctypes.data for a in self._in])
        self._res = (ctypes.c_void_p * max(1, function.sz_res()))(
            *[r.ctypes.data for r in self._out])
        self._iw = np.zeros(max(1, function.sz_iw()), np.int64)
        self._w = np.zeros(max(1, function.sz_w()))
        self._work = (self._iw.ctypes.data, self._w.ctypes.data)

    def __call__(self, *inputs) -> list[np.ndarray]:
        for buf, (rows, cols), value in zip(self._in, self._in_shapes, inputs):
            value = np.asarray(value, float)
            buf[:] = value.reshape(-1) if cols == 1 else value.reshape(rows, cols).ravel("F")
        if self._fn(self._arg, self._res, *self._work, 0):
            raise RuntimeError("compiled function failed")
        return [nz.reshape(shape).T.copy() if shape is not None else ca.DM(sp, nz).full()
                for sp, shape, nz in zip(self._sparsity_out, self._out_shapes, self._out)]


def _compiled(functions: list[ca.Function], extra_c: str = ""):
    """The functions (plus ``extra_c``) as one compiled C library (gcc, -O2), cached on disk
    by the code's hash; returns (path, ctypes handle).

    About 5x faster than CasADi's virtual machine. Returns None (caller falls back
    to the virtual machine) when disabled, or when no C compiler works.
    """
    if os.environ.get(CODEGEN_ENV, "1") == "0" or shutil.which("gcc") is None:
        return None
    try:
        with tempfile.TemporaryDirectory() as tmp:
            gen = ca.CodeGenerator("crane_dopri.c")
            for function in functions:
                gen.add(function)
            gen.generate(tmp + os.sep)
            source = Path(tmp, "crane_dopri.c")
            source.write_text(source.read_text() + extra_c)
            code = source.read_bytes()
            digest = hashlib.sha256(code + ca.__version__.encode()).hexdigest()[:16]
            cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "crane_sim"
            cache.mkdir(parents=True, exist_ok=True)
            library = cache / f"crane_period_{digest}.so"
            if not library.exists():
                partial = Path(tmp, library.name)
                subprocess.run(["gcc", "-shared", "-fPIC", "-O2", str(source),
                                "-o", str(partial), "-lm"], check=True, capture_output=True,
                               timeout=300)
                shutil.move(str(partial), library)   # atomic enough: same name, same content
        return str(library), ctypes.CDLL(str(library))
    except (OSError, subprocess.SubprocessError, RuntimeError):
        return None


_DP_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_DP_A = ((),
         (1 / 5,),
         (3 / 40, 9 / 40),
         (44 / 45, -56 / 15, 32 / 9),
         (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
         (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656))
_DP_B5 = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0)
_DP_B4 = (5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40)


def _rhs_builder(accel: ca.Function, h_g: float):
    """Symbols and x' = f(tau, x) of the period (wheelset quintics, d linear)."""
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

    return coeffs, d0, d_rate, p, rhs


def _build_rhs(accel: ca.Function, h_g: float) -> ca.Function:
    coeffs, d0, d_rate, p, rhs = _rhs_builder(accel, h_g)
    x = ca.MX.sym("x", 2 * N_Q)
    tau = ca.MX.sym("tau")
    return ca.Function("dopri_rhs", [x, tau, coeffs, d0, d_rate, p], [rhs(tau, x)],
                       ["x", "tau", "coeffs", "d0", "d_rate", "p"], ["xdot"])


def _build_dopri(accel: ca.Function, h_g: float) -> ca.Function:
    coeffs, d0, d_rate, p, rhs = _rhs_builder(accel, h_g)
    x = ca.MX.sym("x", 2 * N_Q)
    k_start = ca.MX.sym("k_start", 2 * N_Q)
    tau0 = ca.MX.sym("tau")
    h = ca.MX.sym("h")
    stages = [k_start]
    for i in range(1, 6):
        xi = x
        for a, k in zip(_DP_A[i], stages):
            if a != 0.0:
                xi = xi + h * a * k
        stages.append(rhs(tau0 + _DP_C[i] * h, xi))
    x5 = x + h * sum(b * k for b, k in zip(_DP_B5, stages) if b != 0.0)
    stages.append(rhs(tau0 + h, x5))                  # first same as last
    x4 = x + h * sum(b * k for b, k in zip(_DP_B4, stages) if b != 0.0)
    return ca.Function("dopri_step", [x, k_start, tau0, h, coeffs, d0, d_rate, p],
                       [x5, x5 - x4, stages[-1]],
                       ["x", "k_start", "tau", "h", "coeffs", "d0", "d_rate", "p"],
                       ["x_new", "err", "k_end"])


_PERIOD_DRIVER_C = r"""
/* ---- crane_sim: the adaptive Dormand-Prince loop of one sampling period (see
   crane_sim.dynamics.PeriodIntegrator; keep in step with _python_period) ---- */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#define CRANE_NX 14
#define CRANE_NCH 40
#define CRANE_MAX_STEPS 100000

/* ends: (6, 40) row-major: value, rate, acceleration of the 40 wheelset channels at the
   period start, then the same at its end; the quintic Hermite coefficients are computed
   here exactly as crane_sim.dynamics.quintic_hermite does.
   settings: d0 (m), d_rate (m/s), ts (s), rtol, atol, max_step (s).
   step_size: in: first step (0: ts/4), out: proposal for the next period.
   counts: out: accepted steps, rejected steps, rhs evaluations. Returns 0 on success. */
CASADI_SYMBOL_EXPORT int crane_dopri_period(const casadi_real* x0, const casadi_real* ends,
    const casadi_real* settings, const casadi_real* p, casadi_real* x_out,
    casadi_real* step_size, long long* counts) {
  const casadi_real d0 = settings[0], d_rate = settings[1], ts = settings[2];
  const casadi_real rtol = settings[3], atol = settings[4], max_step = settings[5];
  casadi_real coeffs[6 * CRANE_NCH];   /* (40, 6) column-major, as CasADi wants it */
  casadi_real x[CRANE_NX], k[CRANE_NX], x_new[CRANE_NX], err[CRANE_NX], k_new[CRANE_NX];
  casadi_real tau = 0.0, h, norm, factor, sum, scale, e, ax, an;
  casadi_int sz_arg, sz_res, sz_iw, sz_w, a2, r2, iw2, w2, it, i;
  const casadi_real** arg; casadi_real** res; casadi_int* iw; casadi_real* w;
  int status = 1;
  dopri_step_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  dopri_rhs_work(&a2, &r2, &iw2, &w2);
  if (a2 > sz_arg) sz_arg = a2;
  if (r2 > sz_res) sz_res = r2;
  if (iw2 > sz_iw) sz_iw = iw2;
  if (w2 > sz_w) sz_w = w2;
  arg = (const casadi_real**) malloc((sz_arg + 8) * sizeof(casadi_real*));
  res = (casadi_real**) malloc((sz_res + 3) * sizeof(casadi_real*));
  iw = (casadi_int*) malloc((sz_iw + 1) * sizeof(casadi_int));
  w = (casadi_real*) malloc((sz_w + 1) * sizeof(casadi_real));
  counts[0] = counts[1] = counts[2] = 0;
  if (!arg || !res || !iw || !w) goto done;
  for (i = 0; i < CRANE_NCH; ++i) {
    const casadi_real y0 = ends[i], v0 = ends[CRANE_NCH + i], a0 = ends[2 * CRANE_NCH + i];
    const casadi_real y1 = ends[3 * CRANE_NCH + i], v1 = ends[4 * CRANE_NCH + i];
    const casadi_real a1 = ends[5 * CRANE_NCH + i], T = ts, dy = y1 - y0;
    coeffs[i] = y0;
    coeffs[CRANE_NCH + i] = v0;
    coeffs[2 * CRANE_NCH + i] = 0.5 * a0;
    coeffs[3 * CRANE_NCH + i] = (20 * dy - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * pow(T, 2))
                                / (2 * pow(T, 3));
    coeffs[4 * CRANE_NCH + i] = (-30 * dy + (14 * v1 + 16 * v0) * T
                                 + (3 * a0 - 2 * a1) * pow(T, 2)) / (2 * pow(T, 4));
    coeffs[5 * CRANE_NCH + i] = (12 * dy - 6 * (v1 + v0) * T + (a1 - a0) * pow(T, 2))
                                / (2 * pow(T, 5));
  }
  memcpy(x, x0, sizeof x);
  arg[0] = x; arg[1] = &tau; arg[2] = coeffs; arg[3] = &d0; arg[4] = &d_rate; arg[5] = p;
  res[0] = k;
  if (dopri_rhs(arg, res, iw, w, 0)) goto done;
  counts[2] += 1;
  h = *step_size > 0 ? *step_size : 0.25 * ts;
  if (max_step < h) h = max_step;
  for (it = 0; it < CRANE_MAX_STEPS; ++it) {
    if (tau >= ts - 1e-12) {
      memcpy(x_out, x, sizeof x);
      status = 0;
      goto done;
    }
    if (ts - tau < h) h = ts - tau;
    arg[0] = x; arg[1] = k; arg[2] = &tau; arg[3] = &h; arg[4] = coeffs; arg[5] = &d0;
    arg[6] = &d_rate; arg[7] = p;
    res[0] = x_new; res[1] = err; res[2] = k_new;
    if (dopri_step(arg, res, iw, w, 0)) goto done;
    counts[2] += 6;
    sum = 0.0;
    for (i = 0; i < CRANE_NX; ++i) {
      ax = fabs(x[i]); an = fabs(x_new[i]);
      scale = atol + rtol * (ax > an ? ax : an);
      e = err[i] / scale;
      sum += e * e;
    }
    norm = sqrt(sum / CRANE_NX);
    if (!isfinite(norm)) norm = 1e10;
    if (norm <= 1.0) {
      tau += h;
      memcpy(x, x_new, sizeof x);
      memcpy(k, k_new, sizeof k);
      counts[0] += 1;
      factor = norm == 0.0 ? 5.0 : 0.9 * pow(norm, -0.2);
      if (factor > 5.0) factor = 5.0;
      if (h < ts - tau || tau >= ts - 1e-12) {   /* do not learn from a clipped last step */
        *step_size = h * factor;
        if (max_step < *step_size) *step_size = max_step;
      }
      h = h * factor;
      if (max_step < h) h = max_step;
    } else {
      counts[1] += 1;
      factor = 0.9 * pow(norm, -0.2);
      h = h * (factor > 0.2 ? factor : 0.2);
      if (h < 1e-10) goto done;
    }
  }
done:
  free(arg); free(res); free(iw); free(w);
  return status;
}
"""
