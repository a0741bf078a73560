"""Verification of the 6-DOF plant against the equations and known results (:doc:`/verification`)."""

import math

import numpy as np
import pytest

from kite_env import FORCE_SOURCES, KitePlant, TidalFlow, load_design, simulate
from kite_env.frames import euler_to_quaternion, quaternion_to_euler, rotation_matrix
from tests.reference_model import ReferenceFlow, reference_rhs


def random_spd(rng, scales):
    q, _ = np.linalg.qr(rng.normal(size=(len(scales), len(scales))))
    return q @ np.diag(scales) @ q.T


def invariants(design, x):
    """Kinetic energy, NED linear impulse and angular impulse about the origin (Kirchhoff)."""
    m = design.mass_matrix
    nu = np.concatenate([x[0:3], x[6:9]])
    impulse = m @ nu
    r = rotation_matrix(x[9:13])
    p_lin = r @ impulse[0:3]
    h_ang = r @ impulse[3:6] + np.cross(x[3:6], p_lin)
    return 0.5 * nu @ m @ nu, p_lin, h_ang


def test_kirchhoff_invariants_with_full_inertia_and_added_mass(rng):
    base = load_design("deep_green")
    inertia = random_spd(rng, [2.5e4, 3.5e4, 5.5e4])
    assert abs(inertia[0, 2]) > 100 and abs(inertia[0, 1]) > 100          # full tensor
    added = random_spd(rng, [800, 9e3, 2.4e4, 1.4e5, 6.5e4, 4.7e4])
    assert np.all(np.abs(added[~np.eye(6, dtype=bool)]) > 1)               # every coupling present
    design = base.replace(inertia_kg_m2=inertia, added_mass=added, munk_in_coefficients=False)
    plant = KitePlant(design, TidalFlow(speed=0.0), forces=(), max_substep_s=0.01)
    x = np.zeros(13)
    x[0:3] = [6.0, -1.0, 1.5]
    x[3:6] = [40.0, -15.0, -60.0]
    x[6:9] = [0.3, -0.2, 0.4]
    x[9:13] = euler_to_quaternion(0.4, -0.3, 1.2)
    e0, p0, h0 = invariants(design, x)
    t = 0.0
    norms = []
    for _ in range(600):
        x = plant.step(t, x, 0.0, 0.1)
        t += 0.1
        norms.append(np.linalg.norm(x[9:13]))
    e1, p1, h1 = invariants(design, x)
    assert abs(e1 - e0) / e0 < 1e-6
    assert np.linalg.norm(p1 - p0) / np.linalg.norm(p0) < 1e-6
    assert np.linalg.norm(h1 - h0) / np.linalg.norm(h0) < 1e-6
    assert np.max(np.abs(np.array(norms) - 1.0)) < 1e-12
    # and the motion is not trivial: the body tumbled and translated
    assert np.linalg.norm(x[3:6] - [40.0, -15.0, -60.0]) > 100.0


def test_energy_is_conserved_with_the_munk_entries_zeroed(rng):
    """Zeroing the Munk entries keeps C_A skew-symmetric: energy stays, impulse need not."""
    design = load_design("deep_green")
    plant = KitePlant(design, TidalFlow(speed=0.0), forces=(), max_substep_s=0.01)
    x = np.zeros(13)
    x[0:3] = [5.0, 0.5, -1.0]
    x[6:9] = [0.1, 0.2, -0.3]
    x[9] = 1.0
    e0 = invariants(design, x)[0]
    for k in range(300):
        x = plant.step(0.1 * k, x, 0.0, 0.1)
    assert abs(invariants(design, x)[0] - e0) / e0 < 1e-6


