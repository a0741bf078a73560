"""Frames, rotations and the tether-sphere coordinates (:doc:`/physics/frames_and_state`).

Conventions
-----------
* NED inertial frame, origin at the seabed swivel: x north, y east, z down.
* Body frame at the mass centre: x forward, y starboard, z down (towards the tether in flight).
* Quaternion ``q = [eta, eps1, eps2, eps3]``, scalar first, unit norm.
  ``R(q) = I + 2 eta S(eps) + 2 S(eps)^2`` maps body to NED (Fossen 2021, eq. 2.67);
  the thesis's printed (4.8) has eps1 and eps3 interchanged (:doc:`/physics/errata`).
* Euler angles zyx (yaw psi, pitch theta, roll phi), ``R = Rz(psi) Ry(theta) Rx(phi)``; they are
  used only at the edges (configs, plots, initiation).
* Tether sphere relative to the flow: ``azimuth`` from the downstream direction, positive to the
  right when looking downstream from the swivel; ``elevation`` above the seabed plane; ``course``
  the direction of the velocity in the sphere's tangent plane, 0 towards increasing elevation
  ("up") and +pi/2 towards increasing azimuth ("right").

The ``*_t`` kernels take and return scalars/tuples so that the compiled plant can call them
without allocating; the array functions are thin wrappers for everything else.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kite_env._numba import JIT

# --- compiled scalar kernels -------------------------------------------------------------------

@njit(**JIT)
def rotation_t(eta, e1, e2, e3):
    """Body-to-NED rotation matrix of a unit quaternion, as 9 floats in row-major order."""
    return (
        1.0 - 2.0 * (e2 * e2 + e3 * e3),
        2.0 * (e1 * e2 - eta * e3),
        2.0 * (e1 * e3 + eta * e2),
        2.0 * (e1 * e2 + eta * e3),
        1.0 - 2.0 * (e1 * e1 + e3 * e3),
        2.0 * (e2 * e3 - eta * e1),
        2.0 * (e1 * e3 - eta * e2),
        2.0 * (e2 * e3 + eta * e1),
        1.0 - 2.0 * (e1 * e1 + e2 * e2),
    )


@njit(**JIT)
def quaternion_rate_t(eta, e1, e2, e3, p, q, r):
    """``q_dot = T(q) omega`` with ``T(q)`` of :doc:`/physics/frames_and_state` (thesis 4.9-4.10)."""
    return (
        0.5 * (-e1 * p - e2 * q - e3 * r),
        0.5 * (eta * p - e3 * q + e2 * r),
        0.5 * (e3 * p + eta * q - e1 * r),
        0.5 * (-e2 * p + e1 * q + eta * r),
    )


@njit(**JIT)
def euler_to_quaternion_t(phi, theta, psi):
    """Unit quaternion of zyx Euler angles (roll phi, pitch theta, yaw psi), scalar first."""
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


@njit(**JIT)
def flow_axes_t(direction_rad):
    """Unit vectors (NED) of the flow's sphere frame: downstream, right (looking downstream), up."""
    c, s = math.cos(direction_rad), math.sin(direction_rad)
    return (c, s, 0.0), (-s, c, 0.0), (0.0, 0.0, -1.0)


@njit(**JIT)
def sphere_coordinates_t(px, py, pz, fc, fs):
    """Azimuth, elevation and radius of a NED point; ``(fc, fs)`` = cos/sin of the flow direction.

    The flow direction is the mean horizontal direction the water flows towards.
    """
    down = fc * px + fs * py
    right = -fs * px + fc * py
    up = -pz
    radius = math.sqrt(px * px + py * py + pz * pz)
    azimuth = math.atan2(right, down)
    elevation = math.atan2(up, math.sqrt(down * down + right * right))
    return azimuth, elevation, radius


