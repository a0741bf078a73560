"""The environment's compiled step: actuator, plant, observation, reward and episode end, for N
kites in one call. The single env is this kernel at N = 1 (serial entry point); the vector env
calls the parallel entry point. The layouts of the per-kite state (``KS_*``), the episode
parameters (``E_*``), the observation (``O_*``) and the info (``I_*``) are in
:mod:`kite_env.envs.layout`; the response surface and the site record travel as one argument each
(``surface``, ``site``: see :mod:`kite_env.plant.kernel`).
"""

from __future__ import annotations

import math

from numba import njit, prange

from kite_env._numba import JIT, JIT_PARALLEL
from kite_env.envs.figure_eight import closest_point_t, great_circle_t, lemniscate_t
from kite_env.envs.layout import (
    E_ANGLE_NOISE,
    E_CONTROL_PERIOD,
    E_MAX_STEPS,
    E_MAX_TWIST,
    E_OBSERVE_PATH,
    E_PENALTY_ZONE_WIDTH,
    E_SEABED_LIMIT,
    E_SENSORS_REALISTIC,
    E_SPEED_NOISE,
    E_STALL_ALPHA,
    E_STALL_SPEED_RATIO,
    E_STALL_TIME,
    E_SURFACE_LIMIT,
    E_TASK_IS_TRACK,
    E_TENSION_FRACTION,
    E_TENSION_NOISE,
    E_TRACK_SIGMA,
    E_WEIGHT_DEPTH_MARGIN,
    E_WEIGHT_ENVELOPE,
    E_WEIGHT_LOAD,
    E_WEIGHT_OVER_TENSION,
    E_WEIGHT_POWER,
    E_WEIGHT_RUDDER_RATE,
    E_WEIGHT_TERMINATION,
    E_WEIGHT_TERMINATION_REMAINING,
    E_WEIGHT_TRACK,
    END_NON_FINITE,
    END_NONE,
    END_SEABED,
    END_STALL,
    END_SURFACE,
    END_TETHER,
    END_TWIST,
    I_ALPHA,
    I_BETA,
    I_DEPTH_M,
    I_FLOW_DIRECTION_DEG,
    I_FLOW_SPEED_M_S,
    I_HEIGHT_M,
    I_HYDRO_ENVELOPE_EXCEEDED,
    I_POWER_W,
    I_REWARD_DEPTH_MARGIN,
    I_REWARD_ENVELOPE,
    I_REWARD_LOAD,
    I_REWARD_OVER_TENSION,
    I_REWARD_POWER,
    I_REWARD_RUDDER_RATE,
    I_REWARD_TERMINATION,
    I_REWARD_TRACK,
    I_REWARDS_END,
    I_REWARDS_START,
    I_RUDDER_RAD,
    I_SHAFT_POWER_W,
    I_SPEED_M_S,
    I_T_S,
    I_TENSION_N,
    I_TETHER_TWIST_TURNS,
    I_THRUST_N,
    KS_COURSE,
    KS_PATH,
    KS_PATH_PARAMETER,
    KS_POWER_REFERENCE,
    KS_RUDDER,
    KS_STALL_TIME,
    KS_STATE,
    KS_STEP_WORTH,
    KS_STEPS,
    KS_TETHER_TWIST,
    KS_TIME,
    O_ALPHA,
    O_AZIMUTH,
    O_AZIMUTH_SPEED,
    O_BETA,
    O_COS_COURSE,
    O_COS_COURSE_ERROR,
    O_ELEVATION,
    O_ELEVATION_SPEED,
    O_FLOW_SPEED,
    O_PATH_ERROR,
    O_PITCH_RATE,
    O_ROLL_RATE,
    O_RUDDER,
    O_SEABED_MARGIN,
    O_SIN_COURSE,
    O_SIN_COURSE_ERROR,
    O_SPEED_RATIO,
    O_SURFACE_MARGIN,
    O_TENSION_RATIO,
    O_TETHER_TWIST,
    O_YAW_RATE,
    OBS_HIGH,
    OBS_LOW,
)
from kite_env.envs.sensors import (
    N_ALPHA,
    N_AZIMUTH,
    N_AZIMUTH_SPEED,
    N_BETA,
    N_COURSE,
    N_ELEVATION,
    N_ELEVATION_SPEED,
    N_SPEED,
    N_TENSION,
    noise,
    update_estimates,
)
from kite_env.flow.tidal_flow import F_WATER_DEPTH, mean_flow_t
from kite_env.frames import rotation_t, sphere_coordinates_t, sphere_rates_t, wrap_angle
from kite_env.hydro.surface import ENVELOPE_TOLERANCE
from kite_env.plant.kernel import actuated_step_at, rhs
from kite_env.plant.layout import (
    A_ALPHA,
    A_APPARENT_SPEED,
    A_BETA,
    A_ELECTRICAL_POWER,
    A_ENVELOPE_CLAMPED,
    A_RUDDER_INPUT,
    A_SHAFT_POWER,
    A_TENSION,
    A_TURBINE_THRUST,
    P_RUDDER_MAX_DEFLECTION,
    P_RUDDER_MAX_RATE,
    P_TETHER_BREAKING_LOAD,
    STATE_SIZE,
    W_K1,
    W_RHS_SCRATCH,
    X_POSITION,
    X_QUATERNION,
    X_RATES,
    X_VELOCITY,
    rk4_work_size,
)

