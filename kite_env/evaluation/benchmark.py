"""One benchmark harness for every controller (:doc:`/benchmark`).

A scenario is a dict: ``{"design": "deep_green", "flow": {...TidalFlow keywords...}, "depth": 50.0,
"duration_s": 300.0, "seed": 3}`` (optionally ``"env": {...env keywords...}`` and ``"name"``); a suite
a list of them, or the name of a TOML file in ``configs/benchmark/``. An agent is anything with
SB3's ``predict(obs, state, episode_start, deterministic) -> (action, state)``, or a callable
``design_name -> agent`` for suites that span designs, or an agent with ``for_design(name)`` (one
built on each design's baseline).

A scenario's ``flow`` holds TidalFlow keywords; what it leaves out takes TidalFlow's defaults (no
shear, 10 s turbulence time scale, ...), not the env's random draws, so a suite file fixes its
scenarios; only the turbulence seed, if not given, comes from the scenario's ``seed``.

The harness owns the metrics (every script reports these). An episode's record holds sample 0,
the reset state, and samples 1..n, the states after each control period. Averages are over the
time flown, samples 1..n; extremes (peak tension, depths) over all samples. Metrics:
``mean_power_w``, ``energy_kwh``, ``flow_speed_m_s`` (the cube mean of the mean flow speed at the
kite), ``loyd_power_w`` (Loyd's limit at that speed) and ``loyd_efficiency`` (their ratio),
``cycles`` (complete figure eights, from the alternation of the turn direction),
``path_error_rms_deg`` (RMS great-circle distance to the env's reference figure eight),
``peak_tension_n``, ``rudder_travel_rad``, ``min_depth_m``/``max_depth_m``,
``envelope_exceeded_fraction`` (time with the response surface clamped: power earned there is a
flaw of the model, not of the flying), ``return``, ``terminated``, ``truncated`` and
``termination_reason``.
"""

from __future__ import annotations

import copy
import inspect
import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from kite_env._config import load_toml, merge_free, resolve_config
from kite_env.design.kite_design import load_design, scaled_overrides
from kite_env.design.trim import glide_figures, loyd_power_w
from kite_env.envs.batch import FLOW_RANGES, has_turbine
from kite_env.envs.figure_eight import FigureEight
from kite_env.envs.tidal_kite_env import TidalKiteEnv
from kite_env.evaluation.executor import get_executor
from kite_env.flow.tidal_flow import TidalFlow, mean_flow_t
from kite_env.plant.simulation import Trajectory

SCENARIO_KEYS = {"name", "design", "flow", "depth", "duration_s", "seed", "env", "design_scale"}
SWING_RAD = math.radians(150.0)     # a turn of the course must exceed this to count as a lobe


def count_cycles(course_rad: np.ndarray, swing_rad: float = SWING_RAD) -> int:
    """Complete figure-eight cycles in a course history.

    A figure eight turns one way round one lobe and the other way round the other, so its
    unwrapped course swings back and forth (by about 270 deg per lobe for a lemniscate). A swing
    ends where the course reverses and then moves back by at least ``swing_rad``; two swings make
    a cycle, and the last swing counts once it has gone ``swing_rad`` past its start. A circle
    (always the same way round) makes no cycle.
    """
    u = np.unwrap(np.asarray(course_rad, dtype=float))
    if u.size < 2:
        return 0
    reversals = 0
    trend = 0
    hi = lo = ext = u[0]
    for v in u[1:]:
        if trend == 0:
            hi, lo = max(hi, v), min(lo, v)
            if v - lo > swing_rad:
                trend, ext = 1, v
            elif hi - v > swing_rad:
                trend, ext = -1, v
        elif trend == 1:
            if v > ext:
                ext = v
            elif ext - v > swing_rad:
                reversals, trend, ext = reversals + 1, -1, v
        else:
            if v < ext:
                ext = v
            elif v - ext > swing_rad:
                reversals, trend, ext = reversals + 1, 1, v
    return (reversals + 1) // 2 if trend != 0 else 0


