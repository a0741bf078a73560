"""Rotations, quaternion kinematics and tether-sphere coordinates."""

import math

import numpy as np
import pytest

from kite_env.frames import (
    euler_rotation_matrix,
    euler_to_quaternion,
    quaternion_kinematics,
    quaternion_to_euler,
    rotation_matrix,
    skew,
    sphere_coordinates,
    sphere_position,
    sphere_rates_t,
    wrap_angle,
)


def quat_mul(a, b):
    a0, av = a[0], a[1:]
    b0, bv = b[0], b[1:]
    return np.concatenate([[a0 * b0 - av @ bv], a0 * bv + b0 * av + np.cross(av, bv)])


def test_rotation_matches_euler_zyx(rng):
    for _ in range(50):
        phi, theta, psi = rng.uniform(-math.pi, math.pi), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi)
        r = rotation_matrix(euler_to_quaternion(phi, theta, psi))
        np.testing.assert_allclose(r, euler_rotation_matrix(phi, theta, psi), atol=1e-13)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-13)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-13)
        np.testing.assert_allclose(quaternion_to_euler(euler_to_quaternion(phi, theta, psi)), [phi, theta, psi],
                                   atol=1e-9)


def test_rotation_maps_body_to_ned():
    # yaw 90 deg: body x points east
    r = rotation_matrix(euler_to_quaternion(0.0, 0.0, math.pi / 2))
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    # pitch up 90 deg: body x points up (-z NED)
    r = rotation_matrix(euler_to_quaternion(0.0, math.pi / 2, 0.0))
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 0, -1], atol=1e-15)


def test_quaternion_kinematics_matches_body_rate_rotation(rng):
    """q_dot = T(q) w is the derivative of q(t) = q0 * exp(w t / 2) for a constant body rate."""
    q0 = euler_to_quaternion(*rng.uniform(-1, 1, 3))
    w = rng.normal(size=3)
    h = 1e-6

    def q_at(t):
        ang = np.linalg.norm(w) * t
        dq = np.concatenate([[math.cos(ang / 2)], math.sin(ang / 2) * w / np.linalg.norm(w)])
        return quat_mul(q0, dq)

    numeric = (q_at(h) - q_at(-h)) / (2 * h)
    np.testing.assert_allclose(quaternion_kinematics(q0) @ w, numeric, atol=1e-8)


def test_skew_is_cross_product(rng):
    a, b = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(skew(a) @ b, np.cross(a, b), atol=1e-15)


@pytest.mark.parametrize("flow_deg", [0.0, 30.0, 210.0, 330.0])
def test_sphere_round_trip_and_sign(flow_deg, rng):
    chi = math.radians(flow_deg)
    for _ in range(20):
        az, el, rad = rng.uniform(-1.5, 1.5), rng.uniform(0.0, 1.4), rng.uniform(10, 200)
        p = sphere_position(az, el, rad, chi)
        np.testing.assert_allclose(sphere_coordinates(p, chi), (az, el, rad), atol=1e-10)
    # positive azimuth is to the right looking downstream from the swivel
    p = sphere_position(0.3, 0.0, 100.0, chi)
    downstream = np.array([math.cos(chi), math.sin(chi), 0.0])
    right = np.cross(downstream, [0.0, 0.0, -1.0])           # downstream x up = right (NED)
    assert p @ right > 0


def test_sphere_rates_match_finite_differences(rng):
    chi = 0.7
    for _ in range(20):
        az, el, rad = rng.uniform(-1, 1), rng.uniform(0.1, 1.2), 100.0
        p = sphere_position(az, el, rad, chi)
        v = rng.normal(size=3)
        v -= (v @ p) / (p @ p) * p                           # tangent velocity
        h = 1e-6
        a1, e1, _ = sphere_coordinates(p + h * v, chi)
        a0, e0, _ = sphere_coordinates(p - h * v, chi)
        az_rate, el_rate, course = sphere_rates_t(*p, *v, math.cos(chi), math.sin(chi))
        assert az_rate == pytest.approx((a1 - a0) / (2 * h), rel=1e-6, abs=1e-9)
        assert el_rate == pytest.approx((e1 - e0) / (2 * h), rel=1e-6, abs=1e-9)
        # course: 0 = towards increasing elevation, +90 deg towards increasing azimuth
        assert math.atan2(az_rate * math.cos(el), el_rate) == pytest.approx(course, abs=1e-9)


def test_wrap_angle_is_atan2_of_sine_and_cosine_to_the_bit():
    """The compiled wrap gives exactly what ``atan2(sin a, cos a)`` written out gives."""
    for a in np.random.default_rng(0).uniform(-40.0, 40.0, 2000).tolist() + [0.0, math.pi, -math.pi, 1e-300]:
        assert wrap_angle(a) == math.atan2(math.sin(a), math.cos(a))
        assert -math.pi <= wrap_angle(a) <= math.pi