MIN_REFERENCE_SPEED = 0.1      # m/s: flow speed floor of the speed ratios (slack water)
PATH_WINDOW = 0.8              # rad of path parameter searched around the last closest point



def step_work_size(n_terms: int) -> int:
    """Floats of one kite's work array for the env step with a response surface of ``n_terms``
    terms: the plant's RK4 work (:func:`kite_env.plant.layout.rk4_work_size`), then the state before
    the step (``STATE_SIZE``, restored if the step ends non-finite)."""
    return rk4_work_size(n_terms) + STATE_SIZE


@njit(**JIT)
def add_sensor_noise(ks, ep, obs, course):
    """The realistic sensors' white noise on the observation's measured entries (angles, speeds,
    tension); the rates, the rudder, the depth margins (pressure and echo sounder) and the twist
    are measured well enough to go without."""
    sa, ss = ep[E_ANGLE_NOISE], ep[E_SPEED_NOISE]
    obs[O_AZIMUTH] = wrap_angle(obs[O_AZIMUTH] + sa * noise(ks, N_AZIMUTH))
    obs[O_ELEVATION] += sa * noise(ks, N_ELEVATION)
    course_measured = course + sa * noise(ks, N_COURSE)
    obs[O_SIN_COURSE] = math.sin(course_measured)
    obs[O_COS_COURSE] = math.cos(course_measured)
    obs[O_ALPHA] += sa * noise(ks, N_ALPHA)
    obs[O_BETA] += sa * noise(ks, N_BETA)
    obs[O_AZIMUTH_SPEED] *= 1.0 + ss * noise(ks, N_AZIMUTH_SPEED)
    obs[O_ELEVATION_SPEED] *= 1.0 + ss * noise(ks, N_ELEVATION_SPEED)
    obs[O_SPEED_RATIO] *= 1.0 + ss * noise(ks, N_SPEED)
    obs[O_TENSION_RATIO] *= 1.0 + ep[E_TENSION_NOISE] * noise(ks, N_TENSION)