def path_error_deg(azimuth: np.ndarray, elevation: np.ndarray, path: FigureEight, samples: int = 3600) -> np.ndarray:
    """Great-circle distance (deg) from each sample to the nearest of ``samples`` points of the path
    (resolution: half their spacing, under 0.03 deg for a 60 x 24 deg figure eight)."""
    p = path.points(samples)
    sp, cp = np.sin(p[:, 1]), np.cos(p[:, 1])
    az, el = np.asarray(azimuth, dtype=float), np.asarray(elevation, dtype=float)
    out = np.empty(az.shape)
    for i in range(0, az.size, 256):
        lam, phi = az[i:i + 256, None], el[i:i + 256, None]
        c = np.sin(phi) * sp + np.cos(phi) * cp * np.cos(lam - p[None, :, 0])
        out[i:i + 256] = np.arccos(np.clip(c, -1.0, 1.0)).min(axis=1)
    return np.degrees(out)


def load_suite(name_or_path: str | Path) -> list[dict]:
    """The scenarios of a suite file (``[defaults]`` merged into each ``[[scenarios]]``)."""
    path = resolve_config(name_or_path, "benchmark")
    cfg = load_toml(path)
    defaults = cfg.get("defaults", {})
    out = []
    for i, sc in enumerate(cfg.get("scenarios", [])):
        merged = {**copy.deepcopy(defaults), **sc}
        if isinstance(defaults.get("flow"), dict) and isinstance(sc.get("flow"), dict):
            merged["flow"] = {**defaults["flow"], **sc["flow"]}
        merged.setdefault("name", f"{path.stem}-{i:02d}")
        out.append(check_scenario(merged))
    if not out:
        raise ValueError(f"{path}: no [[scenarios]]")
    return out


def check_scenario(sc: dict) -> dict:
    unknown = set(sc) - SCENARIO_KEYS
    if unknown:
        raise ValueError(f"scenario {sc.get('name', '?')}: unknown keys {sorted(unknown)}; "
                         f"allowed {sorted(SCENARIO_KEYS)}")
    for key in ("design", "flow", "depth"):
        if key not in sc:
            raise ValueError(f"scenario {sc.get('name', '?')}: missing {key!r}")
    return sc


def scenario_flow(sc: dict) -> dict[str, Any]:
    """The reset's ``options["flow"]`` of a scenario: its flow, completed with TidalFlow's defaults
    for every quantity the env would otherwise draw (not the turbulence seed)."""
    defaults = inspect.signature(TidalFlow).parameters
    given = dict(sc["flow"])
    drawn = {flow_key for key, (flow_key, _, _) in FLOW_RANGES.items() if key not in given}
    return {**{k: defaults[k].default for k in drawn if k not in given}, **given}


def scenario_env_kwargs(sc: dict) -> dict[str, Any]:
    """The env keywords of a scenario: its ``env`` table, the task ``track`` for a design without a
    turbine (the power reward needs one), its duration as the episode length, and its
    ``design_scale`` (factors on the design's fields, :func:`kite_env.design.kite_design.scaled_overrides`)
    merged into the ``design_overrides``. The design given is the nominal one; the agent is made
    for it (by its name), so a scaled kite is a model mismatch to the agent."""
    design = load_design(sc["design"])
    env = copy.deepcopy(sc.get("env", {}))
    if sc.get("design_scale"):
        env["design_overrides"] = merge_free(env.get("design_overrides", {}),
                                              scaled_overrides(design, sc["design_scale"]))
    return {"design": design, "task": "power" if has_turbine(design) else "track",
            "episode_length_s": float(sc.get("duration_s", 300.0)), **env}


def scenario_options(sc: dict) -> dict[str, Any]:
    """The reset options of a scenario."""
    return {"flow": scenario_flow(sc), "start_depth_m": float(sc["depth"])}


def _agent_for(agent, design: str):
    if hasattr(agent, "for_design"):          # an agent built on a design's baseline (agents.rl.residual)
        return agent.for_design(design)
    return agent if hasattr(agent, "predict") else agent(design)


def agent_hold_steps(ctl, dt: float) -> int:
    """Control periods of the env over which an agent holds its action: its ``control_period_s`` (a
    policy trained at a longer period, e.g. 0.2 s, flies the benchmark's 0.1 s env as it learnt:
    deciding every second step, zero-order hold between) over the env's, a whole number."""
    period = float(getattr(ctl, "control_period_s", None) or dt)
    hold = round(period / dt)
    if hold < 1 or abs(hold * dt - period) > 1e-9 * period:
        raise ValueError(f"control_period_s: the agent's {period} s is not a whole number of the env's {dt} s periods")
    return hold


