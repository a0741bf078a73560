"""``TidalKite-v1`` and its registered variants: the Gymnasium environment of a tethered tidal-energy kite."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from kite_env.envs.batch import KiteBatch, episode_length_kwargs
from kite_env.envs.config import default_config
from kite_env.envs.layout import END_NONE, KS_STEPS, OBS_HIGH, OBS_LOW
from kite_env.envs.render import Renderer
from kite_env.envs.step_kernel import env_step_single


def observation_space(n: int) -> spaces.Box:
    """The observation space of the first ``n`` entries (18, or 21 with the path features; the
    bounds the kernel clips to)."""
    return spaces.Box(np.array(OBS_LOW[:n], dtype=np.float32),
                      np.array(OBS_HIGH[:n], dtype=np.float32),
                      dtype=np.float32)


def action_value(action) -> float:
    """The rudder command of one env as a float in [-1, 1], or a ``ValueError`` naming the problem."""
    if type(action) is np.ndarray and action.shape == (1,):        # the common case, kept cheap
        v = float(action[0])
    else:
        v = float(check_action(action)[0])
    if not math.isfinite(v):
        raise ValueError(f"action: must be finite, got [{v}]")
    return -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)


def check_action(action, n: int | None = None) -> np.ndarray:
    """Rudder command(s) as float64, shape (1,) (or (n,) for a batch of n), or a ``ValueError``."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action: expected a numeric array (rudder command in [-1, 1]), got {action!r}") from None
    want = (1,) if n is None else (n, 1)
    if a.shape != want:
        if n is not None and a.shape == (n,):
            a = a.reshape(n, 1)
        else:
            raise ValueError(f"action: expected shape {want} (rudder command in [-1, 1]), got {a.shape}")
    a = a.reshape(-1)
    if not (math.isfinite(a.min()) and math.isfinite(a.max())):        # NaN reaches both
        raise ValueError(f"action: must be finite, got {a.tolist() if a.size < 9 else 'non-finite entries'}")
    return np.minimum(np.maximum(a, -1.0), 1.0)          # np.clip's wrapper costs more than the work


