"""The environment's compiled step: actuator, plant, observation, reward and episode end, for N
kites in one call. The single env is this kernel at N = 1 (serial entry point); the vector env
calls the parallel entry point. Layouts of the per-kite state (``KS_*``), the env parameters
(``E_*``) and the observation (``O_*``) are defined here once.
"""

from __future__ import annotations

import math

from numba import njit, prange

from kite_env.envs.figure_eight import closest_point_t, great_circle_t, lemniscate_t
from kite_env.flow.tidal_flow import F_DEPTH, mean_flow_t
from kite_env.frames import rotation_t, sphere_coordinates_t, sphere_rates_t
from kite_env.plant import kernel as _core
from kite_env.plant.kernel import A_ALPHA, A_BETA, A_CLAMPED, A_POWER, A_SPEED, A_TENSION, P_ACT_MAX, P_ACT_RATE

_JIT = {"cache": True, "nogil": True}      # no fastmath: see _core._JIT

# per-kite state
KS_X = 0              # 13, the plant state
KS_DELTA = 13         # rudder deflection, rad
KS_T = 14             # time, s
KS_STEP = 15          # steps taken this episode
KS_STALL = 16         # time spent stalled, s
KS_PATH_S = 17        # last path parameter (track task)
KS_PATH = 18          # 4: the kite's reference figure eight, azimuth and elevation of its centre, a, b (rad)
KS_COURSE = 22        # the course at the last step, rad
KS_TWIST = 23         # the tether's accumulated twist: the net turning of the course, rad
KS_POWER_REF = 24     # W, the power that earns w_power per step (rated power, or the episode's Loyd limit)
KS_SIZE = 25

# env parameters
E_DT, E_MAX_STEPS = 0, 2
E_SURFACE, E_SEABED, E_ZONE = 3, 4, 5
E_STALL_ALPHA, E_STALL_SPEED, E_STALL_TIME = 6, 7, 8
E_TENSION_FRAC = 9
E_W_POWER, E_W_DEPTH, E_W_TENSION, E_W_RATE, E_W_TERMINAL, E_W_TRACK = 10, 11, 12, 13, 14, 15
E_TASK = 16           # 0 power, 1 track
E_TRACK_SIGMA = 17
E_MAX_TWIST = 18      # rad of accumulated twist that ends the episode
E_W_ENVELOPE = 19     # penalty per step with the response surface's inputs clamped
E_OBS_PATH = 20       # 1: the path features (signed distance, course error) observed in the task power too
E_SIZE = 21

# observation
O_AZIMUTH, O_ELEVATION, O_AZ_SPEED, O_EL_SPEED = 0, 1, 2, 3
O_SIN_COURSE, O_COS_COURSE, O_SPEED_RATIO = 4, 5, 6
O_ALPHA, O_BETA, O_P, O_Q, O_R = 7, 8, 9, 10, 11
O_TENSION, O_RUDDER, O_SURFACE_MARGIN, O_SEABED_MARGIN, O_FLOW_SPEED, O_TWIST = 12, 13, 14, 15, 16, 17
O_POWER_SIZE = 18
O_PATH_ERROR, O_SIN_COURSE_ERROR, O_COS_COURSE_ERROR = 18, 19, 20
O_TRACK_SIZE = 21
# bounds of each entry: exact where the quantity is bounded, otherwise wide physical limits to
# which the observation is clipped (a kite beyond them is far outside its flight envelope)
_PI = math.pi
OBS_LOW = (-_PI, -0.5 * _PI, -100.0, -100.0, -1.0, -1.0, 0.0, -_PI, -0.5 * _PI, -10.0, -10.0, -10.0, 0.0, -1.0,
           -2.0, -2.0, 0.0, -10.0, -_PI, -1.0, -1.0)
OBS_HIGH = (_PI, 0.5 * _PI, 100.0, 100.0, 1.0, 1.0, 100.0, _PI, 0.5 * _PI, 10.0, 10.0, 10.0, 10.0, 1.0,
            2.0, 2.0, 10.0, 10.0, _PI, 1.0, 1.0)

# info written by the kernel, one row per kite, in this order
INFO_KEYS = ("t_s", "power_w", "tension_n", "alpha", "beta", "speed_m_s", "depth_m", "height_m", "rudder_rad",
             "flow_speed_m_s", "flow_direction_deg", "tether_twist_turns", "thrust_n", "shaft_power_w")