@pytest.mark.parametrize("name", ["deep_green", "ncsu_fullscale", "flying_square"])
@pytest.mark.parametrize("munk", [True, False])
def test_compiled_rhs_matches_the_matrix_reference(name, munk, rng):
    """The hand-expanded compiled right-hand side against the equations of the docs' pages
    physics/equations_of_motion and physics/forces written with matrices, in a
    sheared, turbulent, tidal flow of the reference's own (its rate along the path by finite
    differences)."""
    design = load_design(name, munk_in_coefficients=munk)
    flow = TidalFlow(speed=1.3, amplitude=0.4, period_s=900.0, direction_deg=40.0, shear_exponent=1 / 7,
                     turbulence_intensity=0.1, turbulence_time_s=5.0, seed=3, water_depth_m=100.0)
    plant = KitePlant(design, flow)
    reference_flow = ReferenceFlow(flow)
    reach = plant.design.sphere_radius_m
    for _ in range(10):
        x = plant.initial_state(100.0 - rng.uniform(0.2, 0.8) * reach, speed_factor=rng.uniform(3, 7))
        x[0:3] += rng.normal(0, 0.5, 3)
        x[6:9] = rng.normal(0, 0.2, 3)
        x[3:6] *= 1.0 + 1e-3 * rng.uniform(0, 3)          # tether stretched by up to 0.3 %
        t = rng.uniform(0, 300)
        d = rng.uniform(-0.3, 0.3)
        got = plant.derivative(t, x, d)
        want = reference_rhs(design, reference_flow, t, x, d, FORCE_SOURCES)
        np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-8 * np.abs(want).max())


@pytest.mark.parametrize("name", ["deep_green", "ncsu_fullscale", "flying_square"])
def test_compiled_rhs_matches_the_reference_beyond_the_table(name, rng):
    """A kite broadside to the flow, flown backwards or nose-down (alpha 60-175 deg and -40 to
    -120 deg, beyond every table): the compiled right-hand side against the reference's own flat
    plate past the table's edge, in still water so that the body velocity sets alpha."""
    design = load_design(name)
    flow = TidalFlow(speed=0.0, water_depth_m=100.0)
    plant = KitePlant(design, flow)
    reference_flow = ReferenceFlow(flow)
    reach = plant.design.sphere_radius_m
    for alpha_deg in (60.0, 90.0, 135.0, 175.0, -40.0, -120.0):
        x = plant.initial_state(100.0 - 0.5 * reach, speed_factor=1.0)
        speed = rng.uniform(2.0, 6.0)
        x[0:3] = speed * np.array([math.cos(math.radians(alpha_deg)), 0.1, math.sin(math.radians(alpha_deg))])
        x[6:9] = rng.normal(0, 0.1, 3)
        loads = plant.loads(0.0, x, 0.0)
        assert abs(math.degrees(loads["alpha"]) - alpha_deg) < 1.0
        want = reference_rhs(design, reference_flow, 0.0, x, 0.05, FORCE_SOURCES)
        np.testing.assert_allclose(plant.derivative(0.0, x, 0.05), want, rtol=1e-7, atol=1e-8 * np.abs(want).max())


@pytest.mark.parametrize("name", ["deep_green", "ncsu_fullscale", "flying_square"])
def test_mirror_symmetry_of_the_whole_right_hand_side(name, rng):
    """Mirroring a state in the vertical plane of the flow mirrors its derivative (symmetric kite)."""
    plant = KitePlant(name, TidalFlow(speed=1.5, direction_deg=0.0, water_depth_m=150.0))
    flip_state = np.array([1, -1, 1, 1, -1, 1, -1, 1, -1, 1, -1, 1, -1], dtype=float)
    reach = plant.design.sphere_radius_m
    for _ in range(10):
        x = plant.initial_state(150.0 - rng.uniform(0.2, 0.8) * reach, speed_factor=4.0)
        x[0:3] += rng.normal(0, 1.0, 3)
        x[6:9] = rng.normal(0, 0.2, 3)
        d = rng.uniform(-0.3, 0.3)
        np.testing.assert_allclose(plant.derivative(0.0, flip_state * x, -d), flip_state * plant.derivative(0.0, x, d),
                                   rtol=1e-10, atol=1e-10)


