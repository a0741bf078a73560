"""The 6-DOF kite plant: a design in a flow, over the compiled core of :mod:`kite_env.plant.kernel`.

State (:doc:`/physics/frames_and_state`, thesis 4.12): ``x = [u v w, x y z, p q r, eta eps1 eps2 eps3]``: body-frame
velocity (m/s), NED position of the mass centre (m), body rates (rad/s), unit quaternion body to
NED. The rudder deflection (rad, positive turns the kite to starboard) is held over a step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kite_env._numba import JIT
from kite_env.design.kite_design import KiteDesign, load_design
from kite_env.flow.tidal_flow import TidalFlow
from kite_env.frames import euler_to_quaternion_t, rotation_matrix, rotation_t
from kite_env.hydro.surface import SURFACE_INPUTS
from kite_env.plant import substeps
from kite_env.plant.kernel import (
    MAX_SUBSTEPS,
    actuated_step_at,
    apparent_speed_t,
    plant_step_at,
    rhs,
    substeps_needed_t,
    substeps_t,
)
from kite_env.plant.layout import (
    A_ALPHA,
    A_APPARENT_SPEED,
    A_BETA,
    A_CONTACT_NORMAL,
    A_DYNAMIC_PRESSURE,
    A_ELECTRICAL_POWER,
    A_ENVELOPE_CLAMPED,
    A_HUB_AXIAL_SPEED,
    A_HUB_SPEED,
    A_INERTIAL,
    A_RUDDER_INPUT,
    A_SHAFT_POWER,
    A_SIZE,
    A_SURFACE_NON_FINITE_INPUT,
    A_TENSION,
    A_TETHER_LENGTH,
    A_TETHER_RATE,
    A_TURBINE_THRUST,
    LOAD_SOURCES,
    LOADS,
    STATE,
    STATE_SIZE,
    W_RHS_SCRATCH,
    X_POSITION,
    X_QUATERNION,
    X_VELOCITY,
    rk4_work_size,
)
from kite_env.plant.parameters import pack_parameters, surface_arrays

FORCE_SOURCES = ("hydro", "tether", "gravity", "buoyancy", "turbine", "damping", "contact")
STATE_NAMES = ("u", "v", "w", "x", "y", "z", "p", "q", "r", "eta", "eps1", "eps2", "eps3")


def check_state(x, name: str = "state") -> np.ndarray:
    """A float64 copy of a state (``STATE_SIZE``), or a ``ValueError`` naming what is wrong."""
    a = np.array(x, dtype=np.float64)
    if a.shape != (STATE_SIZE,):
        raise ValueError(f"{name}: expected shape ({STATE_SIZE},) {STATE_NAMES}, got {a.shape}")
    bad = ~np.isfinite(a)
    if bad.any():
        raise ValueError(f"{name}: non-finite entries {[STATE_NAMES[i] for i in np.flatnonzero(bad)]}")
    if np.linalg.norm(a[STATE.slice("quaternion")]) < 1e-6:
        raise ValueError(f"{name}: quaternion (eta, eps1..3) must have a non-zero norm")
    return a


def check_time(t, name: str = "t") -> float:
    """A finite time (s), or a ``ValueError`` naming the field."""
    return check_finite(t, name, "s")


def check_finite(value, name: str, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number ({unit}), got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {v!r}")
    return v


def check_rudder(rudder_rad, name: str = "rudder_rad") -> float:
    return check_finite(rudder_rad, name, "rad")


def check_dt(dt) -> float:
    d = check_finite(dt, "dt", "s")
    if not d > 0.0:
        raise ValueError(f"dt: must be in (0, inf), got {dt!r}")
    return d


class KitePlant:
    """A kite design flying in a flow, with every force of :doc:`/physics/forces`.

    Arguments:
        design: a :class:`KiteDesign` or the name/path of one.
        flow: a :class:`TidalFlow` (default: steady 1.6 m/s towards north, 100 m of water).
        forces: the enabled force sources, a subset of ``FORCE_SOURCES`` (default all).
        max_substep_s: a fixed RK4 substep. By default each step picks its substeps: at most
            ``TETHER_FRACTION`` of the tether's axial period, and at most ``STABILITY_MARGIN /
            |lambda(V)|`` for the stiffest mode of the linearised kite, whose rate grows in
            proportion to the apparent speed V (the damped pitch and roll modes); ``|lambda|`` is
            measured once at the top speed of the hydrodynamic envelope (:mod:`kite_env.plant.substeps`).
            This is the largest substep that passes the step-size convergence test.
        substep_scale: multiplies both default limits (0.5 halves the substeps, for convergence
            checks).
    """

    TETHER_FRACTION = substeps.TETHER_FRACTION
    STABILITY_MARGIN = substeps.STABILITY_MARGIN

    def __init__(self, design: KiteDesign | str, flow: TidalFlow | None = None, forces=None,
                 max_substep_s: float | None = None, substep_scale: float = 1.0):
        self.design = load_design(design) if not isinstance(design, KiteDesign) else design
        self.flow = flow if flow is not None else TidalFlow()
        forces = FORCE_SOURCES if forces is None else tuple(forces)
        unknown = set(forces) - set(FORCE_SOURCES)
        if unknown:
            raise ValueError(f"forces: unknown sources {sorted(unknown)}; allowed: {list(FORCE_SOURCES)}")
        self.forces = forces
        self.surface = surface_arrays(self.design)
        scale = float(substep_scale)
        if not (0.0 < scale <= 1.0):
            raise ValueError(f"substep_scale: {substep_scale!r} is outside the allowed range (0, 1]")
        if max_substep_s is None:
            self.top_speed_m_s = substeps.top_speed_m_s(self.design)
            self.rate_per_speed = substeps.stiff_rate_per_speed(self.design, forces)
            self.max_substep_s = substeps.max_substep_s(self.design, scale)
        else:
            self.max_substep_s = float(max_substep_s)
            self.rate_per_speed = 0.0
            if not (math.isfinite(self.max_substep_s) and self.max_substep_s > 0.0):
                raise ValueError(f"max_substep_s: must be in (0, inf), got {max_substep_s!r}")
        self.prm = pack_parameters(self.design, forces, self.max_substep_s, self.rate_per_speed,
                                   scale * self.STABILITY_MARGIN)
        self._work = np.zeros(rk4_work_size(self.surface[0].shape[0]))
        self._aux = np.zeros(A_SIZE)

    # --- properties ---------------------------------------------------------------------------
    @property
    def mass_matrix(self) -> np.ndarray:
        """``M_RB + M_A`` (6x6), body frame at the mass centre."""
        return self.design.mass_matrix

    @property
    def tether_period_s(self) -> float:
        """Period of the tether's axial mode with the kite's mass along body z
        (:func:`kite_env.plant.substeps.tether_period_s`)."""
        return substeps.tether_period_s(self.design)

    def stiffest_rate(self) -> float:
        """Largest ``|eigenvalue|`` (1/s) of the kite's Jacobian in crosswind flight at trim
        (:func:`kite_env.plant.substeps.stiffest_rate`)."""
        return substeps.stiffest_rate(self.design, self.forces)

    @property
    def flow_arrays(self) -> tuple:
        """The flow's arrays for the kernels, ``(row, modes, site)`` with ``site = (site_v, site_t,
        site_h)`` one argument (:meth:`TidalFlow.arrays`)."""
        row, modes, *site = self.flow.arrays()
        return row, modes, tuple(site)

    def substeps(self, t: float, x, dt: float) -> int:
        """The RK4 substeps a step of ``dt`` from state ``x`` at time ``t`` takes."""
        speed = apparent_speed_t(check_time(t), check_state(x), *self.flow_arrays, self._work[W_RHS_SCRATCH:])
        return int(substeps_t(check_dt(dt), speed, self.prm))

    # --- dynamics -----------------------------------------------------------------------------
    def derivative(self, t: float, x, rudder_rad: float) -> np.ndarray:
        """``x_dot`` (``STATE_SIZE``) at time ``t`` (s), state ``x`` and rudder deflection (rad)."""
        t, xs, d = check_time(t), check_state(x), check_rudder(rudder_rad)
        out = np.empty(STATE_SIZE)
        rhs(t, xs, d, self.prm, self.surface, *self.flow_arrays, out, self._aux, True,
            self._work[W_RHS_SCRATCH:])
        check_surface_inputs(self._aux)
        return out

    def step(self, t: float, x, rudder_rad: float, dt: float, speed_m_s: float | None = None) -> np.ndarray:
        """The state after ``dt`` seconds of fixed-step RK4 (substeps of at most ``max_substep_s``);
        a ``ValueError`` if the step needs more than ``MAX_SUBSTEPS`` substeps. ``speed_m_s``: the
        apparent speed at ``(t, x)``, which sets the substeps, if the caller has it (the loads' at
        the state, as the env has them); else it is evaluated."""
        t, xs, d, dt = check_time(t), check_state(x), check_rudder(rudder_rad), check_dt(dt)
        speed = self.check_substeps(t, xs, dt, speed_m_s)
        plant_step_at(t, xs, d, dt, speed, self.prm, self.surface, *self.flow_arrays, self._work, self._aux)
        return xs

    def actuated_step(self, t: float, x, rudder_rad: float, rudder_cmd_rad: float, dt: float,
                      speed_m_s: float | None = None):
        """Like :meth:`step`, with the rudder following a command through the design's actuator
        (first-order lag, rate and deflection limits). Returns ``(state, rudder_rad)``."""
        t, xs, d, dt = check_time(t), check_state(x), check_rudder(rudder_rad), check_dt(dt)
        c = check_rudder(rudder_cmd_rad, "rudder_cmd_rad")
        speed = self.check_substeps(t, xs, dt, speed_m_s)
        d = actuated_step_at(t, xs, d, c, dt, speed, self.prm, self.surface, *self.flow_arrays, self._work,
                             self._aux, False)
        return xs, d

    def check_substeps(self, t: float, x: np.ndarray, dt: float, speed_m_s: float | None = None) -> float:
        """The apparent speed at ``(t, x)`` (``speed_m_s`` if given, else evaluated), or a
        ``ValueError`` naming it and the cap if a step of ``dt`` from there needs more RK4 substeps
        than ``MAX_SUBSTEPS`` (the compiled step would take the cap, each substep longer than the
        substep rule allows)."""
        speed = (apparent_speed_t(t, x, *self.flow_arrays, self._work[W_RHS_SCRATCH:]) if speed_m_s is None
                 else float(speed_m_s))
        needed = int(substeps_needed_t(dt, speed, self.prm))
        if needed > MAX_SUBSTEPS:
            raise ValueError(f"dt: a step of {dt:g} s at an apparent speed of {speed:.4g} m/s needs {needed} RK4 "
                             f"substeps, over the cap of {MAX_SUBSTEPS}; take shorter steps")
        return speed

    def loads(self, t: float, x, rudder_rad: float) -> dict:
        """Forces and moments per source (body frame, at the mass centre) and flight quantities."""
        t, xs, d = check_time(t), check_state(x), check_rudder(rudder_rad)
        aux = np.zeros(A_SIZE)
        out = np.empty(STATE_SIZE)
        rhs(t, xs, d, self.prm, self.surface, *self.flow_arrays, out, aux, True, self._work[W_RHS_SCRATCH:])
        check_surface_inputs(aux)
        return loads_dict(aux, xs, self.flow.water_depth_m)

    # --- initiation (thesis 6.3.1; docs: physics/frames_and_state) ---------------------------------
    def initial_state(self, depth_m: float, speed_factor: float = 3.0, pitch_deg: float = 3.0,
                      t: float = 0.0, return_euler: bool = False):
        """Flow-dependent initiation (:func:`initial_state`) of this plant's design in its flow."""
        return initial_state(self.design, self.flow, depth_m, speed_factor, pitch_deg, t, return_euler)


