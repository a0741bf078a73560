"""The force models of DESIGN.md 5 against hand values and independent numpy references: the
rudder's angle of attack, the turbine above rated power, the tether's drag, the rudder actuator."""

import math

import numpy as np
import pytest

from kite_env import KitePlant, TidalFlow, load_design
from kite_env.frames import euler_to_quaternion
from kite_env.hydro import ResponseSurface, rudder_angle_of_attack_t

# --- rudder angle of attack ----------------------------------------------------------------------


def test_rudder_angle_of_attack_by_hand():
    # local flow at a rudder 5 m aft and 1 m above the mass centre: u = u_r + q z - r y, v = v_r + r x - p z
    got = rudder_angle_of_attack_t(0.1, 10.0, 1.0, 0.5, 0.2, 0.1, 0.3, -5.0, 0.0, -1.0)
    u_loc = 10.0 + 0.1 * -1.0 - 0.3 * 0.0          # 9.9
    v_loc = 1.0 + 0.3 * -5.0 - 0.2 * -1.0          # -0.3
    assert got == pytest.approx(0.1 + math.atan(v_loc / u_loc), abs=1e-15)
    assert got == pytest.approx(0.1 - 0.0302938, abs=1e-7)
    # a flow from starboard adds to a positive deflection (both push the fin to port)
    assert rudder_angle_of_attack_t(0.1, 10.0, 1.0, 0.0, 0.0, 0.0, 0.0, -5.0, 0.0, 0.0) == pytest.approx(
        0.1 + math.atan(0.1), abs=1e-15)
    # reversed flow at the fin: the angle is held within 90 deg of the deflection
    assert rudder_angle_of_attack_t(0.05, -2.0, 1.0, 0.0, 0.0, 0.0, 0.0, -5.0, 0.0, 0.0) == pytest.approx(
        0.05 + 0.5 * math.pi, abs=1e-5)


def fin_only_surface(cy_per_rad: float, cn_per_rad: float) -> ResponseSurface:
    """A table in angle-of-attack form whose lateral coefficients come from the fin alone:
    ``CSF = -cy alpha_rudder``, ``Cyaw = cn alpha_rudder`` (linear in the fifth input), constant
    CD and CL, nothing in sideslip or yaw rate directly."""
    half = 0.6                                     # rad, the rudder input's envelope [-0.6, 0.6]
    env = np.array([[-0.3, 0.5], [-0.3, 0.3], [1.0, 30.0], [-0.5, 0.5], [-half, half]])
    coef = np.zeros((6, 2))                        # shape (1, 1, 1, 1, 2): P0, P1 of the rudder input
    coef[0, 0] = 0.05                              # CD
    coef[1, 0] = 0.8                               # CL
    coef[2, 1] = -cy_per_rad * half                # CSF on P1(s) = alpha_rudder / half
    coef[5, 1] = cn_per_rad * half                 # Cyaw
    return ResponseSurface(env, (1, 1, 1, 1, 2), coef, {}, {}, 12.0, rudder_input="angle_of_attack")


@pytest.fixture(scope="module")
def fin_plant():
    design = load_design("deep_green").replace(hydro=fin_only_surface(0.05, 0.03),
                                               hydro_moment_reference_m=np.zeros(3))
    return KitePlant(design, TidalFlow(speed=0.0, water_depth_m=200.0), forces=("hydro",))


def yaw_moment(plant, beta, r, delta):
    """Hydrodynamic yaw moment at 10 m/s apparent speed, 5 deg angle of attack, level attitude."""
    speed, alpha = 10.0, math.radians(5.0)
    x = np.zeros(13)
    x[0:3] = speed * np.array([math.cos(alpha) * math.cos(beta), math.sin(beta), math.sin(alpha) * math.cos(beta)])
    x[5] = -100.0
    x[8] = r
    x[9:13] = euler_to_quaternion(0.0, 0.0, 0.0)
    loads = plant.loads(0.0, x, delta)
    return loads["hydro"]["moment_nm"][2], loads["rudder_input"]


@pytest.mark.parametrize("delta", [-0.1, 0.0, 0.1])
def test_fin_in_angle_of_attack_form_weathercocks_and_damps_yaw(fin_plant, delta):
    """With the table in angle-of-attack form, sideslip (a flow from starboard) must yaw the nose
    into the flow (Cn_beta > 0) and a yaw rate must meet an opposing moment (Cn_r < 0)."""
    n0, a0 = yaw_moment(fin_plant, 0.0, 0.0, delta)
    assert a0 == pytest.approx(delta, abs=1e-12)
    n_beta, a_beta = yaw_moment(fin_plant, math.radians(4.0), 0.0, delta)
    n_r, a_r = yaw_moment(fin_plant, 0.0, 0.2, delta)
    assert a_beta > delta and a_r < delta
    assert n_beta - n0 > 0.0                       # weathercock: restoring
    assert n_r - n0 < 0.0                          # yaw damping
    # and the positive deflection itself gives a positive yaw moment (the sign chain of the README)
    assert yaw_moment(fin_plant, 0.0, 0.0, delta + 0.05)[0] > n0
