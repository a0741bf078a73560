"""Benchmark scenarios and suites (:doc:`/benchmark`): a scenario's keys, a suite file's scenarios,
and what a scenario makes of the env (its keywords and reset options)."""

from __future__ import annotations

import copy
import inspect
from pathlib import Path
from typing import Any

from kite_env._config import load_toml, merge_free, resolve_config
from kite_env.design.kite_design import load_design, scaled_overrides
from kite_env.envs.batch import FLOW_RANGES, has_turbine
from kite_env.flow.tidal_flow import TidalFlow

SCENARIO_KEYS = {"name", "design", "flow", "depth", "duration_s", "seed", "env", "design_scale"}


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