def initial_state(design: KiteDesign, flow: TidalFlow, depth_m: float, speed_factor: float = 3.0,
                  pitch_deg: float = 3.0, t: float = 0.0, return_euler: bool = False):
    """Flow-dependent initiation: downstream at ``depth_m`` below the surface, heading crosswind to
    the right seen from the swivel, pitch ``pitch_deg``, roll minus the polar angle (body z down
    the tether), speed ``speed_factor`` times the flow speed along body x; the tether exactly at
    its unstretched length. Returns the state (and the Euler angles with ``return_euler``).
    """
    t = check_time(t)
    speed_factor = check_finite(speed_factor, "speed_factor", "times the flow speed")
    pitch_deg = check_finite(pitch_deg, "pitch_deg", "deg")
    water = flow.water_depth_m
    if not (0.0 < depth_m < water):
        raise ValueError(f"depth_m: {depth_m} is outside the allowed range (0, {water}) (the water depth)")
    height = water - depth_m
    reach = design.sphere_radius_m
    if height >= reach:
        raise ValueError(f"depth_m: {depth_m} puts the kite {height:.1f} m above the seabed, beyond the "
                         f"tether's reach {reach:.1f} m; allowed range ({max(0.0, water - reach):.1f}, {water})")
    chi = flow.mean_direction_rad(t)
    flow_speed = float(np.linalg.norm(flow.velocity(t, np.array([0.0, 0.0, -height]))))
    x, euler = _initial_state_t(chi, height, flow_speed, float(speed_factor), math.radians(pitch_deg),
                                design.tether.attachment_m, design.tether.length_m, reach)
    return (x, euler) if return_euler else x