@njit(**JIT)
def observe(ks, aux, prm, row, site, ep, obs, info, just_reset):
    """Write the observation and info of one kite; returns (depth, height, reference speed, path
    distance, course error). ``just_reset``: the kite starts an episode (no twist yet; the closest
    point on the path is searched over the whole path; the realistic sensors' estimates start).
    The reference speed (the mean flow, for the stall) and the info are the model's own; with the
    realistic sensors the observation measures against the estimated flow direction and speed
    (:mod:`kite_env.envs.sensors`), and so does the reference path (the eight flown where the kite
    believes the flow to be)."""
    x = ks[KS_STATE:KS_STATE + STATE_SIZE]
    t = ks[KS_TIME]
    site_v, site_t, site_h = site
    u, v, w = x[X_VELOCITY], x[X_VELOCITY + 1], x[X_VELOCITY + 2]
    pn, pe, pd = x[X_POSITION], x[X_POSITION + 1], x[X_POSITION + 2]
    m = mean_flow_t(t, pd, row, site_v, site_t, site_h)
    fc, fs, flow_speed = m[9], m[10], m[6]
    v_ref = max(flow_speed, MIN_REFERENCE_SPEED)
    realistic = ep[E_SENSORS_REALISTIC] == 1.0
    if realistic:
        ec, es, flow_speed_observed = update_estimates(ks, aux, ep, just_reset)
    else:
        ec, es, flow_speed_observed = fc, fs, flow_speed
    v_ref_observed = max(flow_speed_observed, MIN_REFERENCE_SPEED)
    q = X_QUATERNION
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_t(x[q], x[q + 1], x[q + 2], x[q + 3])
    vx = r00 * u + r01 * v + r02 * w
    vy = r10 * u + r11 * v + r12 * w
    vz = r20 * u + r21 * v + r22 * w
    # elevation, the rates along the sphere and the course do not depend on the azimuth's origin:
    # only the azimuth moves with the estimated flow direction
    az, el, radius = sphere_coordinates_t(pn, pe, pd, ec, es)
    az_rate, el_rate, course = sphere_rates_t(pn, pe, pd, vx, vy, vz, ec, es)
    water = row[F_WATER_DEPTH]
    depth = pd + water
    height = -pd
    obs[O_AZIMUTH] = az
    obs[O_ELEVATION] = el
    obs[O_AZIMUTH_SPEED] = az_rate * radius * math.cos(el) / v_ref_observed
    obs[O_ELEVATION_SPEED] = el_rate * radius / v_ref_observed
    obs[O_SIN_COURSE] = math.sin(course)
    obs[O_COS_COURSE] = math.cos(course)
    obs[O_SPEED_RATIO] = aux[A_APPARENT_SPEED] / v_ref_observed
    obs[O_ALPHA] = aux[A_ALPHA]
    obs[O_BETA] = aux[A_BETA]
    obs[O_ROLL_RATE] = x[X_RATES]
    obs[O_PITCH_RATE] = x[X_RATES + 1]
    obs[O_YAW_RATE] = x[X_RATES + 2]
    obs[O_TENSION_RATIO] = aux[A_TENSION] / prm[P_TETHER_BREAKING_LOAD]
    obs[O_RUDDER] = ks[KS_RUDDER] / prm[P_RUDDER_MAX_DEFLECTION]
    obs[O_SURFACE_MARGIN] = (depth - ep[E_SURFACE_LIMIT]) / water
    obs[O_SEABED_MARGIN] = (height - ep[E_SEABED_LIMIT]) / water
    obs[O_FLOW_SPEED] = flow_speed_observed
    if realistic:
        add_sensor_noise(ks, ep, obs, course)
    # the tether twists with the net turning of the kite: figure eights unwind it, loops wind it up.
    # It ends episodes, so it is the model's own: the course against the true flow direction (the
    # same angle, but not the same bits, as against the estimate)
    course_model = sphere_rates_t(pn, pe, pd, vx, vy, vz, fc, fs)[2] if realistic else course
    if just_reset:
        ks[KS_TETHER_TWIST] = 0.0
    else:
        ks[KS_TETHER_TWIST] += wrap_angle(course_model - ks[KS_COURSE])
    ks[KS_COURSE] = course_model
    obs[O_TETHER_TWIST] = ks[KS_TETHER_TWIST] / (2.0 * math.pi)
    dist = 0.0
    course_err = 0.0
    if ep[E_TASK_IS_TRACK] == 1.0 or ep[E_OBSERVE_PATH] == 1.0:
        window = math.pi if just_reset else PATH_WINDOW
        s, dist, forward = closest_point_t(az, el, ks[KS_PATH], ks[KS_PATH + 1], ks[KS_PATH + 2],
                                           ks[KS_PATH + 3], ks[KS_PATH_PARAMETER], window)
        # the reference eight is flown against its parameter: down through the centre, up-loops at the
        # ends, away from the seabed (as the baseline flies it)
        path_course = forward + math.pi
        ks[KS_PATH_PARAMETER] = s
        pl, pp, _, _ = lemniscate_t(s, ks[KS_PATH], ks[KS_PATH + 1], ks[KS_PATH + 2], ks[KS_PATH + 3])
        _, to_kite = great_circle_t(pl, pp, az, el)
        side = 1.0 if math.sin(to_kite - path_course) >= 0.0 else -1.0   # + : right of the path
        course_err = wrap_angle(course - path_course)
        obs[O_PATH_ERROR] = side * dist
        obs[O_SIN_COURSE_ERROR] = math.sin(course_err)
        obs[O_COS_COURSE_ERROR] = math.cos(course_err)
    for i in range(obs.shape[0]):
        obs[i] = min(max(obs[i], OBS_LOW[i]), OBS_HIGH[i])
    info[I_T_S] = t
    info[I_POWER_W] = aux[A_ELECTRICAL_POWER]
    info[I_TENSION_N] = aux[A_TENSION]
    info[I_ALPHA] = aux[A_ALPHA]
    info[I_BETA] = aux[A_BETA]
    info[I_SPEED_M_S] = aux[A_APPARENT_SPEED]
    info[I_DEPTH_M] = depth
    info[I_HEIGHT_M] = height
    info[I_RUDDER_RAD] = ks[KS_RUDDER]
    info[I_FLOW_SPEED_M_S] = flow_speed
    info[I_FLOW_DIRECTION_DEG] = math.degrees(math.atan2(fs, fc)) % 360.0
    info[I_TETHER_TWIST_TURNS] = ks[KS_TETHER_TWIST] / (2.0 * math.pi)
    info[I_THRUST_N] = aux[A_TURBINE_THRUST]
    info[I_SHAFT_POWER_W] = aux[A_SHAFT_POWER]
    info[I_HYDRO_ENVELOPE_EXCEEDED] = aux[A_ENVELOPE_CLAMPED]
    return depth, height, v_ref, dist, course_err


