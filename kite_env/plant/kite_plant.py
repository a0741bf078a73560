"""The 6-DOF kite plant: a design in a flow, over the compiled core of ``kite_env.plant.kernel``.

State (:doc:`/physics/frames_and_state`, thesis 4.12): ``x = [u v w, x y z, p q r, eta eps1 eps2 eps3]``: body-frame
velocity (m/s), NED position of the mass centre (m), body rates (rad/s), unit quaternion body to
NED. The rudder deflection (rad, positive turns the kite to starboard) is held over a step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kite_env.design.kite_design import KiteDesign, load_design
from kite_env.flow.tidal_flow import TidalFlow
from kite_env.frames import euler_to_quaternion, euler_to_quaternion_t, rotation_matrix, rotation_t
from kite_env.plant import kernel as _core

FORCE_SOURCES = ("hydro", "tether", "gravity", "buoyancy", "turbine", "damping", "contact")
STATE_NAMES = ("u", "v", "w", "x", "y", "z", "p", "q", "r", "eta", "eps1", "eps2", "eps3")


def check_state(x, name: str = "state") -> np.ndarray:
    """A float64 copy of a 13-state, or a ``ValueError`` naming what is wrong."""
    a = np.array(x, dtype=np.float64)
    if a.shape != (13,):
        raise ValueError(f"{name}: expected shape (13,) {STATE_NAMES}, got {a.shape}")
    bad = ~np.isfinite(a)
    if bad.any():
        raise ValueError(f"{name}: non-finite entries {[STATE_NAMES[i] for i in np.flatnonzero(bad)]}")
    if np.linalg.norm(a[9:13]) < 1e-6:
        raise ValueError(f"{name}: quaternion (eta, eps1..3) must have a non-zero norm")
    return a


def check_rudder(rudder_rad, name: str = "rudder_rad") -> float:
    try:
        d = float(rudder_rad)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number (rad), got {rudder_rad!r}") from None
    if not math.isfinite(d):
        raise ValueError(f"{name}: must be finite, got {d!r}")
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
            measured once at the top speed of the hydrodynamic envelope. This is the largest
            substep that passes the step-size convergence test.
        substep_scale: multiplies both default limits (0.5 halves the substeps, for convergence
            checks).
    """

    TETHER_FRACTION = 1.0 / 8.0
    STABILITY_MARGIN = 2.0          # RK4 is stable to |lambda h| = 2.79 on the negative real axis

    def __init__(self, design: KiteDesign | str, flow: TidalFlow | None = None, forces=None,
                 max_substep_s: float | None = None, substep_scale: float = 1.0):
        self.design = load_design(design) if not isinstance(design, KiteDesign) else design
        self.flow = flow if flow is not None else TidalFlow()
        forces = FORCE_SOURCES if forces is None else tuple(forces)
        unknown = set(forces) - set(FORCE_SOURCES)
        if unknown:
            raise ValueError(f"forces: unknown sources {sorted(unknown)}; allowed: {list(FORCE_SOURCES)}")
        self.forces = forces
        hyd = self.design.hydro
        self.hydro_arrays = (hyd.rows, np.array(hyd.shape, dtype=np.int64), hyd.envelope, float(hyd.span_m))
        scale = float(substep_scale)
        if not (0.0 < scale <= 1.0):
            raise ValueError(f"substep_scale: {substep_scale!r} is outside the allowed range (0, 1]")
        if max_substep_s is None:
            self.top_speed_m_s = float(hyd.envelope[2, 1])
            self.rate_per_speed = self.stiffest_rate() / self.top_speed_m_s
            self.max_substep_s = scale * self.TETHER_FRACTION * self.tether_period_s
        else:
            self.max_substep_s = float(max_substep_s)
            self.rate_per_speed = 0.0
            if not (math.isfinite(self.max_substep_s) and self.max_substep_s > 0.0):
                raise ValueError(f"max_substep_s: must be in (0, inf), got {max_substep_s!r}")
        self.prm = _core.pack_parameters(self.design, forces, self.max_substep_s, self.rate_per_speed,
                                         scale * self.STABILITY_MARGIN)
        self._work = np.zeros(_core.work_size(hyd.rows.shape[0]))
        self._aux = np.zeros(_core.A_SIZE)

    # --- properties ---------------------------------------------------------------------------
    @property
    def mass_matrix(self) -> np.ndarray:
        """``M_RB + M_A`` (6x6), body frame at the mass centre."""
        return self.design.mass_matrix

    @property
    def tether_period_s(self) -> float:
        """Period of the tether's axial mode with the kite's mass along body z."""
        e = np.zeros(6)
        e[2] = 1.0
        m_axial = 1.0 / float(e @ np.linalg.solve(self.mass_matrix, e))
        return 2.0 * math.pi / math.sqrt(self.design.tether.stiffness_n_per_m / m_axial)

    def stiffest_rate(self) -> float:
        """Largest |eigenvalue| (1/s) of the kite's Jacobian in crosswind flight at trim, at the top
        speed of the hydrodynamic envelope, in still water, tether stretched by the lift."""
        d = self.design
        speed = float(d.hydro.envelope[2, 1])
        still = KitePlant(d, TidalFlow(speed=0.0, water_depth_m=2.0 * d.sphere_radius_m), self.forces,
                          max_substep_s=1.0)      # a fixed substep: no linearisation of its own
        el = math.radians(30.0)
        euler = (-(0.5 * math.pi - el), d.trim_alpha_rad, 0.5 * math.pi)
        rot = rotation_matrix(euler_to_quaternion(*euler))
        e_r = np.array([math.cos(el), 0.0, -math.sin(el)])
        lift = 0.5 * d.water_density_kg_m3 * speed**2 * d.reference_area_m2 * float(
            d.hydro.coefficients(d.trim_alpha_rad, 0.0, speed, 0.0, 0.0)[1])
        length = d.tether.length_m + max(lift, 0.0) / d.tether.stiffness_n_per_m
        a = rot @ d.tether.attachment_m
        b = float(e_r @ a)
        x = np.zeros(13)
        x[0] = speed * math.cos(d.trim_alpha_rad)
        x[2] = speed * math.sin(d.trim_alpha_rad)
        x[3:6] = (-b + math.sqrt(b * b - float(a @ a) + length**2)) * e_r
        x[9:13] = euler_to_quaternion(*euler)
        jac = np.empty((13, 13))
        for i in range(13):
            h = 1e-6 * max(1.0, abs(x[i]))
            e = np.zeros(13)
            e[i] = h
            jac[:, i] = (still.derivative(0.0, x + e, 0.0) - still.derivative(0.0, x - e, 0.0)) / (2.0 * h)
        return float(np.max(np.abs(np.linalg.eigvals(jac))))

    @property
    def flow_arrays(self) -> tuple:
        """The flow's arrays for the core (:meth:`TidalFlow.arrays`)."""
        return self.flow.arrays()

    def substeps(self, t: float, x, dt: float) -> int:
        """The RK4 substeps a step of ``dt`` from state ``x`` at time ``t`` takes."""
        speed = _core.apparent_speed_t(float(t), check_state(x), *self.flow_arrays, self._work[_core.W_RK4:])
        return int(_core.substeps_t(float(dt), speed, self.prm))

    # --- dynamics -----------------------------------------------------------------------------
    def derivative(self, t: float, x, rudder_rad: float) -> np.ndarray:
        """``x_dot`` (13) at time ``t`` (s), state ``x`` and rudder deflection (rad)."""
        xs = check_state(x)
        d = check_rudder(rudder_rad)
        out = np.empty(13)
        _core.rhs(float(t), xs, d, self.prm, *self.hydro_arrays, *self.flow_arrays, out, self._aux, False,
                  self._work[_core.W_RK4:])
        return out

    def step(self, t: float, x, rudder_rad: float, dt: float) -> np.ndarray:
        """The state after ``dt`` seconds of fixed-step RK4 (substeps of at most ``max_substep_s``)."""
        xs = check_state(x)
        d = check_rudder(rudder_rad)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: must be in (0, inf), got {dt!r}")
        _core.plant_step_one(float(t), xs, d, float(dt), self.prm, *self.hydro_arrays,
                             *self.flow_arrays, self._work, self._aux)
        return xs

    def actuated_step(self, t: float, x, rudder_rad: float, rudder_cmd_rad: float, dt: float):
        """Like :meth:`step`, with the rudder following a command through the design's actuator
        (first-order lag, rate and deflection limits). Returns ``(state, rudder_rad)``."""
        xs = check_state(x)
        d = check_rudder(rudder_rad)
        c = check_rudder(rudder_cmd_rad, "rudder_cmd_rad")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: must be in (0, inf), got {dt!r}")
        d = _core.actuated_step_one(float(t), xs, d, c, float(dt), self.prm, *self.hydro_arrays,
                                    *self.flow_arrays, self._work, self._aux, False)
        return xs, d

    def loads(self, t: float, x, rudder_rad: float) -> dict:
        """Forces and moments per source (body frame, at the mass centre) and flight quantities."""
        xs = check_state(x)
        d = check_rudder(rudder_rad)
        aux = np.zeros(_core.A_SIZE)
        out = np.empty(13)
        _core.rhs(float(t), xs, d, self.prm, *self.hydro_arrays, *self.flow_arrays, out, aux, True,
                  self._work[_core.W_RK4:])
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
    its unstretched length. Returns the 13-state (and the Euler angles with ``return_euler``).
    """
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


@njit(cache=True)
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
    x = np.zeros(13)
    x[0] = speed_factor * flow_speed
    x[3] = radius * e_r[0]
    x[4] = radius * e_r[1]
    x[5] = radius * e_r[2]
    q = euler_to_quaternion_t(euler[0], euler[1], euler[2])
    x[9], x[10], x[11], x[12] = q[0], q[1], q[2], q[3]
    return x, euler


def loads_dict(aux: np.ndarray, x: np.ndarray, water_depth_m: float) -> dict:
    """The core's loads vector as a dict of named quantities."""
    c = _core
    out = {
        "tension_n": float(aux[c.A_TENSION]),
        "tether_length_m": float(aux[c.A_LENGTH]),
        "tether_rate_m_s": float(aux[c.A_LDOT]),
        "alpha": float(aux[c.A_ALPHA]),
        "beta": float(aux[c.A_BETA]),
        "speed": float(aux[c.A_SPEED]),
        "qbar_pa": float(aux[c.A_QBAR]),
        "power_w": float(aux[c.A_POWER]),
        "shaft_power_w": float(aux[c.A_POWER_SHAFT]),
        "hub_speed_m_s": float(aux[c.A_HUB_SPEED]),
        "thrust_n": float(aux[c.A_THRUST]),
        "hydro_envelope_exceeded": bool(aux[c.A_CLAMPED] != 0.0),
        "contact_normal_n": float(aux[c.A_CONTACT_NORMAL]),
        "rudder_input": float(aux[c.A_RUDDER_INPUT]),
        "flow_ned": aux[c.A_VC:c.A_VC + 3].copy(),
        "coefficients": aux[c.A_COEF:c.A_COEF + 6].copy(),
        "depth_m": float(x[5] + water_depth_m),
        "height_m": float(-x[5]),
    }
    for name, k in c.LOAD_SOURCES.items():
        out[name] = {"force_n": aux[k:k + 3].copy(), "moment_nm": aux[k + 3:k + 6].copy()}
    out["inertial"] = {"force_n": aux[c.A_INERTIAL:c.A_INERTIAL + 3].copy(),
                       "moment_nm": aux[c.A_INERTIAL + 3:c.A_INERTIAL + 6].copy()}
    return out
