"""The environment's configuration: :func:`~kite_env.envs.config.default_config`, the declarative
defaults of ``TidalKite-v1`` (also :meth:`~kite_env.envs.TidalKiteEnv.default_config`; each registered
id's own overrides are in :mod:`kite_env.envs.tasks`), and the tables that say which parts of it
are drawn, fixed or free. Units are in the comments: SI, angles in degrees.
"""

from __future__ import annotations

from typing import Any


def default_config() -> dict[str, Any]:
    """The declarative defaults of ``TidalKite-v1``; ranges are ``[low, high]`` drawn uniformly at
    each reset, ``None`` means "scaled to the design" as noted."""
    return {
        "design": "deep_green",            # name or path of a design, or a KiteDesign
        "design_overrides": {},            # KiteDesign fields to replace, e.g. {"tether": {"length_m": 100.0}}
        "task": "power",                   # "power" (electric power; needs a turbine) or "track" (the reference eight)
        "control_period_s": 0.1,           # s, one env step
        "episode_length_s": 300.0,         # s, truncation (the one episode length; max_episode_steps = this / period)
        "flow": {
            "speed_m_s": [1.0, 2.5],       # m/s, surface speed
            "direction_deg": [0.0, 360.0], # deg, towards; the observation is flow-relative
            "turbulence_intensity": [0.0, 0.1],
            "turbulence_time_s": [5.0, 20.0],   # s, integral time scale
            "shear_exponent": [0.0, 0.143],     # power-law exponent (1/7 at most)
            "water_depth_m": None,         # m; None: [0.8, 1.05] x the tether sphere radius
            "site": None,                  # a site (name in configs/sites/, path of its TOML, or a Site):
                                           # its record replaces speed, direction, shear and water depth
            "site_time_s": None,           # s, the record's time at the episode's start; None: the
                                           # record's first time to its last minus the episode length
        },
        "start_depth_m": None,             # m below the surface; None: start height [0.35, 0.55] x radius
        "limits": {
            "surface_m": None,             # m, least depth below the surface; None: half the span
            "seabed_m": None,              # m, least height above the seabed; None: 0.07 x radius
            "margin_m": None,              # m, width of the penalised zone inside each limit; None: 0.09 x radius
            "twist_turns": 2.0,            # turns of net tether twist (loops one way) that end the episode
        },
        "stall": {
            "alpha_deg": None,             # |alpha| beyond this (deg; None: the design's stall angle,
                                           # KiteDesign.stall_alpha_rad, its table's lift maximum) ...
            "speed_ratio": 1.0,            # ... or apparent speed below this times the flow speed ...
            "time_s": 3.0,                 # ... for this long ends the episode
        },
        "reward": {
            "power": 1.0,                  # x electrical power / the power scale (task "power")
            "scale": "rated",              # power scale: "rated" power, or "loyd": Loyd's limit of the episode's flow
            "load": 0.5,                   # x (T/T_break)^2: the tether's load, what tells policies apart
                                           # once the power is capped at rated
            "track": 1.0,                  # x exp(-(d/sigma)^2) (1 + cos(course error))/2 (task "track")
            "track_sigma_deg": 3.0,        # deg
            "depth_margin": 1.0,           # x ((zone - margin)/zone)^2 inside each limit's zone
            "over_tension": 1.0,           # x ((T/T_break - f)/(1 - f))^2 above the fraction f
            "tension_fraction": 0.8,
            "rudder_rate": 0.02,           # x (rudder rate / max rate)^2
            "envelope": 0.3,               # per step with alpha, beta, yaw rate or rudder outside the hydrodynamic
                                           # table (the model is not valid there; below the table's speeds the
                                           # fit holds its speed input by design, unpenalised)
            "termination": 10.0,           # once, when the episode terminates, plus ...
            "termination_remaining": 1.0,  # ... this x the steps left x what a step of flight is worth at the
                                           # episode's flow: the power gain of Loyd's limit capped at rated
                                           # (task "power"), w_track (task "track")
        },
        "observation": {
            "path": False,                 # the track task's path features (obs 18-20) in the task power too
            "sensors": "ideal",            # "ideal": the model's own quantities; "realistic": what a kite's
                                           # instruments give (no mean-flow oracle; the keys below)
            "angle_noise_deg": 0.5,        # deg, 1 sigma on azimuth, elevation, course, alpha, beta (realistic)
            "speed_noise": 0.02,           # of the value, 1 sigma on the speeds (obs 2, 3, 6) (realistic)
            "tension_noise": 0.01,         # of the value, 1 sigma on the tension (realistic)
            "flow_noise_m_s": 0.1,         # m/s, 1 sigma on each horizontal component of the flow measured at the
                                           # kite (its ground velocity minus its velocity through the water)
            "flow_time_s": 30.0,           # s, low-pass time constant of the flow speed's estimate (realistic)
            "direction_time_s": 120.0,     # s, low-pass time constant of the flow direction's estimate (realistic)
            "direction_bias_deg": 0.0,     # deg, misalignment of the heading reference the flow is measured in:
                                           # the direction estimate settles this far clockwise of the truth (realistic)
            "delay_steps": 0,              # control periods by which the observation lags the measurement (either
                                           # sensors; 0-100, kite_env.envs.delay; a reset option too)
        },
        "path": {                          # the reference figure eight (task "track", benchmark path error)
            "width_deg": 60.0,             # azimuth span, deg
            "height_deg": 24.0,            # elevation span, deg (reduced to fit between the limits)
            "placement": "low",            # "low": lowest point on the floor of the band; "centre"
        },
    }


# the drawn flow quantities: config key -> (TidalFlow keyword, allowed range)
FLOW_RANGES = {
    "speed_m_s": ("speed", 0.0, 5.0), "direction_deg": ("direction_deg", -360.0, 720.0),
    "turbulence_intensity": ("turbulence_intensity", 0.0, 0.5),
    "turbulence_time_s": ("turbulence_time_s", 0.1, 3600.0), "shear_exponent": ("shear_exponent", 0.0, 1.0),
    "water_depth_m": ("water_depth_m", 5.0, 1000.0),
}
# TidalFlow keywords the env never draws (a reset's options may set them; TidalFlow checks them)
FLOW_FIXED = ("amplitude", "period_s", "phase_deg", "s2_amplitude", "s2_period_s", "s2_phase_deg", "ebb_direction_deg",
              "turbulence_cutoff_m", "turbulence_height_m",
              "shear_reference_height_m", "seed")
RESET_OPTIONS = ("flow", "start_depth_m", "depth", "design", "reset_mask", "observation_delay_steps")
FREE_CONFIG_KEYS = ("design_overrides",)   # free mappings, checked by KiteDesign.replace
POWER_SCALES = ("rated", "loyd")
SENSOR_MODELS = ("ideal", "realistic")
# the realistic sensors' noise levels and filter times: key -> (allowed range, exclusive low end)
SENSOR_RANGES = {"angle_noise_deg": (0.0, 30.0, False), "speed_noise": (0.0, 1.0, False),
                 "tension_noise": (0.0, 1.0, False), "flow_noise_m_s": (0.0, 5.0, False),
                 "flow_time_s": (0.0, 1e5, True), "direction_time_s": (0.0, 1e5, True),
                 "direction_bias_deg": (-90.0, 90.0, False)}