class TidalKiteEnv(gym.Env):
    """A tidal kite steered by its rudder across a current, to generate power or fly a figure eight.

    ## Description

    A wing with a turbine nacelle is flown on a tether from a swivel on the seabed, in a current,
    by a single rudder (the Minesto *Deep Green* kind). The physics is a 6-DOF rigid body with
    added mass (Fossen's relative-velocity equations), a response surface of the design's
    hydrodynamic coefficients, a damped-string tether with lumped drag, a drag-mode turbine and
    a tidal flow with shear and turbulence, integrated by fixed-step RK4. Crosswind flight makes
    the kite several times faster than the water and the turbine turns that speed into power.

    ## Action Space

    `Box(-1, 1, (1,), float32)`: the rudder command as a fraction of the maximum deflection
    (positive turns the kite to starboard), through a first-order actuator with rate and
    deflection limits. Values outside [-1, 1] are clipped; NaN or inf raises a `ValueError`.

    ## Observation Space

    `Box(float32)` of 18 entries (21 for the task `track`, or with `observation={"path": True}`, which
    adds the path features to the task `power` without changing its reward), flow-relative so that a policy
    generalises over the flow direction. Unbounded quantities are clipped to wide limits (speed
    ratios +-100, rates +-10 rad/s, tension ratio 10, margins +-2, flow speed 10 m/s, twist +-10).
    The sphere frame's x axis points downstream; azimuth is
    positive to the right seen from the swivel, the course is measured from "up" (increasing
    elevation) towards "right". `V_f` is the mean flow speed at the kite (at least 0.1 m/s).

    | index | observation | unit |
    |---|---|---|
    | 0 | azimuth on the tether sphere | rad |
    | 1 | elevation above the seabed plane | rad |
    | 2 | azimuthal speed along the sphere / V_f | - |
    | 3 | elevation speed along the sphere / V_f | - |
    | 4, 5 | sin, cos of the course in the tangent plane | - |
    | 6 | apparent speed / V_f | - |
    | 7 | angle of attack alpha | rad |
    | 8 | sideslip beta | rad |
    | 9, 10, 11 | body rates p, q, r | rad/s |
    | 12 | tether tension / breaking load | - |
    | 13 | rudder deflection / maximum | - |
    | 14 | (depth below surface - surface limit) / water depth | - |
    | 15 | (height above seabed - seabed limit) / water depth | - |
    | 16 | mean flow speed V_f at the kite (realistic sensors: its estimate) | m/s |
    | 17 | tether twist: the net turning of the course since the reset | turns |
    | 18 | signed distance to the reference path, + to its right facing the way it is flown (`track`, `path`) | rad |
    | 19, 20 | sin, cos of the course error to the path's direction (`track`, `path`) | - |

    The reference path is the lemniscate of Booth of `config["path"]` on the tether sphere, flown
    down through its centre with up-loops at its ends (away from the seabed), as the baseline flies
    it.

    `observation.sensors` chooses what the entries are measured with. `"ideal"` (the default): the
    model's own quantities, the mean flow's speed and direction among them, which no kite can
    know. `"realistic"` (`TidalKiteSensors-v1`): the kite measures the flow at itself (its velocity
    over the ground minus its velocity through the water, turbulence included) with white noise of
    `flow_noise_m_s` on each horizontal component, and low-passes it, over `direction_time_s` for
    the flow direction and over `flow_time_s` for the speed (both average all measurements until
    their memory is that long); `V_f` (entry 16 and the ratios' reference) is that speed
    estimate, and the azimuth (so the path features) is measured against the direction estimate.
    White noise of `angle_noise_deg` is added to azimuth, elevation, course, alpha and beta, of
    `speed_noise` (relative) to entries 2, 3 and 6, of `tension_noise` to the tension; the rates,
    rudder, depth margins and twist go without. The path features use the angles without their
    noise. `direction_bias_deg` (0 by default) misaligns the heading reference the flow is measured
    in: every measurement is turned by it (clockwise seen from above), so the direction estimate
    settles that far off the true flow direction, an error no averaging removes. The noise is a
    pure function of a seed the env's generator draws at each reset (after the scenario's draws,
    so the ideal sensors' stream is unchanged), the step and the entry. The
    physics, the episode ends, the power and load terms and `info` are the model's own under either
    sensors; the track task's reference eight is placed against the direction estimate.

    `observation.delay_steps` (`k`, 0 by default, at most 100 control periods) delays what either
    sensors give: the observation after step `t` is the measurement after step `t - k` (the reset's
    for the first `k` steps), as a controller whose filters and telemetry take that long sees it.
    The physics, the reward, the ends and `info` are not delayed, and nothing is drawn for it
    (`kite_env.envs.delay`).

    ## Rewards

    Each step, task `power`: `w_power * P_electric / P_ref`, with `P_ref` the rated power
    (`reward.scale = "rated"`, the default) or Loyd's limit `2/27 rho S V^3 CL^3/CD^2` of the design
    (tether drag included) at the mean flow speed `V` at the centre of the kite's reference figure
    eight at the reset (`reward.scale = "loyd"`: one number per episode, which takes the flow
    speed's cube out of the returns without changing which policy is best in an episode); task
    `track`: `w_track * exp(-(d / sigma)^2) * (1 + cos(course error)) / 2`. Both plus the tether's
    load and the penalties, each <= 0:

    | term (`info["reward_<term>"]`) | value |
    |---|---|
    | `power` | `w_power * P_electric / P_ref` (task `power`, else 0) |
    | `track` | `w_track * exp(-(d / sigma)^2) * (1 + cos(course error)) / 2` (task `track`, else 0) |
    | `load` | `-w_load * (T / T_break)^2` |
    | `depth_margin` | `-w_depth * (s_surface^2 + s_seabed^2)`, `s = max(0, 1 - (margin to the limit) / zone)` |
    | `over_tension` | `-w_tension * max(0, (T / T_break - f) / (1 - f))^2` |
    | `rudder_rate` | `-w_rate * ((delta - delta_before) / (max rate * control period))^2` |
    | `envelope` | `-w_envelope` while alpha, beta, the yaw rate or the rudder input is outside the table, else 0 |
    | `termination` | `-(w_terminal + w_left * (N - k) * W)` on the step `k` that terminates, else 0 |

    The terms sum to the reward. Three choices keep the reward free of traps:

    * Ending never pays. `N - k` are the steps left of the `N` of an episode and `W` what a step of
      flight is worth at the episode's flow: task `power`, the power term at Loyd's limit at the
      flow speed at the centre of the reference eight at the reset, capped at rated, `w_power *
      min(P_Loyd, P_rated) / P_ref` (no kite earns more per step); task `track`, `w_track`. An
      episode starts at three times the flow speed, so a dive after the launch banks more than a
      poor flight earns; with a fixed cost of ending, diving and hitting the seabed would beat
      learning to fly. Charged the time it forfeits, a crash scores below zero and below any
      policy that flies on.
    * No penalty for the fit's own clamp. The model is extrapolated outside the table (power earned
      there is not to be trusted), hence `envelope`; below the table's least speed the fit holds
      its speed input by design (the coefficients' weak Reynolds dependence), which a launch in a
      slow flow cannot avoid, so the speed does not count (`info["hydro_envelope_exceeded"]` still
      reports every clamp).
    * A signal above rated. Rated flow is 1.79 m/s for Deep Green and the flow is drawn from 1-2.5 m/s:
      above rated the power is capped and every policy that reaches rated earned the same, the
      baseline's power term 2,970 of 3,000 at 2.0 m/s and 2,984 at 2.5. The `load` term (the tether's
      load, the cost of fatigue) still tells them apart: the kite that sells rated power at the least
      tension scores best. It is small below rated (the baseline's load is 3 % of its power term at 1.0
      m/s and 6 % at rated) and 17 % at 2.5 m/s. The draw keeps the flows above rated: a kite that
      depowers well is part of the task.

    Weights and the scale in `config["reward"]`. Under the "loyd" scale the gain per step is a Loyd
    efficiency (0.1-0.35 for the baseline), smaller than under "rated", so the same penalty weights
    weigh more against it (raise `reward.power` to keep the rated scale's balance).

    ## Starting State

    The flow-dependent initiation of Jansson's thesis (2013): downstream at the start depth, heading crosswind to the
    right seen from the swivel, pitch 3 deg, body z down the tether, speed 3 times the flow,
    tether just taut. At each reset the flow (speed, direction, turbulence intensity and time
    scale, shear, water depth) and the start depth are drawn from `np_random` over the configured
    ranges. With a site (`flow.site`, a measured or made-up record of speed and direction over
    time and height), its record replaces the drawn speed, direction, shear and water depth from
    a record time drawn over `flow.site_time_s` (by default the record's start to its end minus
    the episode), the turbulence is drawn as without one, and the episode flies the record on.
    `reset(options=...)` fixes parts of the scenario, the rest still drawn:

    * `"flow"`: any of the drawn quantities by the constructor's names (`speed_m_s` or TidalFlow's
      `speed`, `direction_deg`, `turbulence_intensity`, `turbulence_time_s`, `shear_exponent`,
      `water_depth_m`), and TidalFlow's keywords the env does not draw (`amplitude`, `period_s`,
      `phase_deg`, `ebb_direction_deg`, `shear_reference_height_m`, `seed` of the turbulence),
      and `site` (a site's name in `configs/sites/`, its TOML's path or a `kite_env.flow.site.Site`;
      `None` for none) and `site_time_s` (the record's time at the start, s);
    * `"start_depth_m"` (or `"depth"`): the start depth, m below the surface;
    * `"observation_delay_steps"`: the observation's delay (control periods, 0-100) for the episode this
      reset starts; the next reset without one goes back to `observation.delay_steps`;
    * `"design"`: a design name, path or `KiteDesign` for the episode this reset starts (the
      config's `design_overrides` apply to it; `env.config["design"]` reports it); the next reset
      without one flies the constructor's design again, so `reset(seed=s)` then matches a fresh env.

    ## Episode End

    Terminated when the kite goes below the seabed limit or above the surface limit, the tension
    exceeds the tether's breaking load, the state is not finite (the last finite state is kept),
    the kite stalls (|alpha| beyond `stall.alpha_deg`, by default the design's stall angle, the
    lift maximum of its table, or slower than `stall.speed_ratio` times the flow, for
    `stall.time_s`), or the tether is twisted by more than `limits.twist_turns`
    (loops flown one way round wind the tether and its power cable up; a figure eight unwinds
    what it winds); `info["termination_reason"]` names it. Truncated by the env itself after
    `episode_length_s` (300 s: 3000 steps of 0.1 s by default), with
    `info["truncation_reason"] == "time_limit"`. The episode length has one source:
    `episode_length_s`, or `max_episode_steps` control periods (the keyword `gymnasium.make_vec`
    passes); no id registers a step limit of its own. (`gymnasium.make(...,
    max_episode_steps=N)` is gymnasium's own `TimeLimit` wrapper over the env, which the env cannot
    see: it can end episodes earlier, not later; lengthen them with `episode_length_s`.)

    ## Information

    `info` of `reset` and `step` (floats unless noted; the vector env gives arrays of them):

    | key | what | unit |
    |---|---|---|
    | `t_s` | time since the reset | s |
    | `power_w` | electrical power | W |
    | `shaft_power_w` | rotor shaft power (above rated the rotor sheds load down to rated / generator efficiency) | W |
    | `thrust_n` | the turbine's thrust | N |
    | `tension_n` | tether tension | N |
    | `alpha`, `beta` | angle of attack, sideslip | rad |
    | `speed_m_s` | apparent flow speed at the kite | m/s |
    | `depth_m`, `height_m` | depth below the surface, height above the seabed | m |
    | `rudder_rad` | rudder deflection | rad |
    | `flow_speed_m_s` | mean flow speed at the kite (no turbulence; `V_f` of the ideal sensors' observation) | m/s |
    | `flow_direction_deg` | direction the mean flow flows towards, 0 = north | deg |
    | `tether_twist_turns` | net turning of the course since the reset | turns |
    | `hydro_envelope_exceeded` | the response surface's inputs were clamped to its table (bool) | - |
    | `reward_power`, `reward_track` | the reward's gain terms (0 at a reset) | - |
    | `reward_load` | the tether's load term (0 at a reset) | - |
    | `reward_depth_margin`, `reward_over_tension`, `reward_rudder_rate` | penalty terms (0 at a reset) | - |
    | `reward_envelope`, `reward_termination` | penalty terms (0 at a reset) | - |
    | `power_reference_w` | `P_ref` of the power reward | W |
    | `termination_reason` | `""` or the end: `"seabed"`, `"surface"`, `"tether_break"`, `"non_finite"`, | - |
    | | `"stall"`, `"tether_twist"` (str) | |
    | `truncation_reason` | `"time_limit"` on truncation, else `""` (str) | - |

    ## Arguments

    Each registered id is :func:`kite_env.envs.config.default_config` with its own overrides
    (:data:`kite_env.envs.tasks.TASKS`, the keyword `env_id`): `TidalKite-v1` (power, Deep Green),
    `TidalKiteTrack-v1` (task `track`), `TidalKiteNCSU-v1` (the NC State kite),
    `TidalKiteHard-v1` (turbulence 0.12-0.2, flows 1.5-2.5 m/s, water 74.5-117 m: down to 0.67 of
    the tether sphere's radius) and `TidalKiteSensors-v1` (`observation.sensors = "realistic"`).
    Keyword arguments override the id's defaults (nested dicts merge; the source of `default_config`
    lists every key with its unit), e.g. `gymnasium.make("TidalKite-v1",
    design="ncsu_fullscale", task="track", flow={"speed_m_s": [1.5, 2.0]}, reward={"scale": "loyd"},
    design_overrides={"tether": {"length_m": 100.0}})`. Unknown keys, and values out of their
    range, raise a `ValueError` naming the field and the range. The top level:

    | key | default | what |
    |---|---|---|
    | `design` | `"deep_green"` | a design's name in `configs/designs/`, a path, or a `KiteDesign` |
    | `design_overrides` | `{}` | `KiteDesign` fields to replace (nested) |
    | `task` | `"power"` | `"power"` (needs a turbine) or `"track"` (fly the reference eight) |
    | `control_period_s` | `0.1` | s, one step; the rudder command is held over it |
    | `episode_length_s` | `300.0` | s, the truncation time |
    | `flow` | ranges | drawn at each reset: see Starting State and below |
    | `start_depth_m` | `None` | m below the surface; `None`: a start height of 0.35-0.55 radii |
    | `limits` | scaled | m: `surface_m`, `seabed_m`, `margin_m` (below); `twist_turns` 2 |
    | `stall` | the design's | `alpha_deg` (the table's lift maximum), `speed_ratio` 1.0, `time_s` 3.0 |
    | `reward` | weights | the weights and the power scale (below) |
    | `observation` | `path` False, `sensors` `"ideal"`, `delay_steps` 0 | entries 18-20 in `power`; sensors; delay |
    | `path` | 60 x 24 deg, `"low"` | the reference figure eight: `width_deg`, `height_deg`, `placement` |

    The flow's ranges: `speed_m_s` 1.0-2.5 m/s, `direction_deg` 0-360, `turbulence_intensity`
    0-0.1, `turbulence_time_s` 5-20 s, `shear_exponent` 0-0.143, `water_depth_m` 0.8-1.05 of the
    tether sphere's radius (a number or a `[low, high]` each), or a `site`'s record. The limits
    (`None`: scaled to the design): the surface limit half the span, the seabed limit 0.07 of the
    radius, the penalty zone inside each 0.09 of the radius. The reward's weights: `power` 1 with
    `scale` `"rated"`, `track` 1 with `track_sigma_deg` 3, `load` 0.5, `depth_margin` 1,
    `over_tension` 1 above `tension_fraction` 0.8, `rudder_rate` 0.02, `envelope` 0.3,
    `termination` 10 and `termination_remaining` 1. The realistic sensors: `angle_noise_deg` 0.5,
    `speed_noise` 0.02, `tension_noise` 0.01, `flow_noise_m_s` 0.1, `flow_time_s` 30,
    `direction_time_s` 120, `direction_bias_deg` 0.

    The symbols of the reward table map to these keys: `w_power` is `reward.power`, `w_track`
    `reward.track`, `sigma` `reward.track_sigma_deg`, `w_load` `reward.load`, `w_depth` `reward.depth_margin`, `zone`
    `limits.margin_m`, `w_tension` `reward.over_tension`, `f` `reward.tension_fraction`, `w_rate`
    `reward.rudder_rate`, `w_envelope` `reward.envelope`, `w_terminal` `reward.termination`,
    `w_left` `reward.termination_remaining`. The
    rudder's maximum deflection, rate and time constant are the design's (`KiteDesign.rudder`).

    `max_episode_steps` sets `episode_length_s` in control periods. `render_mode` is `"rgb_array"`
    (`render()` returns a `(480, 640, 3)` `uint8` image of the tether sphere, the seabed, the
    surface, the kite's last minute of track and its attitude) or `"human"` (the same in a
    matplotlib window); `metadata["render_fps"]` is one over the control period.

    Seeding: `reset(seed=s)` seeds the env's generator, which draws the scenario (the flow, the
    start depth) and the turbulence's seed unless `flow.seed` fixes it; the same seed, options and
    actions reproduce an episode bit for bit. A reset without a seed draws the next scenario from
    the same generator. Copies (`copy.deepcopy`) and pickles of an env continue exactly as the
    original would.

    ## Version History

    The id's version goes up whenever a change alters what the env returns for the same seed,
    configuration and actions (physics, observation, reward, ends, defaults), so a number reported
    against an id stays comparable; a change that leaves every result bit for bit as it was keeps
    the id.

    * v1 (2026-12-22): the reward without a trap (the termination charges the steps left at what a
      step of flight is worth, the tether's load term, no envelope penalty for the fit's speed
      clamp), the benchmark's measures over the scheduled time, the ids of the tasks and
      difficulties (`TidalKiteTrack-v1`, `TidalKiteNCSU-v1`, `TidalKiteHard-v1`,
      `TidalKiteSensors-v1`, the realistic sensors), a design in reset options for that episode
      only, and the physics' third pass: turbine inflow along its axis with a skew law, turbulence
      with one convection velocity and divergence-free modes cut at the kite's span,
      coefficients beyond the table with C1 blends and drag all round, non-finite input refused,
      deep_green's 1.0-m turbine and 0.10-m fairing, and the baseline's depowering holding its
      peak tension inside a safety factor of 1.5. `-v0` is no longer registered: `gymnasium.make("TidalKite-v0")`
      raises gymnasium's `DeprecatedEnv` naming `TidalKite-v1`.
    * v0 (2026-12-14): the first release. Its physics and the baseline were revised during
      development under this id (until 2026-12-15: stall and beyond the table, the turbine's load
      shedding above rated, the seabed contact, the baseline's depowering): figures measured
      before 2026-12-15 are not comparable with today's. The package's move into subpackages
      (2026-12-22) changed no result: the full benchmark suite's metrics of the baseline and of
      both shipped policies are identical to the last bit before and after
      (`scripts/behaviour_check.py`).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, render_mode: str | None = None, max_episode_steps: int | None = None, **kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} is not one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.batch = KiteBatch(1, **episode_length_kwargs(kwargs, max_episode_steps))
        self._step_args = None
        self._configure_spaces()
        self._renderer = None

    # the step's cached array views would point into the original's arrays: rebuilt on a copy
    def __getstate__(self):
        state = dict(self.__dict__)
        state["_step_args"] = self._step_args is not None
        state["_renderer"] = None
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._step_args = self.batch.single_step_args() if state["_step_args"] else None

    def _configure_spaces(self) -> None:
        self.observation_space = observation_space(self.batch.obs_size)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.batch.dt))}

    @staticmethod
    def default_config() -> dict[str, Any]:
        return default_config()

    @property
    def config(self) -> dict[str, Any]:
        return self.batch.copy_config()

    @property
    def max_episode_steps(self) -> int:
        """Steps of the control period in an episode (the env truncates after them)."""
        return self.batch.max_steps

    @property
    def design(self):
        return self.batch.design

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.batch.fly_design(options.get("design") if options else None)
        self.batch.reset_kite(0, self.np_random, options)
        self._step_args = self.batch.single_step_args()    # views: valid until the arrays are rebuilt
        if self.render_mode == "human":
            self.render()
        return self.batch.obs[0].copy(), self.batch.info(0)

    def step(self, action):
        if self._step_args is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        reward, end, truncated = env_step_single(action_value(action), *self._step_args)
        b = self.batch
        if b.delay.active:
            b.delay.delay(b.obs, b.kites[:, KS_STEPS])
        b.ends[0] = end
        b.truncs[0] = truncated
        info = b.info(0)
        if self.render_mode == "human":
            self.render()
        return b.obs[0].copy(), reward, end != END_NONE, truncated, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: pass render_mode='rgb_array' or 'human' to the env")
            return None
        if self._renderer is None:

            self._renderer = Renderer(self.batch, self.render_mode)
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
