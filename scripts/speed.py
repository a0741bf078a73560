"""Env steps per second of TidalKite-v0, its vector envs and the compiled core, against references.

    python scripts/speed.py [--repeats 10] [--out out/speed.json]

One step is one control period (0.1 s of simulated time). Every figure comes from the same loop:
a fixed action array (no sampling), the env's own autoreset (single envs: ``reset()`` when an
episode ends, inside the timing), and the best of ``--repeats`` timed runs (this machine is
shared and noisy: the configurations are timed in interleaved rounds and each keeps its best run,
so ratios within one run are what count). Measured: the unwrapped env,
``gymnasium.make``'s env, ``SyncVectorEnv`` of 16, the native vector env at N = 1, 64, 1024, 4096,
the compiled step kernel alone at the same N (the floor: actuator, RK4, loads, observation,
reward, with no Python env layer), the plant's RK4 alone, and as references ``Pendulum-v1`` via
``gymnasium.make`` and gymnasium's ``CartPoleVectorEnv`` at N = 1024. Also the JIT compile
time, cold (empty numba cache) and cached, in fresh processes. Prints a markdown table and
writes JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import kite_env
from kite_env import _core
from kite_env.flow import empty_site_arrays

ACTION = 0.25          # a fixed rudder command: the kite circles, drifts and now and then resets


RUN_S = 0.25          # each timed run lasts about this long


class Timed:
    """A configuration under test: ``step()`` advances ``per_call`` env steps."""

    def __init__(self, name, step, per_call=1, min_calls=10):
        self.name, self.step, self.per_call = name, step, per_call
        t0 = time.perf_counter()
        for _ in range(20):
            step()
        per = (time.perf_counter() - t0) / 20
        self.calls = max(min_calls, int(RUN_S / max(per, 1e-9)))
        self.best = float("inf")

    def run(self) -> None:
        t0 = time.perf_counter()
        for _ in range(self.calls):
            self.step()
        self.best = min(self.best, time.perf_counter() - t0)

    @property
    def rate(self) -> float:
        return self.per_call * self.calls / self.best


def single_env(name, env, action):
    env.reset(seed=0)

    def step():
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset()

    return Timed(name, step)


def vector_env(name, env, n, action):
    env.reset(seed=0)
    return Timed(name, lambda: env.step(action), per_call=n)


def kernels(n):
    """The compiled env step and the plant's RK4 alone, on a reset native vector env's arrays."""
    vec = kite_env.TidalKiteVectorEnv(num_envs=n)
    vec.reset(seed=0)
    b = vec.batch
    actions = np.full(n, ACTION)
    parallel = n >= vec.PARALLEL_FROM
    x = b.kites[:, :13].copy()
    t = np.zeros(n)
    delta = np.full(n, 0.05)
    work = b.work.copy()
    aux = b.aux.copy()
    site = empty_site_arrays()

    def plant():
        _core.plant_step_batch(t, x, delta, b.dt, b.prm, *b.hydro_arrays, b.rows, b.modes, *site, work, aux)

    out = [Timed(f"compiled step kernel, N = {n}", lambda: b.step(actions, parallel), per_call=n)]
    if parallel:                  # the plant's batch entry point is the parallel one
        out.append(Timed(f"plant RK4 alone, N = {n}", plant, per_call=n))
    return out


def compile_times() -> dict:
    code = ("import time; t0 = time.perf_counter(); import numpy as np, gymnasium as gym, kite_env; "
            "e = gym.make('TidalKite-v0'); e.reset(seed=0); e.step(np.zeros(1, np.float32)); "
            "v = gym.make_vec('TidalKite-v0', num_envs=16); v.reset(seed=0); v.step(np.zeros((16, 1), np.float32)); "
            "print(time.perf_counter() - t0)")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                    check=True).stdout.split()[-1])
        cached = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                      check=True).stdout.split()[-1])
    return {"cold_s": cold, "cached_s": cached}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=10, help="interleaved timing rounds")
    ap.add_argument("--out", type=Path, default=Path("out/speed.json"))
    ap.add_argument("--no-compile-times", action="store_true")
    args = ap.parse_args(argv)
    a1 = np.array([ACTION], dtype=np.float32)
    dt = 0.1
    build = [
        lambda: [single_env("Pendulum-v1, gymnasium.make (reference)", gym.make("Pendulum-v1"), a1)],
        lambda: [single_env("TidalKite-v0, unwrapped", kite_env.TidalKiteEnv(), a1)],
        lambda: [single_env("TidalKite-v0, gymnasium.make", gym.make("TidalKite-v0"), a1)],
        lambda: [vector_env("SyncVectorEnv x 16", gym.make_vec("TidalKite-v0", num_envs=16, vectorization_mode="sync"),
                            16, np.full((16, 1), ACTION, np.float32))],
    ]
    for n in (1, 64, 1024, 4096):
        build.append(lambda n=n: [vector_env(f"native vector env, N = {n}", gym.make_vec("TidalKite-v0", num_envs=n), n,
                                             np.full((n, 1), ACTION, np.float32))] + kernels(n))
    build.append(lambda: [vector_env("CartPoleVectorEnv, N = 1024 (reference)",
                                     gym.make_vec("CartPole-v1", num_envs=1024,
                                                  vectorization_mode="vector_entry_point"),
                                     1024, np.zeros(1024, dtype=np.int64))])
    configs = [c for b in tqdm(build, desc="building", unit="config") for c in b()]
    # interleaved rounds: noise from the rest of the machine falls on every configuration alike
    for _ in tqdm(range(args.repeats), desc="timing rounds", unit="round"):
        for c in configs:
            c.run()
    results = {c.name: c.rate for c in configs}
    pend = results["Pendulum-v1, gymnasium.make (reference)"]
    lines = ["| configuration | steps/s | real-time factor | ratio to Pendulum-v1 |", "|---|---|---|---|"]
    for name, rate in results.items():
        rtf = "-" if "reference" in name else f"{rate * dt:,.0f}"
        lines.append(f"| {name} | {rate:,.0f} | {rtf} | {rate / pend:.2f} |")
    core_share = {n: results[f"native vector env, N = {n}"] / results[f"compiled step kernel, N = {n}"]
                  for n in (1, 64, 1024, 4096)}
    lines.append("")
    lines.append("Share of the native vector env's step time spent in the compiled kernel: "
                 + ", ".join(f"N = {n}: {100 * s:.0f} %" for n, s in core_share.items()))
    compile_info = None if args.no_compile_times else compile_times()
    if compile_info:
        lines.append(f"JIT compile and first steps in a fresh process: cold {compile_info['cold_s']:.1f} s, "
                     f"cached {compile_info['cached_s']:.1f} s")
    machine = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
               f"Python {platform.python_version()}")
    import numba

    lines.append(f"Machine: {machine}; numba threads {numba.get_num_threads()}")
    table = "\n".join(lines)
    print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"steps_per_s": results,
                                    "ratio_to_pendulum": {k: v / pend for k, v in results.items()},
                                    "vector_share_in_kernel": core_share, "compile": compile_info, "machine": machine,
                                    "command": " ".join([Path(sys.argv[0]).name] + (argv or sys.argv[1:]))},
                                   indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
