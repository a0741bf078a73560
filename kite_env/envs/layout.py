"""The layouts of the environment's flat vectors, shared by the compiled step
(:mod:`kite_env.envs.step_kernel`, whose ``@njit`` kernels compile the offsets in as constants)
and the Python env layers: the per-kite state (``KS_*``), the episode parameters (``E_*``), the
observation (``O_*``) and the info row (``I_*``), and the episode-end codes
(:doc:`/environment` and the env's docstring describe what each entry means to a policy).
"""

from __future__ import annotations

import math

from kite_env._numba.layout import Layout
from kite_env.plant.layout import STATE_SIZE

# --- one kite's state in the env ---------------------------------------------------------------
KITE_STATE = Layout(
    ("state", STATE_SIZE, "the plant state (kite_env.plant.layout.STATE)"),
    ("rudder", 1, "rudder deflection, rad"),
    ("time", 1, "s"),
    ("steps", 1, "steps taken this episode"),
    ("stall_time", 1, "time spent stalled, s"),
    ("path_parameter", 1, "the last closest point's parameter on the reference path (task track)"),
    ("path", 4, "the kite's reference figure eight: azimuth and elevation of its centre, a, b, rad"),
    ("course", 1, "the course at the last step, rad"),
    ("tether_twist", 1, "the tether's accumulated twist: the net turning of the course, rad"),
    ("power_reference", 1, "the power that earns reward.power per step (rated, or the episode's Loyd limit), W"),
    ("step_worth", 1, "what a step of flight is worth at the episode's flow: the termination penalty per step left"),
    ("direction_estimate", 2, "the measured horizontal flow low-passed for its direction, north, east, m/s"),
    ("flow_estimate", 2, "the measured horizontal flow low-passed for its speed, north, east, m/s"),
    ("noise_seed", 1, "the seed of the episode's sensor noise, drawn by the env's generator (sensors realistic)"),
)
KS_STATE = KITE_STATE["state"]
KS_RUDDER = KITE_STATE["rudder"]
KS_TIME = KITE_STATE["time"]
KS_STEPS = KITE_STATE["steps"]
KS_STALL_TIME = KITE_STATE["stall_time"]
KS_PATH_PARAMETER = KITE_STATE["path_parameter"]
KS_PATH = KITE_STATE["path"]
KS_COURSE = KITE_STATE["course"]
KS_TETHER_TWIST = KITE_STATE["tether_twist"]
KS_POWER_REFERENCE = KITE_STATE["power_reference"]
KS_STEP_WORTH = KITE_STATE["step_worth"]
KS_DIRECTION_ESTIMATE = KITE_STATE["direction_estimate"]
KS_FLOW_ESTIMATE = KITE_STATE["flow_estimate"]
KS_NOISE_SEED = KITE_STATE["noise_seed"]
KS_SIZE = KITE_STATE.size
KITE_STATE.check_bound(globals(), "KS_")
KS_PLANT_STATE = KITE_STATE.slice("state")      # the plant state's entries, for the Python side