@njit(**JIT)
def _initial_state_t(chi, height, flow_speed, speed_factor, pitch, r_t, length, radius):
    """The fixed point of the initiation: the elevation follows from the height and the radius, the
    radius from the tether being straight and unstretched to the attachment."""
    down0, down1 = math.cos(chi), math.sin(chi)
    euler = np.zeros(3)
    e_r = np.zeros(3)
    for _ in range(30):
        el = math.asin(min(height / radius, 1.0))
        euler[0] = -(0.5 * math.pi - el)
        euler[1] = pitch
        euler[2] = chi + 0.5 * math.pi
        q = euler_to_quaternion_t(euler[0], euler[1], euler[2])
        r = rotation_t(q[0], q[1], q[2], q[3])
        e_r[0] = math.cos(el) * down0
        e_r[1] = math.cos(el) * down1
        e_r[2] = -math.sin(el)
        a0 = r[0] * r_t[0] + r[1] * r_t[1] + r[2] * r_t[2]
        a1 = r[3] * r_t[0] + r[4] * r_t[1] + r[5] * r_t[2]
        a2 = r[6] * r_t[0] + r[7] * r_t[1] + r[8] * r_t[2]
        b = e_r[0] * a0 + e_r[1] * a1 + e_r[2] * a2           # |rho e_r + a| = L0
        new = -b + math.sqrt(b * b - (a0 * a0 + a1 * a1 + a2 * a2) + length * length)
        done = abs(new - radius) < 1e-10
        radius = new
        if done:
            break
    el = math.asin(min(height / radius, 1.0))
    e_r[0] = math.cos(el) * down0
    e_r[1] = math.cos(el) * down1
    e_r[2] = -math.sin(el)
    x = np.zeros(STATE_SIZE)
    x[X_VELOCITY] = speed_factor * flow_speed
    x[X_POSITION] = radius * e_r[0]
    x[X_POSITION + 1] = radius * e_r[1]
    x[X_POSITION + 2] = radius * e_r[2]
    q = euler_to_quaternion_t(euler[0], euler[1], euler[2])
    x[X_QUATERNION], x[X_QUATERNION + 1], x[X_QUATERNION + 2], x[X_QUATERNION + 3] = q[0], q[1], q[2], q[3]
    return x, euler