@njit(**JIT)
def sphere_rates_t(px, py, pz, vx, vy, vz, fc, fs):
    """Azimuth rate, elevation rate (rad/s) and course angle (rad) of a NED point moving at v.

    The course is measured in the tangent plane from the local "up" direction (increasing
    elevation) towards the local "right" (increasing azimuth). Degenerate at the zenith.
    """
    down = fc * px + fs * py
    right = -fs * px + fc * py
    up = -pz
    v_down = fc * vx + fs * vy
    v_right = -fs * vx + fc * vy
    v_up = -vz
    rho2 = down * down + right * right
    rho = math.sqrt(rho2) + 1e-12
    radius = math.sqrt(rho2 + up * up) + 1e-12
    # tangent basis: e_az is horizontal, perpendicular to the radial direction
    e_az = (-right / rho, down / rho, 0.0)
    # e_el = e_r x ... : towards increasing elevation
    sin_el = up / radius
    cos_el = rho / radius
    e_el = (-sin_el * down / rho, -sin_el * right / rho, cos_el)
    v_az = e_az[0] * v_down + e_az[1] * v_right
    v_el = e_el[0] * v_down + e_el[1] * v_right + e_el[2] * v_up
    azimuth_rate = v_az / rho
    elevation_rate = v_el / radius
    course = math.atan2(v_az, v_el)
    return azimuth_rate, elevation_rate, course


# --- array wrappers ----------------------------------------------------------------------------

def skew(a) -> np.ndarray:
    """Cross-product matrix ``S(a)`` with ``S(a) b = a x b``."""
    a = np.asarray(a, dtype=float)
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def rotation_matrix(q) -> np.ndarray:
    """Body-to-NED rotation ``R(q)`` of a unit quaternion ``[eta, eps1, eps2, eps3]``."""
    q = np.asarray(q, dtype=float)
    return np.array(rotation_t(q[0], q[1], q[2], q[3])).reshape(3, 3)


def quaternion_kinematics(q) -> np.ndarray:
    """The 4x3 matrix ``T(q)`` of ``q_dot = T(q) omega``."""
    eta, e1, e2, e3 = np.asarray(q, dtype=float)
    return 0.5 * np.array([[-e1, -e2, -e3], [eta, -e3, e2], [e3, eta, -e1], [-e2, e1, eta]])


def euler_to_quaternion(phi: float, theta: float, psi: float) -> np.ndarray:
    """Unit quaternion of zyx Euler angles in radians."""
    return np.array(euler_to_quaternion_t(float(phi), float(theta), float(psi)))


def euler_rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """``Rz(psi) Ry(theta) Rx(phi)``, body to NED."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    rz = np.array([[cpsi, -spsi, 0.0], [spsi, cpsi, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cth, 0.0, sth], [0.0, 1.0, 0.0], [-sth, 0.0, cth]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cphi, -sphi], [0.0, sphi, cphi]])
    return rz @ ry @ rx


def quaternion_to_euler(q) -> np.ndarray:
    """zyx Euler angles ``[phi, theta, psi]`` (radians) of a unit quaternion."""
    r = rotation_matrix(q)
    phi = math.atan2(r[2, 1], r[2, 2])
    theta = -math.asin(max(-1.0, min(1.0, r[2, 0])))
    psi = math.atan2(r[1, 0], r[0, 0])
    return np.array([phi, theta, psi])


def sphere_coordinates(p_ned, flow_direction_rad: float) -> tuple[float, float, float]:
    """``(azimuth, elevation, radius)`` of a NED position relative to the flow direction."""
    p = np.asarray(p_ned, dtype=float)
    return sphere_coordinates_t(
        p[0], p[1], p[2], math.cos(flow_direction_rad), math.sin(flow_direction_rad)
    )


def sphere_position(azimuth: float, elevation: float, radius: float,
                    flow_direction_rad: float) -> np.ndarray:
    """NED position of a point on the tether sphere (inverse of :func:`sphere_coordinates`)."""
    down, right, up = flow_axes_t(flow_direction_rad)
    ce = math.cos(elevation)
    return radius * (
        ce * math.cos(azimuth) * np.array(down)
        + ce * math.sin(azimuth) * np.array(right)
        + math.sin(elevation) * np.array(up)
    )


@njit(**JIT)
def wrap_angle(a):
    """An angle (rad) wrapped to [-pi, pi]: ``atan2(sin a, cos a)``, a scalar, from Python and from
    kernels (the same bits in both: one compiled function)."""
    return math.atan2(math.sin(a), math.cos(a))