# --- the episode's parameters (one vector per batch) -------------------------------------------
EPISODE = Layout(
    ("control_period", 1, "s, one env step"),
    ("max_steps", 1, "steps of an episode (truncation)"),
    ("surface_limit", 1, "least depth below the surface, m"),
    ("seabed_limit", 1, "least height above the seabed, m"),
    ("penalty_zone_width", 1, "width of the penalised zone inside each depth limit, m (limits.margin_m)"),
    ("stall_alpha", 1, "|alpha| beyond which the kite is stalled, rad"),
    ("stall_speed_ratio", 1, "apparent / flow speed below which the kite is stalled"),
    ("stall_time", 1, "stalled this long ends the episode, s"),
    ("tension_fraction", 1, "of the breaking load above which tension is penalised"),
    ("weight_power", 1, "reward.power"),
    ("weight_depth_margin", 1, "reward.depth_margin"),
    ("weight_over_tension", 1, "reward.over_tension"),
    ("weight_rudder_rate", 1, "reward.rudder_rate"),
    ("weight_termination", 1, "reward.termination"),
    ("weight_track", 1, "reward.track"),
    ("task_is_track", 1, "0: task power, 1: task track"),
    ("track_sigma", 1, "width of the track reward's Gaussian in path distance, rad"),
    ("max_twist", 1, "accumulated tether twist that ends the episode, rad"),
    ("weight_envelope", 1, "reward.envelope: penalty per step with the surface's inputs clamped"),
    ("observe_path", 1, "1: the path features (signed distance, course error) observed in task power too"),
    ("weight_load", 1, "reward.load"),
    ("weight_termination_remaining", 1, "reward.termination_remaining"),
    ("sensors_realistic", 1, "0: observation.sensors ideal, 1: realistic"),
    ("angle_noise", 1, "observation.angle_noise_deg, rad"),
    ("speed_noise", 1, "observation.speed_noise, of the value"),
    ("tension_noise", 1, "observation.tension_noise, of the value"),
    ("flow_noise", 1, "observation.flow_noise_m_s, m/s"),
    ("flow_time", 1, "observation.flow_time_s, s"),
    ("direction_time", 1, "observation.direction_time_s, s"),
    ("direction_bias", 1, "observation.direction_bias_deg, rad: the heading reference's misalignment"),
)
E_CONTROL_PERIOD = EPISODE["control_period"]
E_MAX_STEPS = EPISODE["max_steps"]
E_SURFACE_LIMIT = EPISODE["surface_limit"]
E_SEABED_LIMIT = EPISODE["seabed_limit"]
E_PENALTY_ZONE_WIDTH = EPISODE["penalty_zone_width"]
E_STALL_ALPHA = EPISODE["stall_alpha"]
E_STALL_SPEED_RATIO = EPISODE["stall_speed_ratio"]
E_STALL_TIME = EPISODE["stall_time"]
E_TENSION_FRACTION = EPISODE["tension_fraction"]
E_WEIGHT_POWER = EPISODE["weight_power"]
E_WEIGHT_DEPTH_MARGIN = EPISODE["weight_depth_margin"]
E_WEIGHT_OVER_TENSION = EPISODE["weight_over_tension"]
E_WEIGHT_RUDDER_RATE = EPISODE["weight_rudder_rate"]
E_WEIGHT_TERMINATION = EPISODE["weight_termination"]
E_WEIGHT_TRACK = EPISODE["weight_track"]
E_TASK_IS_TRACK = EPISODE["task_is_track"]
E_TRACK_SIGMA = EPISODE["track_sigma"]
E_MAX_TWIST = EPISODE["max_twist"]
E_WEIGHT_ENVELOPE = EPISODE["weight_envelope"]
E_OBSERVE_PATH = EPISODE["observe_path"]
E_WEIGHT_LOAD = EPISODE["weight_load"]
E_WEIGHT_TERMINATION_REMAINING = EPISODE["weight_termination_remaining"]
E_SENSORS_REALISTIC = EPISODE["sensors_realistic"]
E_ANGLE_NOISE = EPISODE["angle_noise"]
E_SPEED_NOISE = EPISODE["speed_noise"]
E_TENSION_NOISE = EPISODE["tension_noise"]
E_FLOW_NOISE = EPISODE["flow_noise"]
E_FLOW_TIME = EPISODE["flow_time"]
E_DIRECTION_TIME = EPISODE["direction_time"]
E_DIRECTION_BIAS = EPISODE["direction_bias"]
E_SIZE = EPISODE.size
EPISODE.check_bound(globals(), "E_")

# --- the observation ---------------------------------------------------------------------------
# (name, size, meaning) and the bounds of each entry: exact where the quantity is bounded, otherwise
# wide physical limits to which the observation is clipped (a kite beyond them is far outside its
# flight envelope). Task power observes the entries up to the path features, task track all.
_PI = math.pi
_OBSERVATION = (
    # name, size, meaning, low, high
    ("azimuth", 1, "on the tether sphere from downstream, rad", -_PI, _PI),
    ("elevation", 1, "above the seabed plane, rad", -0.5 * _PI, 0.5 * _PI),
    ("azimuth_speed", 1, "speed along azimuth / reference flow speed", -100.0, 100.0),
    ("elevation_speed", 1, "speed along elevation / reference flow speed", -100.0, 100.0),
    ("sin_course", 1, "course on the sphere, 0 up, pi/2 right", -1.0, 1.0),
    ("cos_course", 1, "", -1.0, 1.0),
    ("speed_ratio", 1, "apparent / reference flow speed", 0.0, 100.0),
    ("alpha", 1, "angle of attack, rad", -_PI, _PI),
    ("beta", 1, "sideslip, rad", -0.5 * _PI, 0.5 * _PI),
    ("roll_rate", 1, "p, rad/s", -10.0, 10.0),
    ("pitch_rate", 1, "q, rad/s", -10.0, 10.0),
    ("yaw_rate", 1, "r, rad/s", -10.0, 10.0),
    ("tension_ratio", 1, "tension / breaking load", 0.0, 10.0),
    ("rudder", 1, "deflection / max deflection", -1.0, 1.0),
    ("surface_margin", 1, "(depth - surface limit) / water depth", -2.0, 2.0),
    ("seabed_margin", 1, "(height - seabed limit) / water depth", -2.0, 2.0),
    ("flow_speed", 1, "mean flow speed at the kite (sensors realistic: its estimate), m/s", 0.0, 10.0),
    ("tether_twist", 1, "accumulated twist, turns", -10.0, 10.0),
    ("path_error", 1, "signed distance from the reference path, rad (+: right of it)", -_PI, _PI),
    ("sin_course_error", 1, "course minus the path's course", -1.0, 1.0),
    ("cos_course_error", 1, "", -1.0, 1.0),
)
OBSERVATION = Layout(*(entry[:3] for entry in _OBSERVATION))
OBS_LOW = tuple(entry[3] for entry in _OBSERVATION)
OBS_HIGH = tuple(entry[4] for entry in _OBSERVATION)
O_AZIMUTH = OBSERVATION["azimuth"]
O_ELEVATION = OBSERVATION["elevation"]
O_AZIMUTH_SPEED = OBSERVATION["azimuth_speed"]
O_ELEVATION_SPEED = OBSERVATION["elevation_speed"]
O_SIN_COURSE = OBSERVATION["sin_course"]
O_COS_COURSE = OBSERVATION["cos_course"]
O_SPEED_RATIO = OBSERVATION["speed_ratio"]
O_ALPHA = OBSERVATION["alpha"]
O_BETA = OBSERVATION["beta"]
O_ROLL_RATE = OBSERVATION["roll_rate"]
O_PITCH_RATE = OBSERVATION["pitch_rate"]
O_YAW_RATE = OBSERVATION["yaw_rate"]
O_TENSION_RATIO = OBSERVATION["tension_ratio"]
O_RUDDER = OBSERVATION["rudder"]
O_SURFACE_MARGIN = OBSERVATION["surface_margin"]
O_SEABED_MARGIN = OBSERVATION["seabed_margin"]
O_FLOW_SPEED = OBSERVATION["flow_speed"]
O_TETHER_TWIST = OBSERVATION["tether_twist"]
O_PATH_ERROR = OBSERVATION["path_error"]
O_SIN_COURSE_ERROR = OBSERVATION["sin_course_error"]
O_COS_COURSE_ERROR = OBSERVATION["cos_course_error"]
OBSERVATION.check_bound(globals(), "O_")
O_POWER_SIZE = O_PATH_ERROR              # task power: the entries before the path features
O_TRACK_SIZE = OBSERVATION.size          # task track (or observation.path): all of them