def check_surface_inputs(aux: np.ndarray) -> None:
    """A ``ValueError`` naming the response surface's input that the right-hand side found
    non-finite (the loads' ``surface_non_finite_input`` code), if any."""
    code = int(aux[A_SURFACE_NON_FINITE_INPUT])
    if code:
        raise ValueError(f"{SURFACE_INPUTS[code - 1]}: the response surface's input is not finite "
                         "(the hydrodynamic coefficients are NaN)")


def loads_dict(aux: np.ndarray, x: np.ndarray, water_depth_m: float) -> dict:
    """The loads vector (layout ``A_*``) as a dict of named quantities."""
    out = {
        "tension_n": float(aux[A_TENSION]),
        "tether_length_m": float(aux[A_TETHER_LENGTH]),
        "tether_rate_m_s": float(aux[A_TETHER_RATE]),
        "alpha": float(aux[A_ALPHA]),
        "beta": float(aux[A_BETA]),
        "speed": float(aux[A_APPARENT_SPEED]),
        "qbar_pa": float(aux[A_DYNAMIC_PRESSURE]),
        "power_w": float(aux[A_ELECTRICAL_POWER]),
        "shaft_power_w": float(aux[A_SHAFT_POWER]),
        "hub_speed_m_s": float(aux[A_HUB_SPEED]),
        "hub_axial_speed_m_s": float(aux[A_HUB_AXIAL_SPEED]),
        "thrust_n": float(aux[A_TURBINE_THRUST]),
        "hydro_envelope_exceeded": bool(aux[A_ENVELOPE_CLAMPED] != 0.0),
        "contact_normal_n": float(aux[A_CONTACT_NORMAL]),
        "rudder_input": float(aux[A_RUDDER_INPUT]),
        "flow_ned": aux[LOADS.slice("flow")].copy(),
        "coefficients": aux[LOADS.slice("coefficients")].copy(),
        "depth_m": float(x[X_POSITION + 2] + water_depth_m),
        "height_m": float(-x[X_POSITION + 2]),
    }
    for name, k in LOAD_SOURCES.items():
        out[name] = {"force_n": aux[k:k + 3].copy(), "moment_nm": aux[k + 3:k + 6].copy()}
    out["inertial"] = {"force_n": aux[A_INERTIAL:A_INERTIAL + 3].copy(),
                       "moment_nm": aux[A_INERTIAL + 3:A_INERTIAL + 6].copy()}
    return out


def clearance_m(spec, x) -> np.ndarray:
    """Height (m) of the lowest contact point above the seabed for a state (STATE_SIZE,) or states
    (n, STATE_SIZE);
    negative where the kite penetrates the seabed."""
    xs = np.atleast_2d(np.asarray(x, dtype=float))
    out = np.array([-(s[X_POSITION + 2] + float(np.max((rotation_matrix(s[X_QUATERNION:X_QUATERNION + 4])
                                                         @ spec.points_m.T)[2]))) for s in xs])
    return out if np.ndim(x) == 2 else out[0]