def test_flying_square_loads_are_symmetric_at_zero_sideslip_and_rudder():
    plant = KitePlant("flying_square", TidalFlow(speed=1.0, water_depth_m=40.0))
    x = np.zeros(13)
    x[9:13] = euler_to_quaternion(0.0, math.radians(6.0), math.radians(180.0))   # facing the flow
    x[0] = 2.0
    x[3:6] = [10.0, 0.0, -20.0]
    loads = plant.loads(0.0, x, 0.0)
    assert abs(loads["beta"]) < 1e-12
    f, m = loads["hydro"]["force_n"], loads["hydro"]["moment_nm"]
    assert abs(f[1]) < 1e-9 * np.abs(f).max()
    assert abs(m[0]) < 1e-9 * np.abs(m).max() and abs(m[2]) < 1e-9 * np.abs(m).max()
    assert f[2] < 0.0          # lift along -z at positive alpha


def euler_reference(plant, x0, rudder, dt, steps):
    """Test-only Euler-angle propagation: the plant's dynamics, attitude by (thesis 4.6)."""
    def f(y, t):
        q = euler_to_quaternion(*y[9:12])
        x = np.concatenate([y[0:9], q])
        xd = plant.derivative(t, x, rudder)
        phi, theta = y[9], y[10]
        ld = np.array([[1, math.sin(phi) * math.tan(theta), math.cos(phi) * math.tan(theta)],
                       [0, math.cos(phi), -math.sin(phi)],
                       [0, math.sin(phi) / math.cos(theta), math.cos(phi) / math.cos(theta)]])
        return np.concatenate([xd[0:9], ld @ y[6:9]])

    y = np.concatenate([x0[0:9], quaternion_to_euler(x0[9:13])])
    out = [y.copy()]
    t = 0.0
    h = plant.max_substep_s / 2
    n = int(round(dt / h))
    for _ in range(steps):
        for _ in range(n):
            k1 = f(y, t)
            k2 = f(y + 0.5 * h * k1, t + 0.5 * h)
            k3 = f(y + 0.5 * h * k2, t + 0.5 * h)
            k4 = f(y + h * k3, t + h)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
        out.append(y.copy())
    return np.array(out)


def test_euler_and_quaternion_propagation_agree_away_from_90_deg_pitch():
    plant = KitePlant("deep_green", TidalFlow(speed=1.6, water_depth_m=300.0), max_substep_s=0.02)
    x0 = plant.initial_state(250.0)
    rudder, dt, steps = math.radians(8.0), 0.1, 200
    ref = euler_reference(plant, x0, rudder, dt, steps)
    assert np.max(np.abs(ref[:, 10])) < math.radians(60)        # far from the singularity
    x = x0.copy()
    flown = 0.0
    for k in range(steps):
        p = x[3:6].copy()
        x = plant.step(k * dt, x, rudder, dt)
        flown += float(np.linalg.norm(x[3:6] - p))
        if k % 50 == 49:
            np.testing.assert_allclose(x[3:6], ref[k + 1, 3:6], atol=2e-3)
            wrapped = (quaternion_to_euler(x[9:13]) - ref[k + 1, 9:12] + math.pi) % (2 * math.pi) - math.pi
            np.testing.assert_allclose(wrapped, 0.0, atol=1e-4)
    assert flown > 50.0      # it flew (a tight circle may end near its start: distance flown, not displacement)


def test_quaternion_plant_flies_through_90_deg_pitch():
    """A free body pitching at a constant rate passes theta = 90 deg, where Euler rates are singular."""
    design = load_design("deep_green", added_mass=np.zeros((6, 6)))
    plant = KitePlant(design, TidalFlow(speed=0.0), forces=(), max_substep_s=0.01)
    q_rate = 0.5
    x = np.zeros(13)
    x[7] = q_rate
    x[9] = 1.0
    for k in range(40):
        x = plant.step(0.1 * k, x, 0.0, 0.1)
        t = 0.1 * (k + 1)
        np.testing.assert_allclose(x[9:13], [math.cos(q_rate * t / 2), 0, math.sin(q_rate * t / 2), 0], atol=1e-10)
    pitched = 2.0 * math.atan2(x[11], x[9])                     # continuous pitch angle of the rotation
    assert pitched == pytest.approx(q_rate * 4.0, abs=1e-9) and pitched > math.pi / 2
    body_x = rotation_matrix(x[9:13])[:, 0]
    assert body_x[0] < 0.0 and body_x[2] < 0.0                  # nose past the vertical: aft and up


