"""Evaluate a trained policy against the baseline on a benchmark suite, and plot its learning curve.

    kite-env evaluate agents/pretrained/ppo_power [--suite full] [--out out/evaluate]
    kite-env evaluate runs/RUN/checkpoints/rl_model_2000000_steps.zip

``MODEL`` is a ``model.zip``, the folder holding it, or a checkpoint, loaded through
``agents.load_policy`` with the statistics saved at the same moment (an error if the run
normalised observations and they are missing). The benchmark harness flies the policy and the
baseline on the suite; one table compares them (mean power, Loyd efficiency, cycles, path error,
peak tension, terminations, time outside the hydrodynamic envelope). The learning curve comes
from the run's ``monitor.csv`` (or the ``learning_curve.csv`` shipped beside a model). One torch
and one numba thread unless ``--threads`` says otherwise.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from agents import make_agent
from agents.commands import pin_to_cpus, set_threads
from agents.commands.benchmark import compare
from agents.sb3 import model_path
from kite_env.benchmark import run_suite


def read_monitor(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative timesteps and episode returns from an SB3 monitor file (first line a comment)."""
    with open(path) as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    rows = list(csv.DictReader(lines))
    lengths = np.array([float(r["l"]) for r in rows])
    returns = np.array([float(r["r"]) for r in rows])
    return np.cumsum(lengths), returns


def learning_curve(model_dir: Path, out: Path) -> Path | None:
    """Plot the training episodes' returns (rolling mean) and the evaluations against PPO's
    timesteps, and write both as CSV. Episodes flown during a DAgger warm start sit at negative
    timesteps (the imitation's samples come before PPO's). From the run's ``monitor.csv`` and
    ``evaluations.npz``, or from the CSVs shipped beside a model."""
    from agents.sb3 import run_metadata

    run = next((d for d in (model_dir, model_dir.parent) if (d / "monitor.csv").exists()), None)
    meta = run_metadata(model_dir / "model.zip")
    evals = None
    if run is not None:
        steps, returns = read_monitor(run / "monitor.csv")
        steps = steps - float((meta.get("behaviour_cloning") or {}).get("samples", 0))
        window = max(1, len(returns) // 50)
        smooth = np.convolve(returns, np.ones(window) / window, mode="valid")
        curve = np.column_stack([steps[window - 1:], smooth])
        if (run / "evaluations.npz").exists():
            data = np.load(run / "evaluations.npz")
            suite = (meta.get("hyperparams", {}).get("eval") or {}).get("suite", "quick")
            baseline = np.mean([r["return"] for r in run_suite(lambda d: make_agent("baseline", design=d), suite)])
            evals = np.column_stack([data["timesteps"], data["results"].mean(axis=1),
                                     np.full(len(data["timesteps"]), baseline)])
    elif (model_dir / "learning_curve.csv").exists():
        curve = np.loadtxt(model_dir / "learning_curve.csv", delimiter=",", skiprows=1, ndmin=2)
        if (model_dir / "evaluations.csv").exists():
            evals = np.loadtxt(model_dir / "evaluations.csv", delimiter=",", skiprows=1, ndmin=2)
    else:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    np.savetxt(out / "learning_curve.csv", curve, delimiter=",", header="timesteps,mean_episode_return", comments="")
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(curve[:, 0] / 1e6, curve[:, 1], label="training episodes (stochastic, random scenarios; rolling mean)")
    if evals is not None:
        np.savetxt(out / "evaluations.csv", evals, delimiter=",",
                   header="timesteps,mean_eval_return,baseline_eval_return", comments="")
        suite = Path((meta.get("hyperparams", {}).get("eval") or {}).get("suite", "eval")).stem
        ax.plot(evals[:, 0] / 1e6, evals[:, 1], "o-", label=f"evaluation on the {suite} suite (deterministic)")
        ax.axhline(evals[0, 2], color="C2", ls="--", label=f"baseline on the {suite} suite")
    if curve[0, 0] < 0:
        ax.axvspan(curve[0, 0] / 1e6, 0.0, color="0.9", label="DAgger warm start")
    if meta.get("selected_at_timesteps"):
        ax.axvline(meta["selected_at_timesteps"] / 1e6, color="k", ls=":", label="selected model")
    ax.set_xlabel("PPO timesteps (millions)")
    ax.set_ylabel("episode return")
    name = model_dir.parent.name if model_dir.name == "best" else model_dir.name
    ax.set_title(f"learning curve: {name}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(out / "learning_curve.png", dpi=100)
    plt.close(fig)
    return out / "learning_curve.png"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="kite-env evaluate", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model", type=Path)
    ap.add_argument("--suite", default="quick")
    ap.add_argument("--out", type=Path, default=Path("out/evaluate"))
    ap.add_argument("--threads", type=int, default=1, help="torch and numba threads")
    ap.add_argument("--cpu", default=None, help="pin to these cores (e.g. 1, or 0,1)")
    args = ap.parse_args(argv)
    pin_to_cpus(args.cpu)
    set_threads(args.threads)
    model = model_path(args.model)
    if not model.exists():
        print(f"evaluate: {model} does not exist", file=sys.stderr)
        return 2
    compare([str(model), "baseline"], args.suite, args.out)
    curve = learning_curve(model.parent, args.out / model.parent.name)
    if curve:
        print(f"wrote {curve}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
