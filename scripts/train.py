"""Train a rudder policy on TidalKite-v0 with Stable-Baselines3.

    python scripts/train.py --algo ppo --config configs/train/ppo.toml [--total-timesteps N] [--seed S]
                            [--resume runs/.../model.zip] [--threads 1] [--hyperparams n_steps=64 ...]

Hyperparameters are RL-Zoo style, keyed by the env id (TOML, like every config here). The
training VecEnv is the SB3 adapter over native vector envs (``agents.sb3_vec.KiteVecEnv``, kites
of each design in ``designs``), wrapped in ``VecMonitor`` and ``VecNormalize`` (whose statistics
are saved beside every model). ``EvalCallback`` evaluates on a fixed benchmark suite (the same
scenarios as ``scripts/benchmark.py``), keeps the best model with its statistics, and
``CheckpointCallback`` saves checkpoints; TensorBoard logs and a progress bar. One torch thread
unless ``--threads`` says otherwise. Runs go under ``runs/`` (ignored by git) unless ``--out``.
With a ``behaviour_cloning`` table PPO starts from the baseline's behaviour by DAgger
(``agents.imitation``): the baseline flies the training kites for ``teacher_steps`` vector steps,
its observations set the normaliser and the policy's action mean is fitted to its actions, then
``rounds`` of the policy flying with the baseline labelling. With a ``residual`` table the policy
learns a correction to the baseline instead (``agents.residual``: the rudder command is the
baseline's plus ``scale`` times the policy's, and the policy sees the baseline's command). With
``critic_warmup_fraction`` PPO trains the critic first (clip 0.005 for that fraction of the run).
The reported wall-clock time includes the warm start.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
import tomllib
from pathlib import Path

ENV_ID = "TidalKite-v0"
META_KEYS = ("n_timesteps", "policy", "designs", "env_kwargs", "normalize", "eval", "checkpoint_freq_steps",
             "behaviour_cloning", "residual", "critic_warmup_fraction")


def parse_overrides(items: list[str]) -> dict:
    out = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"--hyperparams: expected key=value, got {item!r}")
        key, value = item.split("=", 1)
        try:
            out[key] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = value
    return out


class _warm_clip:                              # noqa: N801 - a schedule, called like a function
    """PPO clip range: 0.005 for the first ``fraction`` of the run, then ``clip`` (picklable)."""

    def __init__(self, clip: float, fraction: float):
        self.clip, self.fraction = clip, fraction

    def __call__(self, progress_remaining: float) -> float:
        return 0.005 if progress_remaining > 1.0 - self.fraction else self.clip


def policy_kwargs(raw: dict) -> dict:
    import torch

    kw = dict(raw)
    if "activation_fn" in kw:
        kw["activation_fn"] = getattr(torch.nn, kw["activation_fn"])
    return kw


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algo", required=True, choices=("ppo", "sac", "td3"))
    ap.add_argument("--config", type=Path, required=True)
    ap.add_argument("--total-timesteps", type=float, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resume", type=Path, default=None, help="a model.zip to continue (its vecnormalize.pkl beside)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    ap.add_argument("--hyperparams", nargs="*", default=[], help="key=value overrides (TOML values)")
    ap.add_argument("--out", type=Path, default=None, help="run directory (default runs/<algo>_s<seed>_<time>)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)

    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from agents.sb3 import META_FILE, NORMALIZE_FILE
    from agents.sb3_vec import KiteVecEnv
    from kite_env.benchmark import load_suite

    torch.set_num_threads(args.threads)
    with open(args.config, "rb") as f:
        all_cfg = tomllib.load(f)
    if ENV_ID not in all_cfg:
        raise SystemExit(f"{args.config}: no [\"{ENV_ID}\"] table (hyperparameters are keyed by the env id)")
    cfg = {**all_cfg[ENV_ID], **parse_overrides(args.hyperparams)}
    hyper = {k: v for k, v in cfg.items() if k not in META_KEYS}
    if "policy_kwargs" in hyper:
        hyper["policy_kwargs"] = policy_kwargs(hyper["policy_kwargs"])
    total = int(args.total_timesteps if args.total_timesteps is not None else cfg["n_timesteps"])
    designs = cfg.get("designs", {"deep_green": 16})
    env_kwargs = cfg.get("env_kwargs", {})
    run = args.out or Path("runs") / f"{args.algo}_s{args.seed}_{time.strftime('%Y%m%d-%H%M%S')}"
    run.mkdir(parents=True, exist_ok=True)

    residual = cfg.get("residual")
    if residual is not None and cfg.get("behaviour_cloning"):
        raise SystemExit("residual and behaviour_cloning: choose one warm start")

    def with_residual(v):
        from agents.residual import ResidualVecEnv

        return v if residual is None else ResidualVecEnv(v, float(residual["scale"]), env_kwargs)

    venv = KiteVecEnv.make(designs, **env_kwargs)
    venv.seed(args.seed)
    venv = with_residual(VecMonitor(venv, filename=str(run / "monitor.csv")))
    if args.resume:
        venv = VecNormalize.load(str(args.resume.parent / NORMALIZE_FILE), venv)
        venv.training = True
    else:
        venv = VecNormalize(venv, **cfg.get("normalize", {}))
    algo = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[args.algo]
    if args.resume:
        model = algo.load(str(args.resume), env=venv, tensorboard_log=str(run / "tb"), device="cpu")
    else:
        model = algo(cfg.get("policy", "MlpPolicy"), venv, seed=args.seed, tensorboard_log=str(run / "tb"),
                     device="cpu", verbose=0, **hyper)

    bc = cfg.get("behaviour_cloning")
    bc_info = None
    if bc and not args.resume:
        if args.algo != "ppo":
            raise SystemExit("behaviour_cloning: a warm start of PPO's actor-critic policy only")
        from agents.imitation import dagger

        t_bc = time.perf_counter()
        bc_info = dagger(venv, model.policy, int(bc["teacher_steps"]), int(bc.get("rounds", 3)),
                         int(bc.get("round_steps", bc["teacher_steps"])), int(bc.get("epochs", 10)),
                         int(bc.get("batch_size", 4096)), float(bc.get("lr", 1e-3)), args.seed,
                         progress=not args.no_progress, env_config=env_kwargs)
        bc_info["wall_clock_s"] = time.perf_counter() - t_bc
        print(f"imitation: {bc_info['samples']} labelled samples, action MSE per round {bc_info['mse']}")
        venv.reset()
    warm = float(cfg.get("critic_warmup_fraction", 0.0))
    if warm > 0.0 and not args.resume:
        if args.algo != "ppo":
            raise SystemExit("critic_warmup_fraction: a PPO clip-range schedule only")
        # the critic learns first: the warm-started policy barely moves (clip 0.005) for a while
        model.clip_range = _warm_clip(float(cfg.get("clip_range", 0.2)), warm)

    n_envs = venv.num_envs
    ev = cfg.get("eval", {})
    suite = load_suite(ev.get("suite", "quick"))
    eval_env = VecNormalize(with_residual(VecMonitor(KiteVecEnv.for_suite(suite, **env_kwargs))), training=False,
                            norm_reward=False)

    class SaveStats(BaseCallback):
        """On a new best evaluation, the training statistics go beside the best model."""

        selected_at = None

        def _on_step(self) -> bool:
            venv.save(str(run / "best_vecnormalize.pkl"))
            SaveStats.selected_at = int(self.parent.num_timesteps)
            return True

    class SuiteEval(EvalCallback):
        """EvalCallback that also logs the suite's mean electrical power."""

        def _log_success_callback(self, locals_, globals_):
            super()._log_success_callback(locals_, globals_)
            self._powers.append(locals_["info"]["power_w"])

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self._powers = []
                result = super()._on_step()
                self.logger.record("eval/mean_power_kw", float(sum(self._powers) / max(len(self._powers), 1)) / 1e3)
                return result
            return True

    callbacks = [
        CheckpointCallback(save_freq=max(1, int(cfg.get("checkpoint_freq_steps", 1e6)) // n_envs),
                           save_path=str(run / "checkpoints"), save_vecnormalize=True),
        SuiteEval(eval_env, n_eval_episodes=len(suite), eval_freq=max(1, int(ev.get("freq_steps", 5e5)) // n_envs),
                  best_model_save_path=str(run), log_path=str(run), deterministic=True,
                  callback_on_new_best=SaveStats(), verbose=0),
    ]
    t0 = time.perf_counter()
    model.learn(total_timesteps=total, callback=callbacks, progress_bar=not args.no_progress,
                reset_num_timesteps=args.resume is None)
    wall = time.perf_counter() - t0 + (bc_info["wall_clock_s"] if bc_info else 0.0)
    model.save(str(run / "model.zip"))
    venv.save(str(run / NORMALIZE_FILE))
    meta = {"algo": args.algo, "env_id": ENV_ID, "designs": designs, "env_kwargs": env_kwargs,
            "config": str(args.config), "hyperparams": {k: v for k, v in cfg.items() if k != "policy_kwargs"},
            "policy_kwargs": cfg.get("policy_kwargs", {}), "seed": args.seed, "timesteps": int(model.num_timesteps),
            "behaviour_cloning": bc_info, "residual": residual,
            "wall_clock_s": wall, "threads": args.threads,
            "command": " ".join(["python", "scripts/train.py", *(argv or sys.argv[1:])])}
    (run / META_FILE).write_text(json.dumps(meta, indent=1) + "\n")
    if (run / "best_model.zip").exists():
        best = run / "best"
        best.mkdir(exist_ok=True)
        shutil.copy(run / "best_model.zip", best / "model.zip")
        if (run / "best_vecnormalize.pkl").exists():
            shutil.copy(run / "best_vecnormalize.pkl", best / NORMALIZE_FILE)
        (best / META_FILE).write_text(json.dumps({**meta, "selected": "best evaluation on the suite "
                                                  f"{ev.get('suite', 'quick')}",
                                                  "selected_at_timesteps": SaveStats.selected_at}, indent=1) + "\n")
    print(f"trained {model.num_timesteps} steps in {wall / 60:.1f} min; wrote {run}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