def run_episode(agent, scenario: dict, keep_trajectory: bool = False) -> dict[str, Any]:
    """Fly one scenario with an agent and measure it; see the module docstring. An agent's
    ``observation`` options (e.g. ``{"path": True}``, what a policy was trained to see) reach the
    env, which measures the same either way; its ``control_period_s`` sets how long it holds an
    action (:func:`agent_hold_steps`)."""
    sc = check_scenario(dict(scenario))
    kwargs = scenario_env_kwargs(sc)
    ctl = _agent_for(agent, kwargs["design"].name)
    if getattr(ctl, "observation", None):
        kwargs["observation"] = ctl.observation
    env = TidalKiteEnv(**kwargs)
    hold = agent_hold_steps(ctl, env.batch.dt)
    obs, info = env.reset(seed=int(sc.get("seed", 0)), options=scenario_options(sc))
    n = env.batch.max_steps
    rec = {k: np.zeros(n + 1) for k in ("t_s", "azimuth", "elevation", "course", "power_w", "tension_n",
                                         "rudder_rad", "depth_m", "flow_speed_m_s", "reward", "envelope")}

    def record(k, o, inf, r):
        rec["t_s"][k] = inf["t_s"]
        rec["azimuth"][k] = o[0]
        rec["elevation"][k] = o[1]
        rec["course"][k] = math.atan2(o[4], o[5])
        rec["power_w"][k] = inf["power_w"]
        rec["tension_n"][k] = inf["tension_n"]
        rec["rudder_rad"][k] = inf["rudder_rad"]
        rec["depth_m"][k] = inf["depth_m"]
        rec["flow_speed_m_s"][k] = inf["flow_speed_m_s"]
        rec["reward"][k] = r
        rec["envelope"][k] = inf["hydro_envelope_exceeded"]

    record(0, obs, info, 0.0)
    b = env.batch
    xs = np.zeros((n + 1, 13))
    auxs = np.zeros((n + 1, b.aux.shape[1]))
    cmds = np.zeros(n + 1)
    xs[0], auxs[0] = b.kites[0, :13], b.aux[0]
    state = None
    terminated = truncated = False
    k = 0
    reason = ""
    while not (terminated or truncated):
        if k % hold == 0:
            action, state = ctl.predict(obs, state, episode_start=np.array([k == 0]), deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        k += 1
        record(k, obs, info, reward)
        xs[k], auxs[k], cmds[k - 1] = b.kites[0, :13], b.aux[0], float(np.ravel(action)[0])
        reason = info["termination_reason"]
    cmds[k] = cmds[k - 1] if k else 0.0
    rec = {key: v[: k + 1] for key, v in rec.items()}
    design = env.design
    path = env.batch.paths[0]
    out = {"scenario": sc.get("name", ""),
           **episode_metrics(rec, design, path, env.batch.dt, env.batch.flows[0].water_depth_m, terminated, truncated,
                             reason)}
    if keep_trajectory:
        flow = env.batch.flows[0]
        plant_traj = Trajectory(rec["t_s"], xs[: k + 1], rec["rudder_rad"],
                                cmds[: k + 1] * design.rudder.max_deflection_rad,
                                auxs[: k + 1], flow.water_depth_m, flow.mean_direction_rad(0.0),
                                [{"t": float(rec["t_s"][-1]), "kind": reason, "message": reason, "count": 1}]
                                if terminated else [],
                                {"design": design.name, "flow": repr(flow), "dt": env.batch.dt})
        out["trajectory"] = {**rec, "path": path, "radius_m": design.sphere_radius_m, "plant": plant_traj}
    env.close()
    return out


def trajectory_record(traj: Trajectory, flow: TidalFlow) -> dict[str, np.ndarray]:
    """The record :func:`episode_metrics` takes, of a plant :class:`Trajectory` in ``flow`` (the
    mean flow speed at the kite from the flow itself; no rewards)."""
    sphere = traj.sphere
    loads = traj.loads
    row, _, sv, st, sh = flow.arrays()
    speed = np.array([mean_flow_t(float(t), float(z), row, sv, st, sh)[6] for t, z in zip(traj.t, traj.x[:, 5],
                                                                                          strict=True)])
    return {"t_s": traj.t, "azimuth": sphere["azimuth"], "elevation": sphere["elevation"], "course": sphere["course"],
            "power_w": loads["power_w"], "tension_n": loads["tension_n"], "rudder_rad": traj.rudder,
            "depth_m": loads["depth_m"], "flow_speed_m_s": speed, "reward": np.zeros(len(traj.t)),
            "envelope": loads["hydro_envelope_exceeded"].astype(float)}


def episode_metrics(rec: dict[str, np.ndarray], design, path: FigureEight, dt: float, water_depth_m: float,
                    terminated: bool, truncated: bool, reason: str) -> dict[str, Any]:
    """The metrics of a recorded episode (see the module docstring): ``rec`` holds per-sample
    ``t_s``, ``azimuth``, ``elevation``, ``course`` (rad), ``power_w``, ``tension_n``, ``rudder_rad``,
    ``depth_m``, ``flow_speed_m_s``, ``reward`` and ``envelope`` (1 where the response surface was
    clamped); sample 0 is the reset."""
    steps = len(rec["t_s"]) - 1
    flown = slice(1, None)
    power = rec["power_w"][flown]
    mean_power = float(np.mean(power)) if steps else 0.0
    v_cube = float(np.mean(rec["flow_speed_m_s"][flown] ** 3)) ** (1.0 / 3.0) if steps else 0.0
    loyd = float(loyd_power_w(design, v_cube, glide_figures(design)))
    errors = path_error_deg(rec["azimuth"][flown], rec["elevation"][flown], path)
    return {
        "design": design.name,
        "flow_speed_m_s": v_cube,
        "duration_s": float(rec["t_s"][-1]),
        "mean_power_w": mean_power,
        "energy_kwh": float(np.sum(power) * dt / 3.6e6),
        "loyd_power_w": loyd,
        "loyd_efficiency": mean_power / loyd if loyd > 0 else 0.0,
        "cycles": count_cycles(rec["course"]),
        "path_error_rms_deg": float(np.sqrt(np.mean(errors**2))) if steps else 0.0,
        "peak_tension_n": float(rec["tension_n"].max()),
        "breaking_load_n": design.tether.breaking_load_n,
        "rudder_travel_rad": float(np.sum(np.abs(np.diff(rec["rudder_rad"])))),
        "min_depth_m": float(rec["depth_m"].min()),
        "max_depth_m": float(rec["depth_m"].max()),
        "water_depth_m": float(water_depth_m),
        "envelope_exceeded_fraction": float(np.mean(rec["envelope"][flown])) if steps else 0.0,
        "return": float(np.sum(rec["reward"])),
        "terminated": bool(terminated),
        "truncated": bool(truncated),
        "termination_reason": reason,
    }


def run_suite(agent, suite: str | Path | Iterable[dict], progress: Callable | None = None,
              keep_trajectories: bool = False, executor=None) -> list[dict]:
    """:func:`run_episode` over a suite (a name in ``configs/benchmark/``, a path, or scenarios).

    ``executor`` says where the episodes run (:mod:`kite_env.evaluation.executor`: local processes by default,
    ``"serial"``, ``"ray"``); each episode gets its own copy of ``agent``, so the results are the
    same bits whatever the executor. ``progress(scenario)`` is called as each one completes.
    """
    scenarios = load_suite(suite) if isinstance(suite, str | Path) else [check_scenario(dict(s)) for s in suite]
    return get_executor(executor).map(_suite_episode, agent, [(sc, keep_trajectories) for sc in scenarios],
                                      None if progress is None else lambda i: progress(scenarios[i]))


def _suite_episode(agent, item: tuple[dict, bool]) -> dict[str, Any]:
    scenario, keep_trajectory = item
    return run_episode(agent, scenario, keep_trajectory=keep_trajectory)


AGGREGATE = ("mean_power_w", "loyd_efficiency", "cycles", "path_error_rms_deg", "peak_tension_n",
             "rudder_travel_rad", "envelope_exceeded_fraction")


def aggregate(results: list[dict]) -> dict[str, Any]:
    """Means over the scenarios, the termination rate and the reasons."""
    out: dict[str, Any] = {k: float(np.mean([r[k] for r in results])) for k in AGGREGATE}
    out["peak_tension_max_n"] = float(max(r["peak_tension_n"] for r in results))
    out["min_cycles"] = int(min(r["cycles"] for r in results))
    out["termination_rate"] = float(np.mean([r["terminated"] for r in results]))
    reasons: dict[str, int] = {}
    for r in results:
        if r["terminated"]:
            reasons[r["termination_reason"]] = reasons.get(r["termination_reason"], 0) + 1
    out["termination_reasons"] = reasons
    out["scenarios"] = len(results)
    return out

