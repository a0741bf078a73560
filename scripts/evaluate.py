"""Evaluate a trained policy against the baseline on a benchmark suite, and plot its learning curve.

    python scripts/evaluate.py agents/pretrained/ppo_power [--suite full] [--out out/evaluate]

``MODEL`` is a ``model.zip`` or the folder holding it (with ``vecnormalize.pkl`` and
``policy.json``), loaded through ``agents.load_policy``. The benchmark harness flies the policy and
the baseline on the suite; one table compares them (mean power, Loyd efficiency, cycles, path
error, peak tension, terminations, time outside the hydrodynamic envelope). The learning curve
comes from the run's ``monitor.csv`` (or the ``learning_curve.csv`` shipped beside a model).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchmark import compare  # noqa: E402


def read_monitor(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative timesteps and episode returns from an SB3 monitor file (first line a comment)."""
    with open(path) as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    rows = list(csv.DictReader(lines))
    lengths = np.array([float(r["l"]) for r in rows])
    returns = np.array([float(r["r"]) for r in rows])
    return np.cumsum(lengths), returns


def learning_curve(model_dir: Path, out: Path) -> Path | None:
    """Plot (and write as CSV) the rolling mean episode return against timesteps."""
    monitor = next((p for p in (model_dir / "monitor.csv", model_dir.parent / "monitor.csv") if p.exists()), None)
    shipped = model_dir / "learning_curve.csv"
    if monitor is not None:
        steps, returns = read_monitor(monitor)
        window = max(1, len(returns) // 200)
        kernel = np.ones(window) / window
        smooth = np.convolve(returns, kernel, mode="valid")
        steps = steps[window - 1:]
        keep = np.linspace(0, len(smooth) - 1, min(len(smooth), 600)).astype(int)
        steps, smooth = steps[keep], smooth[keep]
    elif shipped.exists():
        data = np.loadtxt(shipped, delimiter=",", skiprows=1, ndmin=2)
        steps, smooth = data[:, 0], data[:, 1]
    else:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    np.savetxt(out / "learning_curve.csv", np.column_stack([steps, smooth]), delimiter=",",
               header="timesteps,mean_episode_return", comments="")
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(steps / 1e6, smooth)
    ax.set_xlabel("timesteps (millions)")
    ax.set_ylabel("episode return (rolling mean)")
    ax.set_title(f"learning curve: {model_dir.name}")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "learning_curve.png", dpi=100)
    plt.close(fig)
    return out / "learning_curve.png"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model", type=Path)
    ap.add_argument("--suite", default="quick")
    ap.add_argument("--out", type=Path, default=Path("out/evaluate"))
    args = ap.parse_args(argv)
    model = args.model if args.model.suffix == ".zip" else args.model / "model.zip"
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