def test_buoyant_equilibrium_on_a_vertical_tether():
    """Net buoyancy, no flow: the kite, released level with its attachment above the swivel, tilts
    until its mass centre, centre of volume and attachment line up, and rides on a vertical tether
    whose tension is the net buoyancy and whose stretch is tension / stiffness. (The pendulum mode,
    about two minutes long, is barely damped at zero flow: hydrodynamic damping is quadratic.)"""
    base = load_design("deep_green")
    design = base.replace(volume_m3=1.05 * base.volume_m3)
    net = design.buoyancy_n - design.weight_n
    plant = KitePlant(design, TidalFlow(speed=0.0, water_depth_m=200.0))
    x = np.zeros(13)
    x[9] = 1.0
    r_t = design.tether.attachment_m
    x[3:6] = np.array([0.0, 0.0, -design.tether.length_m]) - r_t        # attachment above the swivel
    tension, angle, stretch = [], [], []
    for k in range(5000):
        x = plant.step(0.1 * k, x, 0.0, 0.1)
        if k >= 3000:
            loads = plant.loads(0.1 * k, x, 0.0)
            att = x[3:6] + rotation_matrix(x[9:13]) @ r_t
            tension.append(loads["tension_n"])
            angle.append(math.atan2(math.hypot(att[0], att[1]), -att[2]))
            stretch.append(np.linalg.norm(att) - design.tether.length_m)
    mean_t = float(np.mean(tension))
    assert mean_t == pytest.approx(net, rel=0.005)
    assert max(angle) < math.radians(0.1)
    assert float(np.mean(stretch)) == pytest.approx(mean_t / design.tether.stiffness_n_per_m, rel=0.01)


def test_straight_flight_settles_at_the_design_trim():
    plant = KitePlant("deep_green", TidalFlow(speed=1.6, water_depth_m=100.0))
    traj = simulate(plant, plant.initial_state(50.0), lambda t, x, loads: 0.0, 8.0)
    alpha = traj.loads["alpha"][traj.t > 4.0]
    assert np.degrees(alpha).mean() == pytest.approx(math.degrees(plant.design.trim_alpha_rad), abs=0.75)


def test_constant_rudder_settles_to_a_steady_circle_over_30_minutes():
    """Constant rudder: a steady circle in which alpha, beta and speed settle (thesis figs 8.5-8.8).

    A kite circling at a fixed rudder is advected by the flow's component along the tether sphere,
    ``V sin(elevation)`` towards the wind window's centre, until its circle is centred there: the
    circle settles around azimuth 0, elevation 0. For a swivel on the seabed that centre lies in the
    seabed plane, so this run has no seabed contact and ignores the seabed (recorded as an event, not a stop).
    """
    no_seabed = [f for f in FORCE_SOURCES if f != "contact"]
    plant = KitePlant("deep_green", TidalFlow(speed=1.6, water_depth_m=300.0), forces=no_seabed)
    traj = simulate(plant, plant.initial_state(250.0), lambda t, x, loads: math.radians(15.0), 1800.0, stop_on=())
    assert traj.t[-1] == pytest.approx(1800.0)
    assert np.all(np.isfinite(traj.x))
    L = traj.loads
    last, before = traj.t > 1500.0, (traj.t > 1200.0) & (traj.t <= 1500.0)
    for key, spread, drift in (("alpha", math.radians(1.0), math.radians(0.05)),
                               ("beta", math.radians(1.0), math.radians(0.05)), ("speed", 0.5, 0.02)):
        assert np.ptp(L[key][last]) < spread, key
        assert abs(L[key][last].mean() - L[key][before].mean()) < drift, key
    sph = traj.sphere
    centre = [0.5 * (sph[k][last].max() + sph[k][last].min()) for k in ("azimuth", "elevation")]
    assert abs(centre[0]) < math.radians(5.0) and abs(centre[1]) < math.radians(5.0)
    assert L["speed"][last].mean() > 5 * 1.6