I_CLAMPED = len(INFO_KEYS)     # the hydrodynamic envelope flag, kept as a float in the buffer
# the reward's terms, written by the step (zero at a reset): they sum to the reward; penalties are <= 0
REWARD_TERMS = ("power", "track", "depth_margin", "over_tension", "rudder_rate", "envelope", "termination")
REWARD_KEYS = tuple(f"reward_{term}" for term in REWARD_TERMS)
I_REWARD = I_CLAMPED + 1
(I_R_POWER, I_R_TRACK, I_R_DEPTH, I_R_TENSION, I_R_RATE, I_R_ENVELOPE,
 I_R_TERMINATION) = range(I_REWARD, I_REWARD + len(REWARD_TERMS))
I_POWER_REF = I_REWARD + len(REWARD_TERMS)     # the kite's KS_POWER_REF, written at the reset
I_SIZE = I_POWER_REF + 1

# episode end
END_NONE, END_SEABED, END_SURFACE, END_TETHER, END_NON_FINITE, END_STALL, END_TWIST = 0, 1, 2, 3, 4, 5, 6
END_REASONS = ("", "seabed", "surface", "tether_break", "non_finite", "stall", "tether_twist")
TRUNCATION_REASON = "time_limit"

MIN_REFERENCE_SPEED = 0.1      # m/s: flow speed floor of the speed ratios (slack water)
PATH_WINDOW = 0.8              # rad of path parameter searched around the last closest point

# scratch after the plant's work area: the previous state (13)
SCRATCH = 13


def work_size(n_terms: int) -> int:
    return _core.work_size(n_terms) + SCRATCH


@njit(**_JIT)
def observe(ks, aux, prm, row, sv, st, sh, ep, obs, info, just_reset):
    """Write the observation and info of one kite; returns (depth, height, reference speed, path
    distance, course error). ``just_reset``: the kite starts an episode (no twist yet; the closest
    point on the path is searched over the whole path)."""
    x = ks[KS_X:KS_X + 13]
    t = ks[KS_T]
    m = mean_flow_t(t, x[5], row, sv, st, sh)
    fc, fs, flow_speed = m[9], m[10], m[6]
    v_ref = max(flow_speed, MIN_REFERENCE_SPEED)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_t(x[9], x[10], x[11], x[12])
    vx = r00 * x[0] + r01 * x[1] + r02 * x[2]
    vy = r10 * x[0] + r11 * x[1] + r12 * x[2]
    vz = r20 * x[0] + r21 * x[1] + r22 * x[2]
    az, el, radius = sphere_coordinates_t(x[3], x[4], x[5], fc, fs)
    az_rate, el_rate, course = sphere_rates_t(x[3], x[4], x[5], vx, vy, vz, fc, fs)
    water = row[F_DEPTH]
    depth = x[5] + water
    height = -x[5]
    obs[O_AZIMUTH] = az
    obs[O_ELEVATION] = el
    obs[O_AZ_SPEED] = az_rate * radius * math.cos(el) / v_ref
    obs[O_EL_SPEED] = el_rate * radius / v_ref
    obs[O_SIN_COURSE] = math.sin(course)
    obs[O_COS_COURSE] = math.cos(course)
    obs[O_SPEED_RATIO] = aux[A_SPEED] / v_ref
    obs[O_ALPHA] = aux[A_ALPHA]
    obs[O_BETA] = aux[A_BETA]
    obs[O_P] = x[6]
    obs[O_Q] = x[7]
    obs[O_R] = x[8]
    obs[O_TENSION] = aux[A_TENSION] / prm[_core.P_TBREAK]
    obs[O_RUDDER] = ks[KS_DELTA] / prm[P_ACT_MAX]
    obs[O_SURFACE_MARGIN] = (depth - ep[E_SURFACE]) / water
    obs[O_SEABED_MARGIN] = (height - ep[E_SEABED]) / water
    obs[O_FLOW_SPEED] = flow_speed
    # the tether twists with the net turning of the kite: figure eights unwind it, loops wind it up
    if just_reset:
        ks[KS_TWIST] = 0.0
    else:
        ks[KS_TWIST] += math.atan2(math.sin(course - ks[KS_COURSE]), math.cos(course - ks[KS_COURSE]))
    ks[KS_COURSE] = course
    obs[O_TWIST] = ks[KS_TWIST] / (2.0 * _PI)
    dist = 0.0
    course_err = 0.0
    if ep[E_TASK] == 1.0 or ep[E_OBS_PATH] == 1.0:
        window = math.pi if just_reset else PATH_WINDOW
        s, dist, forward = closest_point_t(az, el, ks[KS_PATH], ks[KS_PATH + 1], ks[KS_PATH + 2],
                                           ks[KS_PATH + 3], ks[KS_PATH_S], window)
        # the reference eight is flown against its parameter: down through the centre, up-loops at the
        # ends, away from the seabed (as the baseline flies it)
        path_course = forward + _PI
        ks[KS_PATH_S] = s
        pl, pp, _, _ = lemniscate_t(s, ks[KS_PATH], ks[KS_PATH + 1], ks[KS_PATH + 2], ks[KS_PATH + 3])
        _, to_kite = great_circle_t(pl, pp, az, el)
        side = 1.0 if math.sin(to_kite - path_course) >= 0.0 else -1.0   # + : right of the path
        course_err = math.atan2(math.sin(course - path_course), math.cos(course - path_course))
        obs[O_PATH_ERROR] = side * dist
        obs[O_SIN_COURSE_ERROR] = math.sin(course_err)
        obs[O_COS_COURSE_ERROR] = math.cos(course_err)
    for i in range(obs.shape[0]):
        obs[i] = min(max(obs[i], OBS_LOW[i]), OBS_HIGH[i])
    info[0] = t
    info[1] = aux[A_POWER]
    info[2] = aux[A_TENSION]
    info[3] = aux[A_ALPHA]
    info[4] = aux[A_BETA]
    info[5] = aux[A_SPEED]
    info[6] = depth
    info[7] = height
    info[8] = ks[KS_DELTA]
    info[9] = flow_speed
    info[10] = math.degrees(math.atan2(fs, fc)) % 360.0
    info[11] = ks[KS_TWIST] / (2.0 * _PI)
    info[12] = aux[_core.A_THRUST]
    info[13] = aux[_core.A_POWER_SHAFT]
    info[I_CLAMPED] = aux[A_CLAMPED]
    return depth, height, v_ref, dist, course_err


