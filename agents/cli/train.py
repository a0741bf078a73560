"""Train a rudder policy on TidalKite-v0 with Stable-Baselines3 or sb3-contrib.

    kite-env train --algo ppo|sac|td3|tqc|recurrentppo|ars --config configs/train/ALGO.toml
                   [--total-timesteps N] [--time-budget-min M] [--seed S] [--cpu K]
                   [--resume RUN/model.zip | RUN/checkpoints/rl_model_N_steps.zip] [--no-warm-start]
                   [--threads 1] [--hyperparams n_steps=64 ...]

``--time-budget-min`` stops the run at a wall-clock budget (counted from the start of the run:
envs, model, warm start, learning and the evaluations in the loop; with ``--budget-clock cpu`` the
process's CPU time instead, which a loaded machine does not stretch) and saves the model with its
statistics as at the end of any run; ``--total-timesteps`` (default the config's ``n_timesteps``)
is then an upper bound. ``policy.json`` records the steps reached, the wall-clock time, the
end-to-end env-steps per second and the machine's load average; ``--total-timesteps`` with the
steps it reached repeats a budgeted run by its step count (but for the updates the budget cut
short). ``--cpu K`` pins the process to core K (two runs at a time on two cores each get one).

ARS (``agents.rl.ars.VectorARS``) flies all its candidates at once: its config's ``designs`` counts
the kites of each design per candidate (each flies one evaluation episode), and the training
VecEnv holds that times ``2 n_delta`` kites.

Hyperparameters are RL-Zoo style, keyed by the env id (TOML, like every config here; the RL Zoo
YAML files in ``configs/zoo/`` are generated from these by ``kite-env zoo-config``). The training
VecEnv is the SB3 adapter over native vector envs (``agents.rl.vec_env.KiteVecEnv``, kites of each
design in ``designs``, with ``env_kwargs`` and a design's own ``design_env_kwargs`` over them, e.g.
its reward weights; with ``design_randomisation = {groups = g, factors = {field = [lo, hi]}}``
each design's kites in ``g`` groups of randomly scaled kites, drawn once from the seed and
recorded in ``policy.json``), wrapped in ``VecMonitor`` and ``VecNormalize``. Every saved model has the
statistics of the same moment beside it (``agents.rl.sb3.statistics_path``): the final
``model.zip`` and ``vecnormalize.pkl``; the best evaluation on a fixed benchmark suite (the same
scenarios as ``kite-env benchmark``; ``eval = {suite, freq_steps, select}``, ``select`` "power": the
fewest terminations and then the highest mean power, as the benchmark measures them, or "return")
in ``best/``; SB3's checkpoints in ``checkpoints/``. The run's
``policy.json`` is written at the start and completed at the end. TensorBoard logs, a progress
bar, one torch and one numba thread unless ``--threads`` says otherwise. Runs go under ``runs/``
(ignored by git) unless ``--out``.

Warm starts (skipped by ``--no-warm-start``, and on ``--resume``): with a ``behaviour_cloning``
table PPO starts from the baseline's behaviour by DAgger (``agents.rl.imitation``): the baseline flies
the training kites for ``teacher_steps`` vector steps, its observations set the normaliser and the
policy's action mean is fitted to its actions, then ``rounds`` of ``round_steps`` with the policy
flying and the baseline labelling. Those step counts are for the config's ``n_timesteps`` and
scale with ``--total-timesteps``. With ``critic_warmup_fraction`` PPO trains the critic first (clip
0.005 for that fraction of the run). With a ``residual`` table the policy learns a correction to
the baseline instead (``agents.rl.residual``: the rudder command is the baseline's plus ``scale`` times
the policy's, and the policy sees the baseline's command). The reported wall-clock time includes
the warm start.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from agents.cli.resources import pin_to_cpus, set_threads
from agents.rl.sb3 import ALGORITHMS

ENV_ID = "TidalKite-v0"
META_KEYS = ("n_timesteps", "policy", "designs", "env_kwargs", "design_env_kwargs", "design_randomisation",
             "normalize", "eval", "checkpoint_freq_steps", "behaviour_cloning", "residual", "critic_warmup_fraction")
BEST_DIR = "best"
CHECKPOINT_DIR = "checkpoints"
EVALUATIONS_FILE = "evaluations.csv"      # one row per evaluation on the eval suite:
EVALUATION_COLUMNS = ("timesteps", "wall_clock_s", "cpu_time_s", "mean_return", "mean_power_kw", "terminations")
SELECTIONS = ("power", "return")           # eval.select: which evaluation is the best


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


def load_config(path: Path, overrides: dict | None = None) -> dict:
    """The ``["TidalKite-v0"]`` table of a training config, with overrides."""
    with open(path, "rb") as f:
        all_cfg = tomllib.load(f)
    if ENV_ID not in all_cfg:
        raise SystemExit(f"{path}: no [\"{ENV_ID}\"] table (hyperparameters are keyed by the env id)")
    return {**all_cfg[ENV_ID], **(overrides or {})}


def warm_start_steps(bc: dict, total: int, n_timesteps: float) -> tuple[int, int]:
    """DAgger's teacher and per-round vector steps for a run of ``total`` timesteps: the config's
    counts are for its ``n_timesteps``."""
    scale = total / float(n_timesteps)
    teacher = max(1, round(int(bc["teacher_steps"]) * scale))
    per_round = max(1, round(int(bc.get("round_steps", bc["teacher_steps"])) * scale))
    return teacher, per_round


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
    ap = argparse.ArgumentParser(prog="kite-env train", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algo", required=True, choices=ALGORITHMS)
    ap.add_argument("--config", type=Path, required=True)
    ap.add_argument("--total-timesteps", type=float, default=None)
    ap.add_argument("--time-budget-min", type=float, default=None,
                    help="stop at this wall-clock budget (minutes, the whole run) and save as at the end")
    ap.add_argument("--budget-clock", choices=("wall", "cpu"), default="wall",
                    help="what --time-budget-min counts: wall-clock time, or the process's CPU time")
    ap.add_argument("--cpu", default=None, help="pin the run to these cores (e.g. 1, or 0,1)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resume", type=Path, default=None,
                    help="a saved model to continue (a run's model.zip, best/model.zip or a checkpoint)")
    ap.add_argument("--no-warm-start", action="store_true",
                    help="skip the config's behaviour cloning and critic warm-up")
    ap.add_argument("--threads", type=int, default=1, help="torch and numba threads")
    ap.add_argument("--hyperparams", nargs="*", default=[], help="key=value overrides (TOML values)")
    ap.add_argument("--out", type=Path, default=None, help="run directory (default runs/<algo>_s<seed>_<time>)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    if args.time_budget_min is not None and args.time_budget_min <= 0:
        raise SystemExit(f"--time-budget-min: must be positive, got {args.time_budget_min}")

    pin_to_cpus(args.cpu)
    set_threads(args.threads)
    t_start = time.perf_counter()
    cpu_start = time.process_time()
    load_start = os.getloadavg()
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from agents.rl.sb3 import META_FILE, MODEL_FILE, NORMALIZE_FILE, algorithm_class, statistics_path
    from agents.rl.vec_env import KiteVecEnv
    from kite_env.evaluation.benchmark import load_suite

    cfg = load_config(args.config, parse_overrides(args.hyperparams))
    hyper = {k: v for k, v in cfg.items() if k not in META_KEYS}
    if "policy_kwargs" in hyper:
        hyper["policy_kwargs"] = policy_kwargs(hyper["policy_kwargs"])
    total = int(args.total_timesteps if args.total_timesteps is not None else cfg["n_timesteps"])
    designs = cfg.get("designs", {"deep_green": 16})
    train_kites = designs
    pop = 1
    if args.algo == "ars":
        if "n_eval_episodes" in hyper:
            raise SystemExit("ars: n_eval_episodes follows from designs (kites per candidate); do not give it")
        pop = 2 * int(hyper.get("n_delta", 8))
        train_kites = {d: int(n) * pop for d, n in designs.items()}
    env_kwargs = cfg.get("env_kwargs", {})
    run = args.out or Path("runs") / f"{args.algo}_s{args.seed}_{time.strftime('%Y%m%d-%H%M%S')}"
    run.mkdir(parents=True, exist_ok=True)
    warm_start = not (args.no_warm_start or args.resume)

    residual = cfg.get("residual")
    if residual is not None and cfg.get("behaviour_cloning"):
        raise SystemExit("residual and behaviour_cloning: choose one warm start")

    def with_residual(v):
        from agents.rl.residual import ResidualVecEnv

        return v if residual is None else ResidualVecEnv(v, float(residual["scale"]), env_kwargs)

    design_kwargs = cfg.get("design_env_kwargs", {})
    venv = KiteVecEnv.make(train_kites, design_kwargs, cfg.get("design_randomisation"), args.seed,
                           block=pop if args.algo == "ars" else 1, **env_kwargs)
    group_factors = venv.group_factors
    venv.seed(args.seed)
    venv = with_residual(VecMonitor(venv, filename=str(run / "monitor.csv")))
    if args.resume:
        stats = statistics_path(args.resume)
        if not stats.exists():
            raise SystemExit(f"--resume: no VecNormalize statistics saved with {args.resume} (expected {stats})")
        venv = VecNormalize.load(str(stats), venv)
        venv.training = True
    else:
        venv = VecNormalize(venv, **cfg.get("normalize", {}))
    algo = algorithm_class(args.algo)
    if args.resume:
        model = algo.load(str(args.resume), env=venv, tensorboard_log=str(run / "tb"), device="cpu")
    else:
        model = algo(cfg.get("policy", "MlpPolicy"), venv, seed=args.seed, tensorboard_log=str(run / "tb"),
                     device="cpu", verbose=0, **hyper)

    meta = {"algo": args.algo, "env_id": ENV_ID, "designs": designs, "env_kwargs": env_kwargs,
            "config": str(args.config), "hyperparams": {k: v for k, v in cfg.items() if k != "policy_kwargs"},
            "policy_kwargs": cfg.get("policy_kwargs", {}), "seed": args.seed, "timesteps": None,
            "warm_start": warm_start, "behaviour_cloning": None, "residual": residual, "threads": args.threads,
            "resumed_from": str(args.resume) if args.resume else None,
            "design_env_kwargs": design_kwargs, "design_factors": group_factors,
            "time_budget_min": args.time_budget_min, "budget_clock": args.budget_clock, "cpu": args.cpu,
            "load_average_start": load_start,
            "command": shlex.join(["kite-env", "train", *(sys.argv[1:] if argv is None else argv)])}
    (run / META_FILE).write_text(json.dumps(meta, indent=1) + "\n")    # checkpoints find it here

    bc = cfg.get("behaviour_cloning")
    t_warm = time.perf_counter()
    if bc and warm_start:
        if args.algo != "ppo":
            raise SystemExit("behaviour_cloning: a warm start of PPO's actor-critic policy only")
        from agents.rl.imitation import dagger

        teacher_steps, round_steps = warm_start_steps(bc, total, cfg["n_timesteps"])
        meta["behaviour_cloning"] = dagger(venv, model.policy, teacher_steps, int(bc.get("rounds", 3)), round_steps,
                                           int(bc.get("epochs", 10)), int(bc.get("batch_size", 4096)),
                                           float(bc.get("lr", 1e-3)), args.seed, progress=not args.no_progress,
                                           env_config=env_kwargs)
        meta["behaviour_cloning"].update(teacher_steps=teacher_steps, round_steps=round_steps)
        print(f"imitation: {meta['behaviour_cloning']['samples']} labelled samples, action MSE per round "
              f"{meta['behaviour_cloning']['mse']}")
        venv.reset()
    warm = float(cfg.get("critic_warmup_fraction", 0.0))
    if warm > 0.0 and warm_start:
        if args.algo != "ppo":
            raise SystemExit("critic_warmup_fraction: a PPO clip-range schedule only")
        # the critic learns first: the warm-started policy barely moves (clip 0.005) for a while
        model.clip_range = _warm_clip(float(cfg.get("clip_range", 0.2)), warm)
    warm_s = time.perf_counter() - t_warm

    n_envs = venv.num_envs
    ev = cfg.get("eval", {})
    suite = load_suite(ev.get("suite", "quick"))
    eval_env = VecNormalize(with_residual(VecMonitor(KiteVecEnv.for_suite(suite, design_kwargs, **env_kwargs))),
                            training=False, norm_reward=False)
    best = run / BEST_DIR

    select = ev.get("select", "power")
    if select not in SELECTIONS:
        raise SystemExit(f"eval.select: {select!r} is not one of {list(SELECTIONS)}")

    class SuiteEval(EvalCallback):
        """EvalCallback on a benchmark suite (one kite per scenario, one episode each) that measures
        what the benchmark measures: the mean over scenarios of each episode's mean electrical power
        and the terminations, with the return. Each evaluation goes to ``evaluations.csv`` with the
        wall-clock and CPU time (learning curves against time). The best evaluation (``select``:
        ``power``, the fewest terminations and then the highest mean power; or ``return``, SB3's mean
        return) is saved in ``best/`` with the training statistics of that moment and its metadata."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.best_score = None

        def _log_success_callback(self, locals_, globals_):
            super()._log_success_callback(locals_, globals_)
            i, info = locals_["i"], locals_["info"]     # called for the steps of each kite's own episode only
            self._energy[i] += info["power_w"]
            self._samples[i] += 1
            if locals_["done"] and info.get("termination_reason"):
                self._ends += 1

        def _on_step(self) -> bool:
            if not (self.eval_freq > 0 and self.n_calls % self.eval_freq == 0):
                return True
            self._energy = np.zeros(self.eval_env.num_envs)
            self._samples = np.zeros(self.eval_env.num_envs)
            self._ends = 0
            result = super()._on_step()
            power_kw = float(np.mean(self._energy / np.maximum(self._samples, 1))) / 1e3
            self.logger.record("eval/mean_power_kw", power_kw)
            self.logger.record("eval/terminations", self._ends)
            new = not (run / EVALUATIONS_FILE).exists()
            with open(run / EVALUATIONS_FILE, "a") as f:
                if new:
                    f.write(",".join(EVALUATION_COLUMNS) + "\n")
                f.write(f"{self.num_timesteps},{time.perf_counter() - t_start:.2f},"
                        f"{time.process_time() - cpu_start:.2f},{self.last_mean_reward:.6g},{power_kw:.6g},"
                        f"{self._ends}\n")
            score = (-self._ends, power_kw) if select == "power" else (self.last_mean_reward,)
            if self.best_score is None or score > self.best_score:
                self.best_score = score
                self.save_best(power_kw)
            return result

        def save_best(self, power_kw: float) -> None:
            best.mkdir(exist_ok=True)
            steps = int(self.num_timesteps)
            self.model.save(str(best / MODEL_FILE))
            venv.save(str(best / NORMALIZE_FILE))
            (best / META_FILE).write_text(json.dumps(
                {**meta, "timesteps": steps, "selected": f"best evaluation on the suite {ev.get('suite', 'quick')} "
                 f"by {select}", "selected_at_timesteps": steps, "selected_mean_return": float(self.last_mean_reward),
                 "selected_mean_power_kw": power_kw, "selected_terminations": self._ends,
                 "selected_at_wall_clock_s": round(time.perf_counter() - t_start, 2),
                 "selected_at_cpu_time_s": round(time.process_time() - cpu_start, 2)}, indent=1) + "\n")

    class TimeBudget(BaseCallback):
        """Ends the run once the budget, counted from the run's start, is spent: wall-clock time, or
        the process's CPU time (fair between runs on a loaded machine)."""

        def __init__(self, budget_s: float, clock: str):
            super().__init__()
            self.budget_s = budget_s
            self.elapsed = (lambda: time.process_time() - cpu_start) if clock == "cpu" else \
                (lambda: time.perf_counter() - t_start)
            self.stopped_at = None

        def _on_step(self) -> bool:
            if self.elapsed() < self.budget_s:
                return True
            self.stopped_at = int(self.num_timesteps)
            return False

    callbacks = [
        CheckpointCallback(save_freq=max(1, int(cfg.get("checkpoint_freq_steps", 1e6)) // n_envs),
                           save_path=str(run / CHECKPOINT_DIR), save_vecnormalize=True),
        SuiteEval(eval_env, n_eval_episodes=len(suite), eval_freq=max(1, int(ev.get("freq_steps", 5e5)) // n_envs),
                  best_model_save_path=None, log_path=str(run), deterministic=True, verbose=0),
    ]
    budget = None
    if args.time_budget_min is not None:
        budget = TimeBudget(60.0 * args.time_budget_min, args.budget_clock)
        callbacks.append(budget)
    t0 = time.perf_counter()
    model.learn(total_timesteps=total, callback=callbacks, progress_bar=not args.no_progress,
                reset_num_timesteps=args.resume is None)
    learn_s = time.perf_counter() - t0
    model.save(str(run / MODEL_FILE))
    venv.save(str(run / NORMALIZE_FILE))
    wall = time.perf_counter() - t_start
    steps = int(model.num_timesteps)
    meta.update(timesteps=steps, wall_clock_s=wall, cpu_time_s=time.process_time() - cpu_start, warm_start_s=warm_s,
                learn_s=learn_s,
                env_steps_per_s=steps / max(wall, 1e-9),
                stopped_by="time_budget" if budget is not None and budget.stopped_at is not None else "timesteps",
                load_average_end=os.getloadavg())
    (run / META_FILE).write_text(json.dumps(meta, indent=1) + "\n")
    if (best / META_FILE).exists():                # the best one's metadata gains the run's totals
        best_meta = json.loads((best / META_FILE).read_text())
        best_meta.update(wall_clock_s=wall, run_timesteps=steps, env_steps_per_s=meta["env_steps_per_s"],
                         stopped_by=meta["stopped_by"])
        (best / META_FILE).write_text(json.dumps(best_meta, indent=1) + "\n")
    print(f"trained {steps} steps in {wall / 60:.1f} min ({meta['env_steps_per_s']:.0f} env-steps/s end to end, "
          f"stopped by {meta['stopped_by']}); wrote {run}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
