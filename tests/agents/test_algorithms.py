"""sb3-contrib's algorithms on the kite: ARS's batched candidates, recurrent states, the wall-clock
budget, core pinning."""

import copy
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

import torch as th  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize  # noqa: E402

from agents import load_policy  # noqa: E402
from agents.cli import train  # noqa: E402
from agents.rl.ars import VectorARS  # noqa: E402
from agents.rl.callbacks import TimeBudget  # noqa: E402
from agents.rl.vec_env import KiteVecEnv  # noqa: E402
from kite_env import TidalKiteEnv  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SHORT = {"episode_length_s": 8.0}
# a stall after 1 s below 4.5 x the flow speed: episodes end at different steps (an early end must not score)
STALLING = {**SHORT, "stall": {"alpha_deg": 25.0, "speed_ratio": 4.5, "time_s": 1.0}}


def ars_model(n_delta=2, per_candidate=None, policy="MlpPolicy", env_kwargs=SHORT, **kwargs):
    per_candidate = per_candidate or {"deep_green": 2, "ncsu_fullscale": 1}
    pop = 2 * n_delta
    venv = VecNormalize(VecMonitor(KiteVecEnv.make({d: n * pop for d, n in per_candidate.items()}, **env_kwargs)),
                        norm_reward=False)
    return VectorARS(policy, venv, n_delta=n_delta, seed=5, zero_policy=False,
                     policy_kwargs={"net_arch": [8]} if policy == "MlpPolicy" else None, **kwargs)


class Go(BaseCallback):
    def _on_step(self):
        return True


def go(model):
    cb = Go()
    cb.init_callback(model)
    return cb


def candidates(model, scale=0.3):
    gen = th.Generator().manual_seed(1)
    return model.weights + scale * th.randn(model.pop_size, model.n_params, generator=gen)


def test_ars_batched_actions_are_each_candidates_own_policy():
    """Kite j flies candidate j % pop: the vmapped forward pass against each candidate's weights
    loaded into a copy of the policy, one candidate at a time."""
    model = ars_model()
    weights = candidates(model)
    obs = np.random.default_rng(0).normal(size=(model.env.num_envs, 18)).astype(np.float32)
    got = model.candidate_actions(weights, obs)
    one = copy.deepcopy(model.policy)
    for j in range(len(obs)):
        one.load_from_vector(weights[j % model.pop_size].numpy())
        want, _ = one.predict(obs[j], deterministic=True)
        np.testing.assert_allclose(got[j], want, rtol=1e-5, atol=1e-6)


def test_ars_candidate_returns_are_single_env_flights_of_the_same_scenarios():
    """Every candidate flies the iteration's scenarios (common random numbers); its return is the
    sum of single-env episodes from those seeds under its policy, whatever the other kites do."""
    model = ars_model(env_kwargs=STALLING)
    model.env.training = False                               # fixed statistics: the flights can be replayed
    rms = model.env.obs_rms
    rms.mean, rms.var = np.linspace(-0.5, 0.5, 18), np.linspace(0.5, 2.0, 18)
    weights = candidates(model)
    model._setup_learn(total_timesteps=10**6)                 # the episode buffers of a run
    model._n_updates = 3
    seeds = model.episode_seeds()
    assert len(seeds) == 3 and len(set(seeds)) == 3
    returns = model.evaluate_candidates(weights, go(model), None).numpy()
    one = copy.deepcopy(model.policy)
    designs = ["deep_green", "deep_green", "ncsu_fullscale"]
    lengths = set()
    for c in range(model.pop_size):
        one.load_from_vector(weights[c].numpy())
        total = 0.0
        for design, seed in zip(designs, seeds, strict=True):
            env = TidalKiteEnv(design=design, **STALLING)
            obs, _ = env.reset(seed=seed)
            done = False
            steps = 0
            while not done:
                action, _ = one.predict(model.env.normalize_obs(obs), deterministic=True)
                obs, r, term, trunc, _ = env.step(action)
                total += float(np.float32(r))
                done = term or trunc
                steps += 1
            lengths.add(steps)
        assert returns[c] == pytest.approx(total, rel=1e-4), c
    assert len(lengths) > 1                                   # some episodes ended before others
    # the same weights for every candidate: the same scenarios give the same returns, to float32's
    # rounding (a batched matmul may round a row's last bit by its place in the batch, a BLAS
    # kernel's choice that differs by CPU; a few ulps of a float32 return)
    same = model.evaluate_candidates(weights[:1].repeat(model.pop_size, 1), go(model), None).numpy()
    np.testing.assert_allclose(same, np.full(model.pop_size, same[0]), rtol=1e-6, atol=0.0)
    assert same[0] == pytest.approx(returns[0], rel=1e-6)


def test_ars_stops_after_the_iteration_in_which_a_callback_asks():
    class StopNow(BaseCallback):
        def _on_step(self):
            return False

    model = ars_model()
    model.learn(total_timesteps=20 * model.env.num_envs * 80, callback=StopNow())
    assert model._n_updates == 1 and 0 < model.num_timesteps <= model.env.num_envs * 80