@njit(**_JIT)
def env_step_one(action, ks, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, ep, work, aux, obs, info):
    """One control period of one kite. Returns ``(reward, end_code, truncated)``."""
    n = work.shape[0]
    x_prev = work[n - SCRATCH:n - SCRATCH + 13]
    k1 = work[0:13]              # rhs at the current state: the loads' evaluation, reused as RK4's first stage
    x = ks[KS_X:KS_X + 13]
    for i in range(13):
        x_prev[i] = x[i]
    dt = ep[E_DT]
    t = ks[KS_T]
    delta0 = ks[KS_DELTA]
    # aux holds the loads at the current state (its apparent speed sets the substeps), work[0:13] its rhs
    delta = _core.actuated_step_at(t, x, delta0, action * prm[P_ACT_MAX], dt, aux[A_SPEED], prm, hcoef, hshape,
                                   henv, hspan, row, modes, sv, st, sh, work, aux, True)
    end = END_NONE
    finite = True
    for i in range(13):
        if not math.isfinite(x[i]):
            finite = False
    if not finite:
        for i in range(13):
            x[i] = x_prev[i]
        delta = delta0
        end = END_NON_FINITE
    ks[KS_DELTA] = delta
    ks[KS_T] = t + dt
    ks[KS_STEP] += 1.0
    _core.rhs(t + dt, x, delta, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, k1, aux, True,
              work[_core.W_RK4:])
    depth, height, v_ref, dist, course_err = observe(ks, aux, prm, row, sv, st, sh, ep, obs, info, False)

    if end == END_NONE:
        stalled = abs(aux[A_ALPHA]) > ep[E_STALL_ALPHA] or aux[A_SPEED] < ep[E_STALL_SPEED] * v_ref
        ks[KS_STALL] = ks[KS_STALL] + dt if stalled else 0.0
        if height < ep[E_SEABED]:
            end = END_SEABED
        elif depth < ep[E_SURFACE]:
            end = END_SURFACE
        elif aux[A_TENSION] > prm[_core.P_TBREAK]:
            end = END_TETHER
        elif ks[KS_STALL] >= ep[E_STALL_TIME]:
            end = END_STALL
        elif abs(ks[KS_TWIST]) > ep[E_MAX_TWIST]:
            end = END_TWIST

    zone = ep[E_ZONE]
    near_surface = max(0.0, 1.0 - (depth - ep[E_SURFACE]) / zone)
    near_seabed = max(0.0, 1.0 - (height - ep[E_SEABED]) / zone)
    frac = ep[E_TENSION_FRAC]
    over = max(0.0, (aux[A_TENSION] / prm[_core.P_TBREAK] - frac) / (1.0 - frac))
    rate = (delta - delta0) / (prm[P_ACT_RATE] * dt)
    r_power = 0.0
    r_track = 0.0
    if ep[E_TASK] == 1.0:
        sig = ep[E_TRACK_SIGMA]
        r_track = ep[E_W_TRACK] * math.exp(-(dist / sig) ** 2) * 0.5 * (1.0 + math.cos(course_err))
    else:
        r_power = ep[E_W_POWER] * aux[A_POWER] / ks[KS_POWER_REF]
    info[I_R_POWER] = r_power
    info[I_R_TRACK] = r_track
    info[I_R_DEPTH] = -ep[E_W_DEPTH] * (near_surface * near_surface + near_seabed * near_seabed)
    info[I_R_TENSION] = -ep[E_W_TENSION] * over * over
    info[I_R_RATE] = -ep[E_W_RATE] * rate * rate
    info[I_R_ENVELOPE] = -ep[E_W_ENVELOPE] * aux[A_CLAMPED]
    info[I_R_TERMINATION] = -ep[E_W_TERMINAL] if end != END_NONE else 0.0
    reward = 0.0
    for k in range(I_REWARD, I_POWER_REF):
        reward += info[k]
    truncated = ks[KS_STEP] >= ep[E_MAX_STEPS]
    return reward, end, truncated


