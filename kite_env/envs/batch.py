"""A batch of kites behind the environments: configuration, scenarios, arrays and the step.

:class:`~kite_env.envs.TidalKiteEnv` is a batch of one stepped by the serial kernel;
:class:`~kite_env.envs.TidalKiteVectorEnv`
a batch of N stepped by the parallel kernel, so both share every line of physics, observation,
reward and episode-end logic. Scenarios are drawn per kite from that kite's own generator, in a
fixed order, so a vector env seeded ``s, s+1, ...`` reproduces single envs seeded the same.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np

from kite_env._config import check_choice, check_number, merge_config
from kite_env.design.kite_design import KiteDesign, load_design
from kite_env.design.trim import glide_figures, loyd_power_w
from kite_env.envs.config import (
    FLOW_FIXED,
    FLOW_RANGES,
    FREE_CONFIG_KEYS,
    POWER_SCALES,
    RESET_OPTIONS,
    SENSOR_MODELS,
    SENSOR_RANGES,
    default_config,
)
from kite_env.envs.delay import ObservationDelay, check_delay_steps
from kite_env.envs.figure_eight import FigureEight
from kite_env.envs.layout import (
    E_ANGLE_NOISE,
    E_CONTROL_PERIOD,
    E_DIRECTION_BIAS,
    E_DIRECTION_TIME,
    E_FLOW_NOISE,
    E_FLOW_TIME,
    E_MAX_STEPS,
    E_MAX_TWIST,
    E_OBSERVE_PATH,
    E_PENALTY_ZONE_WIDTH,
    E_SEABED_LIMIT,
    E_SENSORS_REALISTIC,
    E_SIZE,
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
    END_NONE,
    END_REASONS,
    I_HYDRO_ENVELOPE_EXCEEDED,
    I_POWER_REFERENCE_W,
    I_REWARDS_END,
    I_REWARDS_START,
    I_SIZE,
    INFO,
    INFO_KEYS,
    KITE_STATE,
    KS_NOISE_SEED,
    KS_PLANT_STATE,
    KS_POWER_REFERENCE,
    KS_SIZE,
    KS_STATE,
    KS_STEP_WORTH,
    KS_STEPS,
    O_POWER_SIZE,
    O_TRACK_SIZE,
    REWARD_KEYS,
    TRUNCATION_REASON,
)
from kite_env.envs.step_kernel import env_observe_one, env_step_parallel, env_step_serial, step_work_size
from kite_env.envs.tasks import ENV_ID, task_defaults
from kite_env.flow.site import resolve_site
from kite_env.flow.tidal_flow import F_SITE_INDEX, FLOW_ROW_SIZE, TidalFlow, empty_site_arrays, mean_flow_t
from kite_env.flow.turbulence import MODE_ROWS, N_MODES
from kite_env.plant.kite_plant import FORCE_SOURCES, KitePlant, check_state, initial_state
from kite_env.plant.layout import A_SIZE, STATE, X_QUATERNION

_DRAWN_NAMES = tuple(flow_key for flow_key, _, _ in FLOW_RANGES.values())   # TidalFlow's keywords, in order


def has_turbine(design: KiteDesign) -> bool:
    t = design.turbine
    return t.count > 0 and t.diameter_m > 0.0 and t.power_coefficient > 0.0


def episode_length_kwargs(kwargs: dict[str, Any], max_episode_steps: int | None) -> dict[str, Any]:
    """Env keywords with ``max_episode_steps`` (control periods, gymnasium's name) turned into the
    one episode length, ``episode_length_s``; both given and unequal is an error."""
    if max_episode_steps is None:
        return kwargs
    steps = int(check_number("max_episode_steps", max_episode_steps, 1, 1e9))
    if steps != max_episode_steps:
        raise ValueError(f"max_episode_steps: expected a whole number of steps, got {max_episode_steps!r}")
    cfg = kwargs.get("config") or {}
    dt = float(kwargs.get("control_period_s", cfg.get("control_period_s", default_config()["control_period_s"])))
    length = steps * dt
    given = kwargs.get("episode_length_s", cfg.get("episode_length_s"))
    if given is not None and abs(float(given) - length) > 1e-9 * max(length, 1.0):
        raise ValueError(f"max_episode_steps: {steps} steps of {dt} s are {length} s, but episode_length_s is "
                         f"{given}: give one of them")
    return {**kwargs, "episode_length_s": length}


def depth_limits(design: KiteDesign, limits: dict) -> tuple[float, float, float]:
    """``(surface_m, seabed_m, margin_m)`` of a ``limits`` config for a design (None: scaled)."""
    radius = design.sphere_radius_m
    surface = check_number("limits.surface_m", 0.5 * design.reference_span_m if limits["surface_m"] is None
                           else limits["surface_m"], 0.0, 1000.0)
    seabed = check_number("limits.seabed_m", 0.07 * radius if limits["seabed_m"] is None else limits["seabed_m"],
                          0.0, 1000.0)
    margin = check_number("limits.margin_m", 0.09 * radius if limits["margin_m"] is None else limits["margin_m"],
                          0.0, 1000.0, lo_open=True)
    return surface, seabed, margin


def reference_path(design: KiteDesign, water_depth_m: float, limits: dict, path: dict) -> FigureEight:
    """The reference figure eight of a kite of ``design`` in water of this depth, for a config's
    ``limits`` and ``path`` tables."""
    surface, seabed, margin = depth_limits(design, limits)
    return FigureEight.fitted(design.sphere_radius_m, water_depth_m, surface, seabed, margin, *check_path(path))


def check_path(path: dict) -> tuple[float, float, str]:
    """Width (deg), height (deg) and placement of a config's ``path`` table."""
    return (check_number("path.width_deg", path["width_deg"], 1.0, 170.0),
            check_number("path.height_deg", path["height_deg"], 0.5, 80.0),
            check_choice("path.placement", path["placement"], ("low", "centre")))


def _check_range(field: str, value, lo: float, hi: float) -> tuple[float, float]:
    if isinstance(value, int | float):
        value = [value, value]
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ValueError(f"{field}: expected [low, high] or a number, got {value!r}")
    a = check_number(f"{field}[0]", value[0], lo, hi)
    b = check_number(f"{field}[1]", value[1], lo, hi)
    if b < a:
        raise ValueError(f"{field}: low {a} exceeds high {b}")
    return a, b


class KiteBatch:
    """N kites of one design with per-kite flows, flat arrays for the compiled step."""

    def __init__(self, n: int, config: dict[str, Any] | None = None, env_id: str = ENV_ID, **kwargs):
        cfg = merge_config(default_config(), task_defaults(env_id), env_id, FREE_CONFIG_KEYS)
        cfg = merge_config(cfg, config, env_id, FREE_CONFIG_KEYS)
        cfg = merge_config(cfg, kwargs, env_id, FREE_CONFIG_KEYS)
        self.env_id = env_id
        self.n = int(n)
        if self.n < 1:
            raise ValueError(f"num_envs: must be at least 1, got {n}")
        self.config = cfg
        self._site_files: dict = {}                        # sites read from files, by the name given
        self.constructor_design = cfg["design"]            # the design a reset without one goes back to
        self.set_design(cfg["design"], cfg["design_overrides"])

    # --- configuration --------------------------------------------------------------------------
    def set_design(self, design, overrides=None) -> None:
        """Rebuild the batch for a design (a name, a path or a KiteDesign) with ``overrides`` of its
        fields; every kite needs a reset afterwards."""
        self._load_design(design, overrides)
        self._check_episode()
        self._check_reward()
        # no seabed contact: an episode ends at the seabed limit, above it
        self.radius_m = self.design.sphere_radius_m        # a property that computes: read once per design
        self.plant = KitePlant(self.design, TidalFlow(speed=0.0),
                               forces=tuple(f for f in FORCE_SOURCES if f != "contact"))
        self.prm = self.plant.prm
        self.surface = self.plant.surface
        self.ep = self.episode_parameters()
        self._allocate()
        self._configure_site()

    def fly_design(self, design=None) -> None:
        """The design of the episodes a reset starts: ``design`` (a reset option) for them, or with
        None the constructor's again, so that ``reset(seed=s)`` matches a fresh env; the batch is
        rebuilt only when the design changes."""
        wanted = self.constructor_design if design is None else design
        current = self.config["design"]
        named = isinstance(wanted, str | Path) and isinstance(current, str | Path)
        if wanted is current or (named and str(wanted) == str(current)):
            return
        self.set_design(wanted, self.config["design_overrides"])

    def _load_design(self, design, overrides) -> None:
        """The design, and the task it can fly."""
        cfg = self.config
        if not isinstance(overrides or {}, dict):
            raise ValueError(f"design_overrides: expected a mapping of KiteDesign fields, got {overrides!r}")
        self.design = load_design(design, **(overrides or {}))
        cfg["design"] = design
        d = self.design
        self.task = check_choice("task", cfg["task"], ("power", "track"))
        if self.task == "power" and not has_turbine(d):
            raise ValueError(f"task: 'power' needs a design with a turbine; {d.name} has none "
                             "(turbine count, diameter_m or power_coefficient is 0): use task='track'")

    def _check_episode(self) -> None:
        """Control period, episode length, the flow's and the start depth's ranges, the depth limits
        and the twist limit, checked and scaled to the design."""
        cfg = self.config
        radius = self.design.sphere_radius_m
        self.dt = check_number("control_period_s", cfg["control_period_s"], 0.01, 1.0)
        self.episode_length_s = check_number("episode_length_s", cfg["episode_length_s"], self.dt, 1e6)
        self.max_steps = int(round(self.episode_length_s / self.dt))
        f = cfg["flow"]
        water_default = [0.8 * radius, 1.05 * radius]
        self.flow_ranges = {k: _check_range(f"flow.{k}", water_default if (k == "water_depth_m" and f[k] is None)
                                            else f[k], lo, hi) for k, (_, lo, hi) in FLOW_RANGES.items()}
        self.start_depth_range = None if cfg["start_depth_m"] is None else \
            _check_range("start_depth_m", cfg["start_depth_m"], 0.0, 1000.0)
        # a scenario's uniform draws in their order (the flow's, the height fraction, the start depth):
        # one call for all of them gives the same numbers as one call each
        start = [self.start_depth_range] if self.start_depth_range else []
        ranges = [*self.flow_ranges.values(), (0.35, 0.55), *start]
        self._uniform_lo, self._uniform_hi = (np.array(ends, dtype=float) for ends in zip(*ranges, strict=True))
        self.surface_limit, self.seabed_limit, self.margin = depth_limits(self.design, cfg["limits"])
        self.max_twist_turns = check_number("limits.twist_turns", cfg["limits"]["twist_turns"], 0.0, 1000.0,
                                            lo_open=True)

    def _check_reward(self) -> None:
        """The reward's weights and scale, and the reference path's table."""
        cfg = self.config
        rw = cfg["reward"]
        for k, v in rw.items():
            if k != "scale":
                check_number(f"reward.{k}", v, 0.0, 1e6)
        self.power_scale = check_choice("reward.scale", rw["scale"], POWER_SCALES)
        # Loyd's limit: the "loyd" scale and what a step of flight is worth (the termination penalty)
        self._glide = glide_figures(self.design) if self.task == "power" else None
        check_number("reward.tension_fraction", rw["tension_fraction"], 0.0, 1.0, hi_open=True)
        check_number("reward.track_sigma_deg", rw["track_sigma_deg"], 0.0, 90.0, lo_open=True)
        self.path_shape = check_path(cfg["path"])

    def episode_parameters(self) -> np.ndarray:
        """The episode parameters for the step kernel (layout ``E_*``), with the stall and
        observation settings checked."""
        cfg = self.config
        st = cfg["stall"]
        rw = cfg["reward"]
        ep = np.zeros(E_SIZE)
        ep[E_CONTROL_PERIOD] = self.dt
        ep[E_MAX_STEPS] = self.max_steps
        ep[E_SURFACE_LIMIT] = self.surface_limit
        ep[E_SEABED_LIMIT] = self.seabed_limit
        ep[E_PENALTY_ZONE_WIDTH] = self.margin
        ep[E_STALL_ALPHA] = self.design.stall_alpha_rad if st["alpha_deg"] is None else \
            math.radians(check_number("stall.alpha_deg", st["alpha_deg"], 0.0, 180.0))
        ep[E_STALL_SPEED_RATIO] = check_number("stall.speed_ratio", st["speed_ratio"], 0.0, 100.0)
        ep[E_STALL_TIME] = check_number("stall.time_s", st["time_s"], 0.0, 1e6, lo_open=True)
        ep[E_TENSION_FRACTION] = rw["tension_fraction"]
        ep[E_WEIGHT_POWER] = rw["power"]
        ep[E_WEIGHT_DEPTH_MARGIN] = rw["depth_margin"]
        ep[E_WEIGHT_OVER_TENSION] = rw["over_tension"]
        ep[E_WEIGHT_RUDDER_RATE] = rw["rudder_rate"]
        ep[E_WEIGHT_TERMINATION] = rw["termination"]
        ep[E_WEIGHT_TRACK] = rw["track"]
        ep[E_TASK_IS_TRACK] = 1.0 if self.task == "track" else 0.0
        ep[E_TRACK_SIGMA] = math.radians(rw["track_sigma_deg"])
        ep[E_MAX_TWIST] = 2.0 * math.pi * self.max_twist_turns
        ep[E_WEIGHT_ENVELOPE] = rw["envelope"]
        ep[E_WEIGHT_LOAD] = rw["load"]
        ep[E_WEIGHT_TERMINATION_REMAINING] = rw["termination_remaining"]
        ob = cfg["observation"]
        observe_path = ob["path"]
        if not isinstance(observe_path, bool):
            raise ValueError(f"observation.path: expected true or false, got {observe_path!r}")
        ep[E_OBSERVE_PATH] = 1.0 if observe_path else 0.0
        self.sensors = check_choice("observation.sensors", ob["sensors"], SENSOR_MODELS)
        ep[E_SENSORS_REALISTIC] = 1.0 if self.sensors == "realistic" else 0.0
        sensor = {k: check_number(f"observation.{k}", ob[k], lo, hi, lo_open=lo_open)
                  for k, (lo, hi, lo_open) in SENSOR_RANGES.items()}
        ep[E_ANGLE_NOISE] = math.radians(sensor["angle_noise_deg"])
        ep[E_SPEED_NOISE] = sensor["speed_noise"]
        ep[E_TENSION_NOISE] = sensor["tension_noise"]
        ep[E_FLOW_NOISE] = sensor["flow_noise_m_s"]
        ep[E_FLOW_TIME] = sensor["flow_time_s"]
        ep[E_DIRECTION_TIME] = sensor["direction_time_s"]
        ep[E_DIRECTION_BIAS] = math.radians(sensor["direction_bias_deg"])
        self.delay_steps = check_delay_steps("observation.delay_steps", ob["delay_steps"])
        return ep

    def _allocate(self) -> None:
        """The per-kite arrays the kernels read and write, zeroed (each kite needs a reset)."""
        observe_path = self.ep[E_OBSERVE_PATH] == 1.0
        self.obs_size = O_TRACK_SIZE if self.task == "track" or observe_path else O_POWER_SIZE
        n = self.n
        self.kites = np.zeros((n, KS_SIZE))
        self.kites[:, KS_STATE + X_QUATERNION] = 1.0
        self.rows = np.zeros((n, FLOW_ROW_SIZE))
        self.modes = np.zeros((n, MODE_ROWS, N_MODES))
        self.work = np.zeros((n, step_work_size(self.surface[0].shape[0])))
        self.aux = np.zeros((n, A_SIZE))
        self.obs = np.zeros((n, self.obs_size), dtype=np.float32)
        self.info_buf = np.zeros((n, I_SIZE))
        self.rewards = np.zeros(n)
        self.ends = np.zeros(n, dtype=np.int64)
        self.truncs = np.zeros(n, dtype=np.bool_)
        self._no_reasons = np.full(n, "", dtype=object)      # the end reasons of a step where none ended
        self._all_true = np.ones(n, dtype=np.bool_)          # the infos' masks (copied: np.ones costs more)
        self.flows: list[TidalFlow | None] = [None] * n
        self.paths: list[FigureEight | None] = [None] * n
        self.delay = ObservationDelay(n, self.obs_size)

    def _configure_site(self) -> None:
        """The configured site (if any) and its record times, checked; no site flown yet."""
        f = self.config["flow"]
        self.sites: list = []                              # the sites flown, by their index in site_arrays
        self.site_arrays = empty_site_arrays()             # their records stacked for the kernels
        self._site = self.resolve_site(f["site"], "flow.site")
        self._site_time_range = None if f["site_time_s"] is None else \
            _check_range("flow.site_time_s", f["site_time_s"], 0.0, 1e9)
        if self._site is not None:
            self.site_time_range(self._site)              # checked against the record now

    def reference_path(self, water_depth_m: float) -> FigureEight:
        """The reference figure eight of a kite in water of this depth (:func:`reference_path` with
        the limits and the path's shape checked at configuration)."""
        return FigureEight.fitted(self.radius_m, water_depth_m, self.surface_limit, self.seabed_limit, self.margin,
                                  *self.path_shape)

    # --- sites ----------------------------------------------------------------------------------
    def resolve_site(self, spec, field: str):
        """:func:`kite_env.flow.site.resolve_site`, with the sites given by name read once per batch."""
        if not isinstance(spec, str):
            return resolve_site(spec, field)
        if spec not in self._site_files:
            self._site_files[spec] = resolve_site(spec, field)
        return self._site_files[spec]

    def site_time_range(self, site) -> tuple[float, float]:
        """The record times an episode may start at: the configured range, within the record."""
        first, last = float(site.table.time_s[0]), float(site.table.time_s[-1])
        if self._site_time_range is None:
            return first, max(first, last - self.episode_length_s)
        lo, hi = self._site_time_range
        for end, value in (("low", lo), ("high", hi)):
            if not first <= value <= last:
                raise ValueError(f"flow.site_time_s: {end} {value} is outside site {site.name!r}'s record; "
                                 f"allowed range [{first}, {last}]")
        return lo, hi

    def site_index(self, site) -> int:
        """The index of ``site`` in ``site_arrays``, stacking its record there if it is new."""
        for k, known in enumerate(self.sites):
            if known is site:
                return k
        self.sites.append(site)
        nt = max(s.table.time_s.size for s in self.sites)
        nh = max(s.table.height_m.size for s in self.sites)
        stacked = [s.table.kernel_arrays(nt, nh) for s in self.sites]
        self.site_arrays = tuple(np.concatenate(parts) for parts in zip(*stacked, strict=True))
        return len(self.sites) - 1

    # --- scenarios ------------------------------------------------------------------------------
    def draw_scenario(self, rng: np.random.Generator, options: dict | None = None) -> dict[str, Any]:
        """Flow and start depth drawn from the configured ranges; ``options`` fix parts of them.

        ``options["flow"]`` fixes the flow quantities it names, by the constructor's names
        (``speed_m_s``, ``direction_deg``, ...; ``speed`` as TidalFlow calls it) or TidalFlow's keywords
        that are never drawn (``amplitude``, ``period_s``, ``phase_deg``, ``ebb_direction_deg``,
        ``shear_reference_height_m``, ``seed`` of the turbulence); the rest is drawn.
        ``options["start_depth_m"]`` (or ``"depth"``) fixes the start depth, m below the surface.
        ``options["flow"]["site"]`` (a site's name, path or Site; None: none) and ``"site_time_s"``
        replace the constructor's site and fix the record's time at the start.
        Every draw is made whatever the options, in a fixed order, so a generator's stream does not
        depend on which parts a caller fixed; with a site, one more draw follows, the record's time.
        """
        options = dict(options or {})
        unknown = set(options) - set(RESET_OPTIONS)
        if unknown:
            raise ValueError(f"reset options: unknown keys {sorted(unknown)}; allowed: {sorted(RESET_OPTIONS)}")
        uniform = rng.uniform(self._uniform_lo, self._uniform_hi).tolist()
        drawn = dict(zip(_DRAWN_NAMES, uniform[:len(_DRAWN_NAMES)], strict=True))
        height_fraction = uniform[len(_DRAWN_NAMES)]
        depth_draw = uniform[-1] if self.start_depth_range else None
        drawn["seed"] = int(rng.integers(0, 2**31 - 1))
        given = options.get("flow") or {}
        if not isinstance(given, dict):
            raise ValueError(f"reset options flow: expected a mapping, got {given!r}")
        given = dict(given)
        site = self.resolve_site(given.pop("site"), "reset options flow.site") if "site" in given else self._site
        site_time = given.pop("site_time_s", None)
        fixed = _fixed_flow(given)
        if site is not None:
            lo, hi = self.site_time_range(site)
            drawn_time = float(rng.uniform(lo, hi))
            first, last = float(site.table.time_s[0]), float(site.table.time_s[-1])
            start = drawn_time if site_time is None else \
                check_number("reset options flow.site_time_s", site_time, first, last)
            if "water_depth_m" in fixed:
                raise ValueError("reset options flow.water_depth_m: a site sets the water depth; give one of them")
            fixed.update(site=site.table, site_start_s=start, water_depth_m=site.water_depth_m)
        elif site_time is not None:
            raise ValueError("reset options flow.site_time_s: a record time needs a site (flow.site)")
        # the frozen turbulence is cut at the kite's span (smaller eddies average out over the wing)
        # and carried by the mean flow at the reference eight's centre, where the kite flies
        water = float(fixed.get("water_depth_m", drawn["water_depth_m"]))
        path = self.reference_path(water)
        kite_scale = {"turbulence_cutoff_m": self.design.reference_span_m,
                      "turbulence_height_m": self.centre_height_m(path)}
        flow = TidalFlow.from_config({**drawn, **kite_scale, **fixed})
        water = flow.water_depth_m
        depth = _one_of(options, "start_depth_m", "depth", "reset options")
        if depth is not None:
            depth = check_number("reset options start_depth_m", depth, 0.0, water, lo_open=True, hi_open=True)
        elif depth_draw is not None:
            depth = depth_draw
        else:
            depth = water - height_fraction * self.radius_m
        return {"flow": flow, "depth": depth, "site": site, "path": path}

    def centre_height_m(self, path: FigureEight) -> float:
        """Height above the seabed of the centre of a reference figure eight, ``R sin(phi_c)``."""
        return self.radius_m * math.sin(path.params[1])

    def centre_flow_speed_m_s(self, path: FigureEight, row: np.ndarray, site: tuple) -> float:
        """The mean flow speed at the eight's centre at the start: what the power scale and a
        step's worth are reckoned on."""
        return float(mean_flow_t(0.0, -self.centre_height_m(path), row, *site)[6])

    def power_reference_w(self, path: FigureEight, row: np.ndarray, site: tuple) -> float:
        """The power that earns ``reward.power`` per step: the rated power, or (``reward.scale``
        "loyd") Loyd's limit at the mean flow speed at the centre of the kite's reference figure
        eight at the start (one number per episode, so the best policy of an episode is the same
        under either scale; at least a thousandth of the rated power, for slack water). ``row`` and
        ``site``: the kite's flow arrays."""
        if self.power_scale == "rated" or self._glide is None:
            return float(self.design.turbine.rated_power_w)
        speed = self.centre_flow_speed_m_s(path, row, site)
        return max(float(loyd_power_w(self.design, speed, self._glide)), 1e-3 * self.design.turbine.rated_power_w)

    def step_worth(self, path: FigureEight, row: np.ndarray, site: tuple, power_reference_w: float) -> float:
        """What a step of flight is worth at the episode's flow, which the termination penalty
        charges per step left: task "power", the power term at Loyd's limit of the mean flow at the
        centre of the kite's reference eight at the start, capped at rated (no kite flies above
        that limit or sells above rated: ending never pays, whatever the policy would have flown);
        task "track", the track term's most (on the path, on its course)."""
        rw = self.config["reward"]
        if self._glide is None:
            return float(rw["track"])
        speed = self.centre_flow_speed_m_s(path, row, site)
        rated = self.design.turbine.rated_power_w
        return float(rw["power"]) * min(float(loyd_power_w(self.design, speed, self._glide)), rated) / power_reference_w

    def reset_kite(self, i: int, rng: np.random.Generator, options: dict | None = None) -> None:
        sc = self.draw_scenario(rng, options)
        flow, depth = sc["flow"], sc["depth"]
        row, modes, *_ = flow.arrays()
        self.rows[i] = row
        self.rows[i, F_SITE_INDEX] = -1.0 if sc["site"] is None else self.site_index(sc["site"])
        row = self.rows[i]
        self.modes[i] = modes
        x0 = initial_state(self.design, flow, depth)
        ks = self.kites[i]
        path = sc["path"]                   # the eight of the flow's water depth
        ks[:] = 0.0
        ks[KS_PLANT_STATE] = x0
        self.ends[i] = END_NONE
        self.truncs[i] = False
        self.rewards[i] = 0.0
        ks[KITE_STATE.slice("path")] = path.params
        ks[KS_POWER_REFERENCE] = self.power_reference_w(path, row, self.site_arrays)
        ks[KS_STEP_WORTH] = self.step_worth(path, row, self.site_arrays, ks[KS_POWER_REFERENCE])
        if self.sensors == "realistic":      # drawn after the scenario: the ideal sensors' stream unchanged
            ks[KS_NOISE_SEED] = float(rng.integers(0, 2**31 - 1))
        self.flows[i] = flow
        self.paths[i] = path
        self.info_buf[i] = 0.0
        self.info_buf[i, I_POWER_REFERENCE_W] = ks[KS_POWER_REFERENCE]
        env_observe_one(self.kites[i], self.prm, self.surface, self.rows[i], self.modes[i],
                                 self.site_arrays, self.ep, self.work[i], self.aux[i], self.obs[i], self.info_buf[i])
        delay = (options or {}).get("observation_delay_steps")
        self.delay.start(i, self.delay_steps if delay is None else
                         check_delay_steps("reset options observation_delay_steps", delay), self.obs[i])

    def set_state(self, i: int, x) -> None:
        """Put kite ``i`` (after its reset) in the plant state ``x`` (body velocity, NED position, body
        rates, quaternion; normalised) at its current time and rudder, and refresh its loads,
        observation and info; its tether twist counts from here. For constructed states (tests,
        what-if studies)."""
        if self.flows[i] is None:
            raise ValueError(f"set_state: kite {i} has not been reset")
        x = check_state(x)
        q = STATE.slice("quaternion")
        x[q] /= np.linalg.norm(x[q])
        self.kites[i, KS_PLANT_STATE] = x
        self.info_buf[i, I_REWARDS_START:I_REWARDS_END] = 0.0
        env_observe_one(self.kites[i], self.prm, self.surface, self.rows[i], self.modes[i],
                                 self.site_arrays, self.ep, self.work[i], self.aux[i], self.obs[i], self.info_buf[i])
        self.delay.start(i, int(self.delay.delay_steps[i]), self.obs[i])     # the delayed measurements count from here

    # --- stepping -------------------------------------------------------------------------------
    def step(self, actions: np.ndarray, parallel: bool) -> int:
        """Advance every kite one control period with its rudder command, ``actions (n,)`` float64 in
        [-1, 1] (the kernels clip); returns how many kites' episodes ended (terminated or
        truncated). A ``ValueError`` names a wrong shape or a non-finite command (the kernel checks
        them all before any kite moves)."""
        if not (type(actions) is np.ndarray and actions.dtype == _FLOAT64 and actions.shape == (self.n,)):
            raise ValueError(f"actions: expected a float64 array of shape ({self.n},), got "
                             f"{getattr(actions, 'dtype', type(actions).__name__)} {np.shape(actions)}")
        kernel = env_step_parallel if parallel else env_step_serial
        ended = kernel(actions, self.kites, self.prm, self.surface, self.rows, self.modes, self.site_arrays, self.ep,
                       self.work, self.aux, self.obs, self.info_buf, self.rewards, self.ends, self.truncs)
        if ended < 0:
            raise ValueError(f"actions: must be finite, got non-finite commands for kites "
                             f"{np.flatnonzero(~np.isfinite(actions)).tolist()}")
        if self.delay.active:
            self.delay.delay(self.obs, self.kites[:, KS_STEPS])
        return ended

    def single_step_args(self) -> tuple:
        """Arguments of :func:`kite_env.envs.step_kernel.env_step_single` for kite 0, after the action."""
        return (self.kites[0], self.prm, self.surface, self.rows[0], self.modes[0], self.site_arrays, self.ep,
                self.work[0], self.aux[0], self.obs[0], self.info_buf[0])

    # --- information ----------------------------------------------------------------------------
    def info(self, i: int) -> dict[str, Any]:
        """The info of kite ``i`` (python scalars), from the row the kernel wrote."""
        row = self.info_buf[i].tolist()
        out = dict(zip(_ROW_KEYS, row, strict=True))             # the row in the layout's order
        out["hydro_envelope_exceeded"] = row[I_HYDRO_ENVELOPE_EXCEEDED] != 0.0
        out["termination_reason"] = END_REASONS[self.ends[i]]
        out["truncation_reason"] = TRUNCATION_REASON if self.truncs[i] and not self.ends[i] else ""
        return out

    def infos(self, any_ended: bool = True) -> dict[str, np.ndarray]:
        """The infos of all kites as arrays, with gymnasium's ``_key`` masks: views of one fresh
        copy of the rows the kernel wrote (no array is shared with the batch). ``any_ended``
        False: no kite's episode has ended (every end reason is ``""``, not looked up)."""
        columns = self.info_buf.T.copy()               # a key's values contiguous
        out = dict(zip(_ROW_KEYS, columns, strict=True))          # the rows in the layout's order
        out["hydro_envelope_exceeded"] = columns[I_HYDRO_ENVELOPE_EXCEEDED] != 0.0
        if any_ended:
            out["termination_reason"] = _END_REASONS[self.ends]
            out["truncation_reason"] = _TRUNCATION_REASONS[(self.truncs & (self.ends == END_NONE)).view(np.uint8)]
        else:
            out["termination_reason"] = self._no_reasons.copy()
            out["truncation_reason"] = self._no_reasons.copy()
        out.update(dict.fromkeys(_INFO_MASK_KEYS, self._all_true.copy()))
        return out

    def copy_config(self) -> dict[str, Any]:
        return copy.deepcopy(self.config)


_ROW_KEYS = INFO.names                # the info's keys of the kernel's rows, in their order (one float each)
_FLOAT64 = np.dtype(np.float64)
_END_REASONS = np.array(END_REASONS, dtype=object)
_TRUNCATION_REASONS = np.array(["", TRUNCATION_REASON], dtype=object)
_INFO_MASK_KEYS = tuple(f"_{k}" for k in (*INFO_KEYS, "hydro_envelope_exceeded", *REWARD_KEYS,
                                          "power_reference_w", "termination_reason", "truncation_reason"))


def _one_of(options: dict, name: str, alias: str, where: str):
    """``options[name]`` or its alias, not both."""
    if name in options and alias in options:
        raise ValueError(f"{where}: give {name!r} or its alias {alias!r}, not both")
    return options.get(name, options.get(alias))


def _fixed_flow(given: dict) -> dict[str, Any]:
    """TidalFlow keywords of a reset's ``options["flow"]`` (see :meth:`KiteBatch.draw_scenario`)."""
    if not isinstance(given, dict):
        raise ValueError(f"reset options flow: expected a mapping, got {given!r}")
    aliases = {flow_key: key for key, (flow_key, _, _) in FLOW_RANGES.items() if flow_key != key}
    allowed = sorted(FLOW_RANGES) + sorted(aliases) + list(FLOW_FIXED) + ["site", "site_time_s"]
    out = {}
    for key, value in given.items():
        name = aliases.get(key, key)
        if name in FLOW_RANGES:
            if name != key and name in given:
                raise ValueError(f"reset options flow: give {name!r} or its alias {key!r}, not both")
            flow_key, lo, hi = FLOW_RANGES[name]
            out[flow_key] = check_number(f"reset options flow.{key}", value, lo, hi)
        elif key in FLOW_FIXED:
            out[key] = value
        else:
            raise ValueError(f"reset options flow: unknown key {key!r}; allowed: {allowed}")
    return out