@njit(**JIT)
def outside_table(aux, yaw_rate, surface):
    """Whether the hydrodynamic inputs the model cannot vouch for (alpha, beta, the yaw rate's
    ``r b / 2V``, the rudder input) lie outside the coefficient table, by the surface's tolerance.
    The apparent speed is left out: the fit holds its speed input within the table by design (the
    coefficients' weak Reynolds dependence), so a launch in a slow flow is not outside the model."""
    envelope, span = surface[2], surface[3]
    speed = max(aux[A_APPARENT_SPEED], 1e-6)
    for k in (0, 1, 3, 4):
        if k == 0:
            value = aux[A_ALPHA]
        elif k == 1:
            value = aux[A_BETA]
        elif k == 3:
            value = yaw_rate * span / (2.0 * speed)
        else:
            value = aux[A_RUDDER_INPUT]
        lo, hi = envelope[k, 0], envelope[k, 1]
        slack = ENVELOPE_TOLERANCE * (hi - lo)
        if value < lo - slack or value > hi + slack:
            return True
    return False


@njit(**JIT)
def env_step_one(action, ks, prm, surface, row, modes, site, ep, work, aux, obs, info):
    """One control period of one kite. Returns ``(reward, end_code, truncated)``."""
    n = work.shape[0]
    x_prev = work[n - STATE_SIZE:n]
    k1 = work[W_K1:W_K1 + STATE_SIZE]    # rhs at the current state: the loads' evaluation, reused as RK4's first stage
    x = ks[KS_STATE:KS_STATE + STATE_SIZE]
    for i in range(STATE_SIZE):
        x_prev[i] = x[i]
    dt = ep[E_CONTROL_PERIOD]
    t = ks[KS_TIME]
    delta0 = ks[KS_RUDDER]
    # aux holds the loads at the current state (its apparent speed sets the substeps), k1 its rhs
    delta = actuated_step_at(t, x, delta0, action * prm[P_RUDDER_MAX_DEFLECTION], dt, aux[A_APPARENT_SPEED], prm,
                             surface, row, modes, site, work, aux, True)
    end = END_NONE
    finite = True
    for i in range(STATE_SIZE):
        if not math.isfinite(x[i]):
            finite = False
    if not finite:
        for i in range(STATE_SIZE):
            x[i] = x_prev[i]
        delta = delta0
        end = END_NON_FINITE
    ks[KS_RUDDER] = delta
    ks[KS_TIME] = t + dt
    ks[KS_STEPS] += 1.0
    rhs(t + dt, x, delta, prm, surface, row, modes, site, k1, aux, True, work[W_RHS_SCRATCH:])
    depth, height, v_ref, dist, course_err = observe(ks, aux, prm, row, site, ep, obs, info, False)

    if end == END_NONE:
        stalled = abs(aux[A_ALPHA]) > ep[E_STALL_ALPHA] or aux[A_APPARENT_SPEED] < ep[E_STALL_SPEED_RATIO] * v_ref
        ks[KS_STALL_TIME] = ks[KS_STALL_TIME] + dt if stalled else 0.0
        if height < ep[E_SEABED_LIMIT]:
            end = END_SEABED
        elif depth < ep[E_SURFACE_LIMIT]:
            end = END_SURFACE
        elif aux[A_TENSION] > prm[P_TETHER_BREAKING_LOAD]:
            end = END_TETHER
        elif ks[KS_STALL_TIME] >= ep[E_STALL_TIME]:
            end = END_STALL
        elif abs(ks[KS_TETHER_TWIST]) > ep[E_MAX_TWIST]:
            end = END_TWIST

    zone = ep[E_PENALTY_ZONE_WIDTH]
    near_surface = max(0.0, 1.0 - (depth - ep[E_SURFACE_LIMIT]) / zone)
    near_seabed = max(0.0, 1.0 - (height - ep[E_SEABED_LIMIT]) / zone)
    frac = ep[E_TENSION_FRACTION]
    over = max(0.0, (aux[A_TENSION] / prm[P_TETHER_BREAKING_LOAD] - frac) / (1.0 - frac))
    rate = (delta - delta0) / (prm[P_RUDDER_MAX_RATE] * dt)
    r_power = 0.0
    r_track = 0.0
    if ep[E_TASK_IS_TRACK] == 1.0:
        sig = ep[E_TRACK_SIGMA]
        r_track = ep[E_WEIGHT_TRACK] * math.exp(-(dist / sig) ** 2) * 0.5 * (1.0 + math.cos(course_err))
    else:
        r_power = ep[E_WEIGHT_POWER] * aux[A_ELECTRICAL_POWER] / ks[KS_POWER_REFERENCE]
    info[I_REWARD_POWER] = r_power
    info[I_REWARD_TRACK] = r_track
    tension_ratio = aux[A_TENSION] / prm[P_TETHER_BREAKING_LOAD]
    info[I_REWARD_LOAD] = -ep[E_WEIGHT_LOAD] * tension_ratio * tension_ratio
    info[I_REWARD_DEPTH_MARGIN] = -ep[E_WEIGHT_DEPTH_MARGIN] * (near_surface * near_surface + near_seabed * near_seabed)
    info[I_REWARD_OVER_TENSION] = -ep[E_WEIGHT_OVER_TENSION] * over * over
    info[I_REWARD_RUDDER_RATE] = -ep[E_WEIGHT_RUDDER_RATE] * rate * rate
    outside = outside_table(aux, x[X_RATES + 2], surface)
    info[I_REWARD_ENVELOPE] = -ep[E_WEIGHT_ENVELOPE] if outside else 0.0
    # ending never pays: the penalty takes what the steps left were worth at this flow, so a crash
    # after the launch's fast start scores below flying on
    steps_left = max(ep[E_MAX_STEPS] - ks[KS_STEPS], 0.0)
    info[I_REWARD_TERMINATION] = -(ep[E_WEIGHT_TERMINATION] + ep[E_WEIGHT_TERMINATION_REMAINING] * steps_left
                                   * ks[KS_STEP_WORTH]) if end != END_NONE else 0.0
    reward = 0.0
    for k in range(I_REWARDS_START, I_REWARDS_END):
        reward += info[k]
    truncated = ks[KS_STEPS] >= ep[E_MAX_STEPS]
    return reward, end, truncated


