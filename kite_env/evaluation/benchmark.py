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
the reset state, and samples 1..n, the states after each control period. An episode is scheduled
for its scenario's ``duration_s`` (the env truncates there) and may end earlier; the headline
figures count it over the scheduled time, zero after an early end, so that a crash never flatters
a policy. Metrics:

* ``energy_j`` and ``energy_kwh``: the electrical energy, the sum of the power samples flown times
  the control period;
* ``flown_duration_s``, ``scheduled_duration_s`` and ``flown_fraction`` (their ratio, 1 for an
  episode that flew to its time limit);
* ``mean_power_w``: the energy over the scheduled duration
  (:func:`~kite_env.evaluation.metrics.scheduled_mean_power_w`, which the power curve shares), so
  ``mean_power_w * scheduled_duration_s == energy_j``; ``mean_power_flown_w`` the mean over the
  time flown only (equal for an episode that was not cut short);
* ``flow_speed_m_s`` (the cube mean of the mean flow speed at the kite over the time flown),
  ``loyd_power_w`` (Loyd's limit at that speed) and ``loyd_efficiency`` (``mean_power_w`` over it:
  the scheduled time, like the power);
* ``cycles`` (complete figure eights, from the alternation of the turn direction),
  ``path_error_rms_deg`` (RMS great-circle distance to the env's reference figure eight) and
  ``envelope_exceeded_fraction`` (time with the response surface clamped: power earned there is a
  flaw of the model, not of the flying), averages over the time flown;
* ``peak_tension_n``, ``rudder_travel_rad``, ``min_depth_m``/``max_depth_m``, over all samples;
* ``return``, ``terminated``, ``truncated`` and ``termination_reason``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from kite_env.envs.layout import KS_PLANT_STATE
from kite_env.envs.tidal_kite_env import TidalKiteEnv
from kite_env.evaluation.executor import get_executor
from kite_env.evaluation.metrics import (
    AGGREGATE,
    SWING_RAD,
    aggregate,
    count_cycles,
    episode_metrics,
    path_error_deg,
    scheduled_mean_power_w,
    trajectory_record,
)
from kite_env.evaluation.scenarios import (
    SCENARIO_KEYS,
    check_scenario,
    load_suite,
    scenario_env_kwargs,
    scenario_flow,
    scenario_options,
)
from kite_env.plant.layout import STATE_SIZE
from kite_env.plant.simulation import Trajectory

# the harness's names, importable from here (scenarios and metrics live in their own modules)
__all__ = ["run_episode", "run_suite", "agent_for_design", "agent_hold_steps", "load_suite", "check_scenario",
           "scenario_flow", "scenario_env_kwargs", "scenario_options", "SCENARIO_KEYS", "episode_metrics",
           "trajectory_record", "scheduled_mean_power_w", "aggregate", "AGGREGATE", "count_cycles", "path_error_deg",
           "SWING_RAD"]


def agent_for_design(agent, design: str):
    """The agent that flies a kite of ``design`` (a name): ``agent.for_design(design)`` for an agent
    built on each design's baseline, the agent itself if it has ``predict``, else ``agent(design)``
    (a callable ``design name -> agent``)."""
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
    env over the scenario's own (a scenario's sensors and delay hold for every agent), and the env
    measures the same either way; its ``control_period_s`` sets how long it holds an
    action (:func:`agent_hold_steps`)."""
    sc = check_scenario(dict(scenario))
    kwargs = scenario_env_kwargs(sc)
    ctl = agent_for_design(agent, kwargs["design"].name)
    if getattr(ctl, "observation", None):          # over the scenario's own (its sensors, its delay)
        kwargs["observation"] = {**kwargs.get("observation", {}), **ctl.observation}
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
    xs = np.zeros((n + 1, STATE_SIZE))
    auxs = np.zeros((n + 1, b.aux.shape[1]))
    cmds = np.zeros(n + 1)
    xs[0], auxs[0] = b.kites[0, KS_PLANT_STATE], b.aux[0]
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
        xs[k], auxs[k], cmds[k - 1] = b.kites[0, KS_PLANT_STATE], b.aux[0], float(np.ravel(action)[0])
        reason = info["termination_reason"]
    cmds[k] = cmds[k - 1] if k else 0.0
    rec = {key: v[: k + 1] for key, v in rec.items()}
    design = env.design
    path = env.batch.paths[0]
    out = {"scenario": sc.get("name", ""),
           **episode_metrics(rec, design, path, env.batch.dt, env.batch.flows[0].water_depth_m, terminated, truncated,
                             reason, scheduled_s=env.batch.max_steps * env.batch.dt)}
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


def run_suite(agent, suite: str | Path | Iterable[dict], progress: Callable | None = None,
              keep_trajectories: bool = False, executor=None) -> list[dict]:
    """:func:`run_episode` over a suite (a name in ``configs/benchmark/``, a path, or scenarios).

    ``executor`` says where the episodes run (:mod:`kite_env.evaluation.executor`: local processes by default,
    ``"serial"`` in this process on ``agent`` itself, ``"ray"``); in worker processes each episode
    gets its own copy of ``agent``, so the results are the same bits whatever the executor for an
    agent that keeps no state between episodes. ``progress(scenario)`` is called as each one completes.
    """
    scenarios = load_suite(suite) if isinstance(suite, str | Path) else [check_scenario(dict(s)) for s in suite]
    return get_executor(executor).map(_suite_episode, agent, [(sc, keep_trajectories) for sc in scenarios],
                                      None if progress is None else lambda i: progress(scenarios[i]))


def _suite_episode(agent, item: tuple[dict, bool]) -> dict[str, Any]:
    scenario, keep_trajectory = item
    return run_episode(agent, scenario, keep_trajectory=keep_trajectory)