def test_ars_resumes_from_its_saved_weights(tmp_path):
    model = ars_model(policy="LinearPolicy")
    model.weights = candidates(model)[0]
    model.policy.load_from_vector(model.weights.numpy())
    model.save(tmp_path / "ars.zip")
    loaded = VectorARS.load(tmp_path / "ars.zip", env=model.env)
    np.testing.assert_array_equal(loaded.weights.numpy(), model.weights.numpy())


def test_recurrent_policy_keeps_its_lstm_state_through_predict(tmp_path):
    """load_policy's RecurrentPPO threads its LSTM states as SB3's predict does (the same actions as
    the model with its own states, and not those of a policy that forgets); episode_start clears them."""
    out = tmp_path / "lstm"
    assert train.main(["--algo", "recurrentppo", "--config", str(ROOT / "configs/train/recurrentppo.toml"),
                       "--total-timesteps", "256", "--out", str(out), "--no-progress", "--hyperparams", "n_steps=64",
                       "batch_size=64", "n_epochs=1", "designs={deep_green=2}",
                       "eval={suite='quick',freq_steps=1000000000}",
                       "policy_kwargs={lstm_hidden_size=16,net_arch={pi=[16],vf=[16]},log_std_init=-1.0}"]) == 0
    policy = load_policy(out)
    model = policy.model
    env = TidalKiteEnv(**SHORT)
    obs, _ = env.reset(seed=4)
    ours = theirs = None
    forgetful = []
    start = np.array([True])
    for _ in range(40):
        a, ours = policy.predict(obs, ours, episode_start=start)
        b, theirs = model.predict(policy.normalize(obs), state=theirs, episode_start=start, deterministic=True)
        c, _ = policy.predict(obs, None, episode_start=np.array([True]))
        np.testing.assert_allclose(a, np.clip(b, -1, 1), rtol=1e-6)
        forgetful.append(float(np.max(np.abs(a - c))))
        start = np.array([False])
        obs, *_ = env.step(a)
    assert max(forgetful) > 1e-4
    assert isinstance(ours, tuple) and ours[0].shape == (1, 1, 16)
    cleared, _ = policy.predict(obs, ours, episode_start=np.array([True]))
    fresh, _ = policy.predict(obs, None, episode_start=np.array([True]))
    np.testing.assert_array_equal(cleared, fresh)


@pytest.mark.parametrize("clock", ["wall", "cpu"])
def test_time_budget_stops_the_run_and_saves_it_with_its_totals(tmp_path, clock):
    out = tmp_path / "budget"
    assert train.main(["--algo", "ppo", "--config", str(ROOT / "configs/train/ppo_scratch.toml"),
                       "--total-timesteps", "1e5", "--time-budget-min", "0.15", "--budget-clock", clock, "--out",
                       str(out), "--no-progress", "--hyperparams", "n_steps=64", "batch_size=64", "n_epochs=1",
                       "designs={deep_green=2}", "eval={suite='quick',freq_steps=1000000000}"]) == 0
    meta = json.loads((out / "policy.json").read_text())
    assert meta["stopped_by"] == "time_budget" and meta["time_budget_min"] == 0.15 and meta["budget_clock"] == clock
    assert 0 < meta["timesteps"] < 1e5
    # not before the budget; how soon after it is TimeBudget's own test (wall-clock time here
    # depends on the machine's load)
    spent = meta["wall_clock_s"] if clock == "wall" else meta["cpu_time_s"]
    assert spent >= 9.0 and meta["cpu_time_s"] <= meta["wall_clock_s"] + 1.0
    assert meta["env_steps_per_s"] == pytest.approx(meta["timesteps"] / meta["wall_clock_s"])
    assert len(meta["load_average_start"]) == 3 and len(meta["load_average_end"]) == 3
    load_policy(out)                                          # saved with its statistics


class FakeClock:
    """A run clock that reads what the test sets."""

    def __init__(self):
        self.wall, self.cpu = 0.0, 0.0

    def wall_s(self):
        return self.wall

    def cpu_s(self):
        return self.cpu


@pytest.mark.parametrize("kind", ["wall", "cpu"])
def test_time_budget_stops_at_the_first_step_its_clock_reaches_the_budget(kind):
    clock = FakeClock()
    budget = TimeBudget(10.0, kind, clock)
    other = "cpu" if kind == "wall" else "wall"
    for step, seconds in enumerate([0.0, 5.0, 9.999]):
        setattr(clock, kind, seconds)
        setattr(clock, other, 100.0)               # the other clock never counts
        budget.num_timesteps = step
        assert budget._on_step() and budget.stopped_at is None
    setattr(clock, kind, 10.0)
    budget.num_timesteps = 3
    assert not budget._on_step() and budget.stopped_at == 3


def test_runs_are_pinned_to_the_cores_asked():
    code = ("import os, sys; from agents.cli.resources import pin_to_cpus; pin_to_cpus(sys.argv[1]); "
            "print(sorted(os.sched_getaffinity(0)))")
    import os

    core = min(os.sched_getaffinity(0))
    done = subprocess.run([sys.executable, "-c", code, str(core)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == f"[{core}]"
    bad = subprocess.run([sys.executable, "-c", code, "9999"], capture_output=True, text=True, timeout=60)
    assert bad.returncode != 0 and "--cpu: [9999] is not a subset of this process's cores" in bad.stderr