@njit(**JIT)
def env_step_single(action, ks, prm, surface, row, modes, site, ep, work, aux, obs, info):
    """The single env's entry point: one kite, few arguments (each costs at the call)."""
    return env_step_one(action, ks, prm, surface, row, modes, site, ep, work, aux, obs, info)


@njit(**JIT)
def _step_kite(i, actions, kites, prm, surface, rows, modes, site, ep, work, aux, obs,
               info, rewards, ends, truncs):
    """Kite ``i`` of a batch: :func:`env_step_one` with its results written to the batch arrays."""
    rewards[i], ends[i], truncs[i] = env_step_one(actions[i], kites[i], prm, surface, rows[i],
                                                  modes[i], site, ep, work[i], aux[i], obs[i], info[i])


@njit(**JIT)
def first_non_finite(actions):
    """The index of the first non-finite command, or -1: checked before any kite moves."""
    for i in range(actions.shape[0]):
        if not math.isfinite(actions[i]):
            return i
    return -1


@njit(**JIT)
def env_step_serial(actions, kites, prm, surface, rows, modes, site, ep, work, aux, obs,
                    info, rewards, ends, truncs):
    """Every kite of a batch one control period on this thread. Returns how many kites' episodes
    ended (terminated or truncated), or ``-1 - i`` for a non-finite command of kite ``i``, when no
    kite has moved."""
    bad = first_non_finite(actions)
    if bad >= 0:
        return -1 - bad
    for i in range(kites.shape[0]):
        _step_kite(i, actions, kites, prm, surface, rows, modes, site, ep, work, aux, obs,
                   info, rewards, ends, truncs)
    return _ended(ends, truncs)