# --- the info row the kernel writes, one per kite ----------------------------------------------
# the info's keys, in this order
INFO_KEYS = ("t_s", "power_w", "tension_n", "alpha", "beta", "speed_m_s", "depth_m", "height_m", "rudder_rad",
             "flow_speed_m_s", "flow_direction_deg", "tether_twist_turns", "thrust_n", "shaft_power_w")
# the reward's terms, written by the step (zero at a reset): they sum to the reward; penalties are <= 0
REWARD_TERMS = ("power", "track", "load", "depth_margin", "over_tension", "rudder_rate", "envelope", "termination")
REWARD_KEYS = tuple(f"reward_{term}" for term in REWARD_TERMS)
INFO = Layout(
    *((key, 1, "info[key]") for key in INFO_KEYS),
    ("hydro_envelope_exceeded", 1, "1.0: the surface's inputs were clamped (a bool in the info)"),
    *((key, 1, "a term of the reward") for key in REWARD_KEYS),
    ("power_reference_w", 1, "the kite's KS_POWER_REFERENCE, written at the reset"),
)
I_T_S = INFO["t_s"]
I_POWER_W = INFO["power_w"]
I_TENSION_N = INFO["tension_n"]
I_ALPHA = INFO["alpha"]
I_BETA = INFO["beta"]
I_SPEED_M_S = INFO["speed_m_s"]
I_DEPTH_M = INFO["depth_m"]
I_HEIGHT_M = INFO["height_m"]
I_RUDDER_RAD = INFO["rudder_rad"]
I_FLOW_SPEED_M_S = INFO["flow_speed_m_s"]
I_FLOW_DIRECTION_DEG = INFO["flow_direction_deg"]
I_TETHER_TWIST_TURNS = INFO["tether_twist_turns"]
I_THRUST_N = INFO["thrust_n"]
I_SHAFT_POWER_W = INFO["shaft_power_w"]
I_HYDRO_ENVELOPE_EXCEEDED = INFO["hydro_envelope_exceeded"]
I_REWARD_POWER = INFO["reward_power"]
I_REWARD_TRACK = INFO["reward_track"]
I_REWARD_LOAD = INFO["reward_load"]
I_REWARD_DEPTH_MARGIN = INFO["reward_depth_margin"]
I_REWARD_OVER_TENSION = INFO["reward_over_tension"]
I_REWARD_RUDDER_RATE = INFO["reward_rudder_rate"]
I_REWARD_ENVELOPE = INFO["reward_envelope"]
I_REWARD_TERMINATION = INFO["reward_termination"]
I_POWER_REFERENCE_W = INFO["power_reference_w"]
I_SIZE = INFO.size
INFO.check_bound(globals(), "I_")
I_REWARDS_START = I_REWARD_POWER                         # the reward's terms: info[I_REWARDS_START:I_REWARDS_END]
I_REWARDS_END = I_REWARD_POWER + len(REWARD_TERMS)

# --- episode end -------------------------------------------------------------------------------
END_NONE, END_SEABED, END_SURFACE, END_TETHER, END_NON_FINITE, END_STALL, END_TWIST = 0, 1, 2, 3, 4, 5, 6
END_REASONS = ("", "seabed", "surface", "tether_break", "non_finite", "stall", "tether_twist")
TRUNCATION_REASON = "time_limit"
