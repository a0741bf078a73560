"""Regenerate the figures and measured tables of the documentation into ``docs/_generated/``.

    python scripts/docs_figures.py                 # every job (about 5 minutes on two cores)
    python scripts/docs_figures.py simulate        # only the jobs named

Figures on the pages are written by the tools that measure them, not pasted by hand: each job
calls one of the project's command-line tools (``kite-env ...``) through a subprocess, in a
scratch folder, and copies the files the pages show (small PNG, Markdown and JSON files) to
``docs/_generated/<job>/``, together with ``command.txt``, the command line that made them. The
tools run on the code of the checkout this script is in (its root goes first on ``PYTHONPATH``).

Jobs:

* ``simulate``: the main job, ``kite-env simulate`` on its defaults (the baseline figure eight on
  deep_green, 300 s at 1.6 m/s with 8 % turbulence): ``trajectory.png``, ``time_series.png``,
  ``metrics.json``;
* ``power_curve``: a lighter power curve of the baseline on deep_green than the reference one
  (one seed and two directions per speed instead of two seeds and four): ``power_curve.png``,
  ``power_curve.json``, ``annual_energy.json``;
* ``tidal_cycle``: one M2 cycle of 2.2 m/s flown by the baseline on deep_green, parked through
  slack water, predicted from the power curve above: ``cycle.png``, ``summary.json``;
* ``benchmark_quick``: ``kite-env benchmark --agent baseline --suite quick``: its printed
  Markdown table as ``tables.txt`` (not ``.md``, so that Sphinx does not read it as a page of
  its own), ``results.json``, ``trajectories.png``;
* ``benchmark_headroom``: the same for the headroom suite.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tqdm import tqdm

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "_generated"


def kite_env_command() -> list[str]:
    """The ``kite-env`` console command of this interpreter's environment."""
    exe = Path(sys.executable).parent / "kite-env"
    if exe.exists():
        return [str(exe)]
    found = shutil.which("kite-env")
    if found is None:
        raise SystemExit("docs_figures: the console command kite-env is not installed (pip install -e .)")
    return [found]


# each job: the arguments after ``kite-env`` ("{work}" is the scratch folder), the files to keep
# (relative to the scratch folder), and whether stdout is kept as a Markdown file
JOBS = {
    "simulate": {
        "args": ["simulate", "--out", "{work}"],
        "keep": ["trajectory.png", "time_series.png", "metrics.json"],
    },
    "power_curve": {
        "args": ["power-curve", "--design", "deep_green", "--agent", "baseline", "--seeds", "0",
                 "--directions", "30", "120", "--site", "example", "--out", "{work}"],
        "keep": ["power_curve.png", "power_curve.json", "annual_energy.json"],
    },
    "tidal_cycle": {
        "args": ["tidal-cycle", "--design", "deep_green", "--agent", "baseline",
                 "--power-curve", "{generated}/power_curve/power_curve.json", "--out", "{work}"],
        "keep": ["cycle.png", "summary.json"],
        "needs": "power_curve",
    },
    "benchmark_quick": {
        "args": ["benchmark", "--agent", "baseline", "--suite", "quick", "--out", "{work}"],
        "keep": ["results.json", "trajectories.png"],
        "stdout": "tables.txt",
    },
    "benchmark_headroom": {
        "args": ["benchmark", "--agent", "baseline", "--suite", "headroom", "--out", "{work}"],
        "keep": ["results.json", "trajectories.png"],
        "stdout": "tables.txt",
    },
}


def shown_command(args: list[str]) -> str:
    """The command line as the pages quote it (scratch and generated paths by their role)."""
    words = []
    for a in args:
        a = a.replace("{work}", "OUT").replace("{generated}", "docs/_generated")
        words.append(a)
    return "kite-env " + " ".join(words)


def markdown_tables(text: str) -> str:
    """The Markdown tables of a command's output (lines starting with ``|``), blank-separated."""
    blocks, current = [], []
    for line in text.splitlines():
        if line.startswith("|"):
            current.append(line.rstrip())
        elif current:
            blocks.append("\n".join(current))
            current = []
    if current:
        blocks.append("\n".join(current))
    return "\n\n".join(blocks) + "\n"


def run_job(name: str, job: dict, command: list[str], env: dict) -> float:
    dest = OUT / name
    with tempfile.TemporaryDirectory(prefix=f"docs_{name}_") as tmp:
        work = Path(tmp) / "out"
        args = [a.replace("{work}", str(work)).replace("{generated}", str(OUT)) for a in job["args"]]
        start = time.monotonic()
        proc = subprocess.run(command + args, cwd=ROOT, env=env, capture_output=True, text=True)
        elapsed = time.monotonic() - start
        if proc.returncode != 0:
            sys.stderr.write(proc.stdout[-4000:] + proc.stderr[-4000:])
            raise SystemExit(f"docs_figures: {name} failed ({shown_command(job['args'])})")
        if dest.exists():
            shutil.rmtree(dest)
        dest.mkdir(parents=True)
        for f in job["keep"]:
            shutil.copy2(work / f, dest / f)
        if "stdout" in job:
            (dest / job["stdout"]).write_text(markdown_tables(proc.stdout))
        (dest / "command.txt").write_text(shown_command(job["args"]) + "\n")
    return elapsed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("jobs", nargs="*", help=f"jobs to run, of {list(JOBS)} (default all)")
    args = ap.parse_args(argv)
    unknown = [n for n in args.jobs if n not in JOBS]
    if unknown:
        ap.error(f"unknown jobs {unknown}; allowed: {list(JOBS)}")
    names = list(args.jobs) or list(JOBS)
    for n in list(names):
        need = JOBS[n].get("needs")
        if need and need not in names and not (OUT / need).exists():
            names.insert(names.index(n), need)
    command = kite_env_command()
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    OUT.mkdir(parents=True, exist_ok=True)
    bar = tqdm(names, unit="job")
    for n in bar:
        bar.set_description(n)
        elapsed = run_job(n, JOBS[n], command, env)
        bar.write(f"{n}: {elapsed:.0f} s -> docs/_generated/{n}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