def test_flying_square_drifts_through_slack_water_and_restarts():
    """Thesis fig 7.4: sinusoidal flow from its maximum through slack to its maximum the other way,
    rudder fixed at 20 deg: the square follows the flow through slack and flies again. The thesis's
    simulator had no seabed and neither has this run (with it: tests/test_contact.py)."""
    flow = TidalFlow(speed=0.0, amplitude=1.0, period_s=600.0, phase_deg=90.0, direction_deg=0.0,
                     ebb_direction_deg=180.0, water_depth_m=40.0)
    plant = KitePlant("flying_square", flow, forces=[f for f in FORCE_SOURCES if f != "contact"])
    traj = simulate(plant, plant.initial_state(22.0), lambda t, x, loads: math.radians(20.0), 330.0, stop_on=())
    L = traj.loads
    t = traj.t
    flying = (t > 20) & (t < 60)
    assert L["speed"][flying].mean() > 2.0 * 1.0 and L["tension_n"][flying].mean() > 1e3
    # slack water (flow below 0.1 m/s): the square drifts with the water; its tether is slack most
    # of the time and carries at most what the square's momentum through the water gives, a
    # small fraction of the flying tension
    slack = (t > 140) & (t < 160)
    assert L["tension_n"][slack].max() < 0.01 * L["tension_n"][flying].mean() and L["speed"][slack].max() < 0.5
    drifting = (t > 160) & (t < 250)
    assert L["tension_n"][drifting].max() == 0.0
    again = t > 290
    assert L["speed"][again].mean() > 2.0 * 0.95 and L["tension_n"][again].mean() > 1e3
    assert traj.x[0, 3] > 20.0 and np.all(traj.x[again, 3] < -15.0)      # downstream of the other tide
    assert np.all(np.isfinite(traj.x))


@pytest.mark.parametrize("flow_deg", [0.0, 30.0, 210.0, 330.0])
def test_flow_dependent_initiation(flow_deg):
    flow = TidalFlow(speed=1.5, direction_deg=flow_deg, water_depth_m=100.0)
    plant = KitePlant("deep_green", flow)
    x, euler = plant.initial_state(45.0, return_euler=True)
    chi = math.radians(flow_deg)
    downstream = np.array([math.cos(chi), math.sin(chi), 0.0])
    right = np.cross(downstream, [0.0, 0.0, -1.0])
    p = x[3:6]
    assert p[2] + 100.0 == pytest.approx(45.0, abs=1e-9)                   # at the asked depth
    assert p @ downstream > 0 and abs(p @ right) < 1e-9                      # downstream
    r = rotation_matrix(x[9:13])
    attach = p + r @ plant.design.tether.attachment_m
    assert np.linalg.norm(attach) == pytest.approx(plant.design.tether.length_m, abs=1e-6)   # just taut
    to_swivel = -attach / np.linalg.norm(attach)
    assert math.degrees(math.acos(r[:, 2] @ to_swivel)) < 3.0 + 1.0          # body z down the tether (3 deg pitch)
    assert r[:, 0] @ right > 0.99                                            # heading right, seen from the swivel
    assert x[0] == pytest.approx(3.0 * 1.5)
    assert euler[1] == pytest.approx(math.radians(3.0))
    assert euler[0] == pytest.approx(-(math.pi / 2 - math.asin(55.0 / np.linalg.norm(p))), abs=1e-12)


@pytest.mark.parametrize("name", ["deep_green", "ncsu_fullscale", "flying_square"])
def test_step_size_convergence(name):
    """Halving the default substeps changes a 60 s free flight (140-190 m flown) by less than 2 cm in
    position and 2 cm/s in velocity. Measured: deep_green 2.6 mm (one substep of 0.1 s),
    ncsu_fullscale 7.7 mm, flying_square 9.0 mm (its stiff 30 m tether snapping taut after the
    initiation; RK4 loses order at the slack/taut kink)."""
    flow = TidalFlow(speed=1.5, water_depth_m=300.0)

    def run(scale):
        # free flight: the flying square, on its 30 m tether, reaches the seabed within the 60 s, and
        # RK4 loses its order at the contact's Coulomb kink (0.55 m between the two step sizes)
        plant = KitePlant(name, flow, substep_scale=scale, forces=[f for f in FORCE_SOURCES if f != "contact"])
        x = plant.initial_state(250.0 if name != "flying_square" else 290.0)
        out, subs = [], []
        for k in range(600):
            subs.append(plant.substeps(0.1 * k, x, 0.1))
            x = plant.step(0.1 * k, x, math.radians(10.0) * math.sin(0.3 * k * 0.1), 0.1)
            out.append(x.copy())
        return np.array(out), np.array(subs)

    coarse, n_coarse = run(1.0)
    fine, n_fine = run(0.5)
    assert np.all(n_fine >= 2 * n_coarse - 1)
    assert np.max(np.abs(coarse[:, 3:6] - fine[:, 3:6])) < 0.02
    assert np.max(np.abs(coarse[:, 0:3] - fine[:, 0:3])) < 0.02


