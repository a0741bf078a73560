"""The ceiling's CasADi right-hand side against the compiled one (kite_env.plant.kernel.rhs): two
independent codings of the same equations must agree to rounding at states on the smooth branch
(taut tether, turbine below rated, surface inside its envelope, far from the seabed)."""

import math

import numpy as np
import pytest

from kite_env import KitePlant, TidalFlow
from kite_env.evaluation.energy import default_conditions
from kite_env.frames import rotation_t
from tests.conftest import DESIGNS

casadi = pytest.importorskip("casadi")

from kite_env.ceiling.casadi_model import branch_margins, casadi_rhs, rhs_function  # noqa: E402

FLOW_M_S = 1.4
BLOCKS = {"velocity rate": slice(0, 3), "position rate": slice(3, 6), "body-rate rate": slice(6, 9),
          "quaternion rate": slice(9, 13)}


def branch_states(plant, rng, n):
    """States on the smooth branch: apparent flow inside the surface's envelope, the tether
    stretched by 2-20 cm, a random attitude near the launch's, the mass centre far above the
    seabed; kept where the compiled plant agrees it is on the branch."""
    design, env = plant.design, plant.design.hydro.envelope
    water, start = default_conditions(design)
    x_launch = plant.initial_state(start)
    length = design.tether.length_m
    r_t = np.asarray(design.tether.attachment_m, dtype=float)
    out = []
    while len(out) < n:
        x = x_launch.copy()
        axis = rng.normal(size=3)
        angle = rng.uniform(-0.2, 0.2)
        dq = np.array([math.cos(angle / 2), *(math.sin(angle / 2) * axis / np.linalg.norm(axis))])
        q = x[9:13]
        x[9:13] = [q[0] * dq[0] - q[1:] @ dq[1:], *(q[0] * dq[1:] + dq[0] * q[1:] + np.cross(q[1:], dq[1:]))]
        x[9:13] *= rng.uniform(0.98, 1.02)                       # the rhs must not assume a unit quaternion
        rot = np.array(rotation_t(*(x[9:13] / np.linalg.norm(x[9:13])))).reshape(3, 3)
        lo, hi = env[:, 0], env[:, 1]
        alpha, beta, speed = (rng.uniform(lo[k] + 0.1 * (hi[k] - lo[k]), hi[k] - 0.1 * (hi[k] - lo[k]))
                              for k in range(3))
        yaw_hat = rng.uniform(0.8 * lo[3], 0.8 * hi[3])
        c_b = rot.T @ np.array([FLOW_M_S, 0.0, 0.0])
        v_r = speed * np.array([math.cos(alpha) * math.cos(beta), math.sin(beta), math.sin(alpha) * math.cos(beta)])
        x[0:3] = v_r + c_b
        x[6:9] = [rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), yaw_hat * 2.0 * speed / design.reference_span_m]
        elevation, azimuth = rng.uniform(0.3, 0.6), rng.uniform(-0.5, 0.5)
        e = np.array([math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth),
                      -math.sin(elevation)])
        arm = rot @ r_t
        x[3:6] = e * (length + rng.uniform(0.02, 0.2)) - arm
        rudder = rng.uniform(-0.9, 0.9) * design.rudder.max_deflection_rad
        loads = plant.loads(0.0, x, rudder)
        rated = design.turbine.rated_power_w if design.turbine is not None else math.inf
        if (loads["tension_n"] > 0.0 and not loads["hydro_envelope_exceeded"] and loads["contact_normal_n"] == 0.0
                and loads["power_w"] < 0.99 * rated and -x[5] < water):
            out.append((x, rudder, loads))
    return out


@pytest.mark.parametrize("name", DESIGNS)
def test_casadi_rhs_equals_the_compiled_rhs_on_the_smooth_branch(name, designs):
    design = designs[name]
    water, _ = default_conditions(design)
    plant = KitePlant(design, TidalFlow(speed=FLOW_M_S, water_depth_m=water))
    f = rhs_function(plant, (FLOW_M_S, 0.0, 0.0))
    rng = np.random.default_rng(18)
    for x, rudder, loads in branch_states(plant, rng, 12):
        compiled = plant.derivative(0.0, x, rudder)
        res = f(x=x, delta=rudder)
        ours = np.array(res["x_dot"]).ravel()
        for block, sl in BLOCKS.items():
            scale = np.max(np.abs(compiled[sl]))
            assert np.max(np.abs(ours[sl] - compiled[sl])) <= 1e-9 * scale, (name, block, ours[sl], compiled[sl])
        for key in ("tension_n", "power_w"):
            assert abs(float(res[key]) - loads[key]) <= 1e-9 * max(abs(loads[key]), 1.0), (name, key)
        margins = branch_margins(plant.prm, design.hydro, {k: float(v) for k, v in res.items() if k != "x_dot"})
        assert min(margins.values()) > 0.0, (name, margins)


def test_casadi_rhs_is_symbolic_and_differentiable(designs):
    """The model builds on CasADi symbols (what the collocation needs): its Jacobian evaluates finite."""
    design = designs["deep_green"]
    plant = KitePlant(design, TidalFlow(speed=FLOW_M_S, water_depth_m=default_conditions(design)[0]))
    x = casadi.SX.sym("x", 13)
    d = casadi.SX.sym("d")
    x_dot, _ = casadi_rhs(plant.prm, design.hydro, (FLOW_M_S, 0.0, 0.0), x, d)
    jac = casadi.Function("j", [x, d], [casadi.jacobian(x_dot, x)])
    x0, rudder, _ = branch_states(plant, np.random.default_rng(1), 1)[0]
    assert np.all(np.isfinite(np.array(jac(x0, rudder))))