@njit(**JIT_PARALLEL)
def env_step_parallel(actions, kites, prm, surface, rows, modes, site, ep, work, aux, obs,
                      info, rewards, ends, truncs):
    """The same loop as :func:`env_step_serial` over threads (numba needs a function of its own)."""
    bad = first_non_finite(actions)
    if bad >= 0:
        return -1 - bad
    for i in prange(kites.shape[0]):
        _step_kite(i, actions, kites, prm, surface, rows, modes, site, ep, work, aux, obs,
                   info, rewards, ends, truncs)
    return _ended(ends, truncs)


@njit(**JIT)
def _ended(ends, truncs):
    """How many kites' episodes ended in the step: what the env's Python needs to know to skip
    the resets and the end reasons when none did."""
    count = 0
    for i in range(ends.shape[0]):
        if ends[i] != END_NONE or truncs[i]:
            count += 1
    return count


@njit(**JIT)
def env_observe_one(ks, prm, surface, row, modes, site, ep, work, aux, obs, info):
    """Loads, observation and info of a kite just reset."""
    x = ks[KS_STATE:KS_STATE + STATE_SIZE]
    rhs(ks[KS_TIME], x, ks[KS_RUDDER], prm, surface, row, modes, site, work[W_K1:W_K1 + STATE_SIZE], aux, True,
        work[W_RHS_SCRATCH:])
    observe(ks, aux, prm, row, site, ep, obs, info, True)