@njit(**_JIT)
def env_step_single(action, ks, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, ep, work, aux, obs, info):
    """The single env's entry point: one kite, few arguments (each costs at the call)."""
    return env_step_one(action, ks, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, ep, work, aux, obs, info)


@njit(**_JIT)
def _step_kite(i, actions, kites, prm, hcoef, hshape, henv, hspan, rows, modes, sv, st, sh, ep, work, aux, obs,
               info, rewards, ends, truncs):
    """Kite ``i`` of a batch: :func:`env_step_one` with its results written to the batch arrays."""
    rewards[i], ends[i], truncs[i] = env_step_one(actions[i], kites[i], prm, hcoef, hshape, henv, hspan, rows[i],
                                                  modes[i], sv, st, sh, ep, work[i], aux[i], obs[i], info[i])


@njit(**_JIT)
def env_step_serial(actions, kites, prm, hcoef, hshape, henv, hspan, rows, modes, sv, st, sh, ep, work, aux, obs,
                    info, rewards, ends, truncs):
    for i in range(kites.shape[0]):
        _step_kite(i, actions, kites, prm, hcoef, hshape, henv, hspan, rows, modes, sv, st, sh, ep, work, aux, obs,
                   info, rewards, ends, truncs)


@njit(cache=True, nogil=True, parallel=True)
def env_step_parallel(actions, kites, prm, hcoef, hshape, henv, hspan, rows, modes, sv, st, sh, ep, work, aux, obs,
                      info, rewards, ends, truncs):
    """The same loop as :func:`env_step_serial` over threads (numba needs a function of its own)."""
    for i in prange(kites.shape[0]):
        _step_kite(i, actions, kites, prm, hcoef, hshape, henv, hspan, rows, modes, sv, st, sh, ep, work, aux, obs,
                   info, rewards, ends, truncs)


@njit(**_JIT)
def env_observe_one(ks, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, ep, work, aux, obs, info):
    """Loads, observation and info of a kite just reset."""
    x = ks[KS_X:KS_X + 13]
    _core.rhs(ks[KS_T], x, ks[KS_DELTA], prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, work[0:13],
              aux, True, work[_core.W_RK4:])
    observe(ks, aux, prm, row, sv, st, sh, ep, obs, info, True)


