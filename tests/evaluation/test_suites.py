"""The benchmark's suite files: each loads, and each scenario's options make an env that resets
(a bad option would otherwise surface only when a benchmark reaches that scenario); the headroom
suite is its nominal suite with one degradation per scenario."""

import functools
from pathlib import Path

import pytest

import kite_env.evaluation.scenarios as scenarios_module
from kite_env import TidalKiteEnv
from kite_env._config import configs_dir
from kite_env.evaluation.benchmark import load_suite, scenario_env_kwargs, scenario_options

SUITES = sorted(p.stem for p in (Path(configs_dir()) / "benchmark").glob("*.toml"))


@pytest.mark.parametrize("suite", SUITES)
def test_every_suite_loads_and_each_scenario_makes_an_env_that_resets(suite, monkeypatch):
    # a design read once per name (a frozen KiteDesign; its overrides are still applied per scenario)
    monkeypatch.setattr(scenarios_module, "load_design", _load_design_once)
    scenarios = load_suite(suite)
    assert len({sc["name"] for sc in scenarios}) == len(scenarios)          # names key the results
    for sc in scenarios:
        env = TidalKiteEnv(**scenario_env_kwargs(sc))
        obs, info = env.reset(seed=int(sc.get("seed", 0)), options=scenario_options(sc))
        assert env.observation_space.contains(obs), sc["name"]
        assert env.max_episode_steps * env.batch.dt == pytest.approx(sc.get("duration_s", 300.0))


_load_design_once = functools.lru_cache(scenarios_module.load_design)


def test_the_headroom_suite_is_its_nominal_suite_with_one_degradation_each():
    degraded = load_suite("headroom")
    nominal = {sc["name"]: sc for sc in load_suite("headroom_nominal")}
    assert {f"{sc['name']}-nominal" for sc in degraded} == set(nominal) and 8 <= len(degraded) <= 16
    for sc in degraded:
        twin = nominal[f"{sc['name']}-nominal"]
        assert not {"design_scale", "env"} & set(twin), twin["name"]        # the nominal flight: nothing changed
        changes = {k for k in sc if k != "name" and sc.get(k) != twin.get(k)}
        assert len(changes) == 1 and changes <= {"design_scale", "env"}, (sc["name"], changes)
        if "env" in sc:
            assert set(sc["env"]) == {"observation"}, sc["name"]             # what the controller sees, only