def test_substeps_grow_with_speed_to_keep_rk4_stable():
    plant = KitePlant("ncsu_fullscale", TidalFlow(speed=1.5, water_depth_m=300.0))
    x = plant.initial_state(250.0)
    slow = plant.substeps(0.0, x, 0.1)
    fast = x.copy()
    fast[0] *= 4.0
    assert plant.substeps(0.0, fast, 0.1) > slow
    speed = float(np.linalg.norm(plant.loads(0.0, fast, 0.0)["speed"]))
    n = plant.substeps(0.0, fast, 0.1)
    assert plant.rate_per_speed * speed * 0.1 / n <= plant.STABILITY_MARGIN + 1e-9


def test_bad_input_is_named():
    plant = KitePlant("deep_green")
    x = plant.initial_state(50.0)
    bad = x.copy()
    bad[7] = np.nan
    with pytest.raises(ValueError, match=r"state: non-finite entries \['q'\]"):
        plant.step(0.0, bad, 0.0, 0.1)
    with pytest.raises(ValueError, match="rudder_rad: must be finite"):
        plant.derivative(0.0, x, float("inf"))
    with pytest.raises(ValueError, match=r"expected shape \(13,\)"):
        plant.loads(0.0, x[:12], 0.0)
    with pytest.raises(ValueError, match="forces: unknown sources"):
        KitePlant("deep_green", forces=("hydro", "magic"))
    with pytest.raises(ValueError, match=r"depth_m: 150.0 is outside the allowed range \(0, 100.0\)"):
        plant.initial_state(150.0)


def test_simulate_reports_leaving_the_water_and_tether_overload():
    design = load_design("deep_green", tether={"breaking_load_n": 2e5})
    plant = KitePlant(design, TidalFlow(speed=1.6, water_depth_m=100.0),       # no contact: it can leave the water
                      forces=[f for f in FORCE_SOURCES if f != "contact"])
    traj = simulate(plant, plant.initial_state(50.0), lambda t, x, loads: math.radians(15.0), 300.0)
    overload = traj.event("tether_over_breaking_load")
    assert overload is not None and overload["count"] > 1
    seabed = traj.event("seabed")
    assert seabed is not None and traj.t[-1] == pytest.approx(seabed["t"])   # stopped there
    assert traj.x[-1, 5] > 0.0


def test_simulate_flies_the_bits_of_the_plant_stepped_alone():
    """simulate sets each step's substeps from the apparent speed of the loads it records at the
    step's state, as the env does; the plant stepped alone evaluates that speed itself. Through a
    turbulent flow, whose speed moves the substep count from step to step, both fly the same bits."""
    plant = KitePlant("deep_green", TidalFlow(speed=1.6, turbulence_intensity=0.08, turbulence_time_s=10.0, seed=3,
                                              water_depth_m=100.0))
    x0 = plant.initial_state(50.0)
    dt = 0.5                 # long enough that the substeps follow the speed
    traj = simulate(plant, x0, lambda t, x, loads: 0.3 * math.sin(0.7 * t), 20.0, dt=dt, stop_on=())
    x, delta = x0.copy(), 0.0
    counts = set()
    for k in range(len(traj.t) - 1):
        counts.add(plant.substeps(k * dt, x, dt))
        x, delta = plant.actuated_step(k * dt, x, delta, traj.rudder_cmd[k], dt)
        np.testing.assert_array_equal(x, traj.x[k + 1])
        assert delta == traj.rudder[k + 1]
    assert len(counts) > 1
