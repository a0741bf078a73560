"""Env steps per second of TidalKite-v1, its vector envs and the compiled core, against Pendulum-v1.

    python scripts/speed.py [--repeats 10] [--out out/speed.json] [--no-busy] [--no-memory]
                            [--baseline-tree PATH] [--quick]

One step is one control period (0.1 s of simulated time). Every figure comes from the same loop:
a fixed action array (no sampling), the env's own autoreset (single envs: ``reset()`` when an
episode ends, inside the timing), and the best of ``--repeats`` timed runs. The configurations
are timed in interleaved rounds (noise from the rest of the machine falls on all of them alike),
so the ratios within one run are what count.

Measured, quiet: the unwrapped env and ``gymnasium.make``'s; the native vector env at N = 1, 16,
1024, 4096 with default settings (one thread) and at N = 16, 1024 on every numba thread, with the
share of its step time spent in the compiled step kernel (actuator, RK4, loads, observation,
reward), clocked around the kernel call in the same loop (what is not in it: the Python env
layer and the resets); the plant's RK4 alone at N = 1024 from mid-flight states, on one thread
and on every thread; Pendulum-v1 via ``gymnasium.make`` as the reference. Busy: each round then
starts one competing process (a Python busy loop) and times the vector env at N = 16 and 1024
again, default and all threads, with it running. Memory, in a fresh process: the vector env's
resident memory per 1,000 kites and its growth over 10^6 kite-steps. Also the JIT compile time,
cold (empty numba cache) and cached, in fresh processes. Prints a markdown table and writes JSON.

``--baseline-tree PATH`` times an older checkout's native vector env (N = 1, 16, 1024, one
thread; PATH is its repository root) in a worker process that imports that tree, inside the same
interleaved rounds, quiet and busy: before and after in one run, each as its ratio to this run's
Pendulum-v1, and after over before. ``--clock process`` times by process CPU time instead of
wall time: on a machine other jobs load, the ratios without their waits (the busy half then means
nothing). ``--quick`` times only Pendulum-v1, the single envs and the vector env at N = 1, 16,
1024 (no threads, no RK4 alone, no memory or compile times).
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
import numba
import numpy as np
from tqdm import tqdm

import kite_env
from kite_env import ENV_ID
from kite_env.envs.layout import KS_PLANT_STATE, KS_RUDDER, KS_TIME
from kite_env.evaluation.report import write_measurement
from kite_env.plant.kernel import plant_step_batch

ACTION = 0.25          # a fixed rudder command: the kite circles, drifts and now and then resets
RUN_S = 0.25           # each timed run lasts about this long
ALL_THREADS = numba.config.NUMBA_NUM_THREADS
REFERENCE = "Pendulum-v1, gymnasium.make (reference)"
CLOCKS = {"wall": time.perf_counter, "process": time.process_time}
CLOCK = [time.perf_counter]   # --clock process: this process's CPU time (a loaded machine's waits left out)


class Timed:
    """A configuration under test: ``step()`` advances ``per_call`` env steps on ``threads``
    numba threads (the process's setting while it runs)."""

    def __init__(self, name, step, per_call=1, threads=1, min_calls=10, kernel_clock=None):
        self.name, self.step, self.per_call, self.threads = name, step, per_call, threads
        self.kernel_clock = kernel_clock      # seconds spent in the compiled kernel, if measured
        self.kernel_share = {"quiet": float("nan"), "busy": float("nan")}
        numba.set_num_threads(threads)
        t0 = CLOCK[0]()
        for _ in range(20):
            step()
        per = (CLOCK[0]() - t0) / 20
        self.calls = max(min_calls, int(RUN_S / max(per, 1e-9)))
        self.best = {"quiet": float("inf"), "busy": float("inf")}

    def run(self, phase: str = "quiet") -> None:
        numba.set_num_threads(self.threads)
        if self.kernel_clock is not None:
            self.kernel_clock[0] = 0.0
        t0 = CLOCK[0]()
        for _ in range(self.calls):
            self.step()
        elapsed = CLOCK[0]() - t0
        if elapsed < self.best[phase]:
            self.best[phase] = elapsed
            if self.kernel_clock is not None:
                self.kernel_share[phase] = self.kernel_clock[0] / elapsed

    def rate(self, phase: str = "quiet") -> float:
        return self.per_call * self.calls / self.best[phase]


def single_env(name, env, action):
    env.reset(seed=0)

    def step():
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset()

    return Timed(name, step)


def vector_env(n, threads=1):
    """The native vector env through ``gymnasium.make_vec``; ``threads`` > 1 asks for them. The
    time its batch spends in the compiled step kernel is clocked (two clock reads per step)."""
    kwargs = {} if threads == 1 else {"num_threads": threads}
    env = gym.make_vec(ENV_ID, num_envs=n, **kwargs)
    env.reset(seed=0)
    batch = env.unwrapped.batch
    kernel_step = batch.step
    clock = [0.0]

    def clocked_step(actions, parallel):
        t0 = CLOCK[0]()
        ended = kernel_step(actions, parallel)
        clock[0] += CLOCK[0]() - t0
        return ended

    batch.step = clocked_step
    action = np.full((n, 1), ACTION, np.float32)
    return Timed(f"native vector env, N = {n}{thread_label(threads)}", lambda: env.step(action), n, threads,
                 kernel_clock=clock)


def thread_label(threads: int) -> str:
    return "" if threads == 1 else f", {threads} threads"


def plant_rk4(n, threads):
    """The plant's batch RK4 step alone (its entry point is the parallel kernel), every call from
    the same states: the kites of a vector env after 200 steps of the loop (mid-flight; kites
    that ended were reset), with their flows."""
    vec = kite_env.TidalKiteVectorEnv(num_envs=n)
    vec.reset(seed=0)
    action = np.full((n, 1), ACTION, np.float32)
    for _ in range(200):
        vec.step(action)
    b = vec.batch
    x0 = b.kites[:, KS_PLANT_STATE].copy()
    x = x0.copy()
    t0 = b.kites[:, KS_TIME].copy()
    delta = b.kites[:, KS_RUDDER].copy()
    work = b.work.copy()
    aux = b.aux.copy()

    def step():
        x[:] = x0
        plant_step_batch(t0, x, delta, b.dt, b.prm, b.surface, b.rows, b.modes, b.site_arrays, work, aux)

    return Timed(f"plant RK4 alone, N = {n}{thread_label(threads)}", step, n, threads)


BASELINE_WORKER = """
import json, sys, time
import numpy as np, gymnasium as gym, kite_env
configs = {}
clock_now = {"wall": time.perf_counter, "process": time.process_time}[sys.argv[1]]
for line in sys.stdin:
    cmd, n, *rest = line.split()
    n = int(n)
    if cmd == "build":
        env = gym.make_vec(kite_env.ENV_ID, num_envs=n)
        env.reset(seed=0)
        batch = env.unwrapped.batch
        clock, kernel_step = [0.0], batch.step
        def clocked_step(actions, parallel, kernel_step=kernel_step, clock=clock):
            t0 = clock_now()
            ended = kernel_step(actions, parallel)
            clock[0] += clock_now() - t0
            return ended
        batch.step = clocked_step
        action = np.full((n, 1), float(rest[0]), np.float32)
        t0 = clock_now()
        for _ in range(20):
            env.step(action)
        calls = max(10, int(float(rest[1]) / max((clock_now() - t0) / 20, 1e-9)))
        configs[n] = (env, action, clock, calls)
        print(json.dumps({"calls": calls}), flush=True)
    else:
        env, action, clock, calls = configs[n]
        clock[0] = 0.0
        t0 = clock_now()
        for _ in range(calls):
            env.step(action)
        elapsed = clock_now() - t0
        print(json.dumps({"elapsed": elapsed, "kernel": clock[0]}), flush=True)
"""


class Baseline:
    """A worker process that imports the kite_env of another checkout (its root ``tree``) and times
    its vector env on request, so that its rounds interleave with this process's."""

    def __init__(self, tree: Path, clock: str):
        env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_NUM_THREADS": str(ALL_THREADS)}
        self.proc = subprocess.Popen([sys.executable, "-c", BASELINE_WORKER, clock], cwd=tree, env=env, text=True,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE)

    def ask(self, line: str) -> dict:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        reply = self.proc.stdout.readline()
        if not reply:
            raise RuntimeError(f"baseline worker ended (exit code {self.proc.poll()}) on {line!r}")
        return json.loads(reply)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


class BaselineTimed(Timed):
    """The baseline tree's vector env at N = ``n`` (one thread), timed in its worker."""

    def __init__(self, baseline: Baseline, n: int):
        self.baseline, self.n, self.per_call, self.threads = baseline, n, n, 1
        self.name = f"native vector env, N = {n} (baseline)"
        self.kernel_clock = [0.0]
        self.kernel_share = {"quiet": float("nan"), "busy": float("nan")}
        self.calls = baseline.ask(f"build {n} {ACTION} {RUN_S}")["calls"]
        self.best = {"quiet": float("inf"), "busy": float("inf")}

    def run(self, phase: str = "quiet") -> None:
        out = self.baseline.ask(f"run {self.n}")
        if out["elapsed"] < self.best[phase]:
            self.best[phase] = out["elapsed"]
            self.kernel_share[phase] = out["kernel"] / out["elapsed"]


class BusyLoop:
    """One competing process: a Python busy loop, for as long as the ``with`` block."""

    def __enter__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        time.sleep(0.3)                    # let the scheduler place it
        return self

    def __exit__(self, *exc):
        self.proc.kill()
        self.proc.wait()


MEMORY_CODE = """
import json, numpy as np, kite_env

def rss_mb():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024.0

n = {n}
kite_env.TidalKiteVectorEnv(num_envs=8).reset(seed=0)        # compiled and loaded
base = rss_mb()
vec = kite_env.TidalKiteVectorEnv(num_envs=n)
vec.reset(seed=0)
action = np.full((n, 1), {action}, np.float32)
for _ in range(100):
    vec.step(action)
start = rss_mb()
calls = -(-{steps} // n)
for _ in range(calls):
    vec.step(action)
print(json.dumps({{"per_1000_kites_mb": 1000.0 * (start - base) / n, "growth_mb": rss_mb() - start,
                  "kite_steps": calls * n, "kites": n}}))
"""


def memory(n=4096, steps=1_000_000) -> dict:
    code = MEMORY_CODE.format(n=n, action=ACTION, steps=steps)
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


def compile_times() -> dict:
    code = ("import time; t0 = time.perf_counter(); import numpy as np, gymnasium as gym, kite_env; "
            "e = gym.make(kite_env.ENV_ID); e.reset(seed=0); e.step(np.zeros(1, np.float32)); "
            "v = gym.make_vec(kite_env.ENV_ID, num_envs=16); v.reset(seed=0); v.step(np.zeros((16, 1), np.float32)); "
            "print(time.perf_counter() - t0)")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                    check=True).stdout.split()[-1])
        cached = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                      check=True).stdout.split()[-1])
    return {"cold_s": cold, "cached_s": cached}


def load_average() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=10, help="interleaved timing rounds")
    ap.add_argument("--out", type=Path, default=Path("out/speed.json"))
    ap.add_argument("--no-compile-times", action="store_true")
    ap.add_argument("--no-busy", action="store_true", help="skip the rounds with a competing process")
    ap.add_argument("--no-memory", action="store_true")
    ap.add_argument("--baseline-tree", type=Path, help="an older checkout's root: its vector env timed alongside")
    ap.add_argument("--quick", action="store_true", help="Pendulum, the single envs and N = 1, 16, 1024 only")
    ap.add_argument("--clock", choices=sorted(CLOCKS), default="wall",
                    help="wall time (the default), or this process's CPU time on a loaded machine (quiet only)")
    args = ap.parse_args(argv)
    if args.quick:
        args.no_memory = args.no_compile_times = True
    load_before = load_average()
    a1 = np.array([ACTION], dtype=np.float32)
    busy_sizes = (16, 1024)
    more = (ALL_THREADS,) if ALL_THREADS > 1 else ()
    build = [
        lambda: [single_env(REFERENCE, gym.make("Pendulum-v1"), a1)],
        lambda: [single_env(f"{ENV_ID}, unwrapped", kite_env.TidalKiteEnv(), a1)],
        lambda: [single_env(f"{ENV_ID}, gymnasium.make", gym.make(ENV_ID), a1)],
    ]
    CLOCK[0] = CLOCKS[args.clock]
    baseline = Baseline(args.baseline_tree.resolve(), args.clock) if args.baseline_tree else None
    for n in (1, 16, 1024) if args.quick else (1, 16, 1024, 4096):
        build.append(lambda n=n: [vector_env(n)])
        if baseline is not None and n in (1, 16, 1024):
            build.append(lambda n=n: [BaselineTimed(baseline, n)])
        if n in busy_sizes and not args.quick:
            build.append(lambda n=n: [vector_env(n, k) for k in more])
    if not args.quick:
        build.append(lambda: [plant_rk4(1024, k) for k in (1, *more)])
    configs = [c for b in tqdm(build, desc="building", unit="config") for c in b()]
    busy_names = {f"native vector env, N = {n}{suffix}" for n in busy_sizes
                  for suffix in [thread_label(k) for k in (1, *more)] + [" (baseline)"]}
    busy = [c for c in configs if c.name in busy_names]
    for _ in tqdm(range(args.repeats), desc="timing rounds", unit="round"):
        for c in configs:
            c.run()
        if not args.no_busy:
            with BusyLoop():
                for c in busy:
                    c.run("busy")
    numba.set_num_threads(ALL_THREADS)
    if baseline is not None:
        baseline.close()
    load_after = load_average()
    results = {c.name: c.rate() for c in configs}
    pend = results[REFERENCE]
    lines = ["| configuration | steps/s | real-time factor | ratio to Pendulum-v1 | time in the kernel |",
             "|---|---|---|---|---|"]
    share = {}
    for c in configs:
        rate = results[c.name]
        rtf = "-" if "reference" in c.name else f"{rate * 0.1:,.0f}"
        in_kernel = "-"
        if c.kernel_clock is not None:
            share[c.name] = c.kernel_share["quiet"]
            in_kernel = f"{100 * share[c.name]:.0f} %"
        lines.append(f"| {c.name} | {rate:,.0f} | {rtf} | {rate / pend:.2f} | {in_kernel} |")
    kept = {}
    if not args.no_busy:
        lines += ["", "| with one busy process | steps/s quiet | steps/s busy | kept |", "|---|---|---|---|"]
        for c in busy:
            kept[c.name] = c.rate("busy") / results[c.name]
            lines.append(f"| {c.name} | {results[c.name]:,.0f} | {c.rate('busy'):,.0f} | {100 * kept[c.name]:.0f} % |")
    before_after = {}
    if baseline is not None:
        lines += ["", f"Before ({args.baseline_tree}) and after (this tree), one thread, in the same rounds:", "",
                  "| vector env | before: steps/s, ratio, in kernel | after: steps/s, ratio, in kernel | "
                  "after / before |", "|---|---|---|---|"]
        for n in (1, 16, 1024):
            old, new = (next(c for c in configs if c.name == f"native vector env, N = {n}{suffix}")
                        for suffix in (" (baseline)", ""))
            before_after[n] = results[new.name] / results[old.name]
            lines.append(f"| N = {n} | {results[old.name]:,.0f}, {results[old.name] / pend:.2f}, "
                         f"{100 * old.kernel_share['quiet']:.0f} % | {results[new.name]:,.0f}, "
                         f"{results[new.name] / pend:.2f}, {100 * new.kernel_share['quiet']:.0f} % | "
                         f"{before_after[n]:.2f} |")
    mem = None if args.no_memory else memory()
    if mem:
        lines += ["", f"Resident memory of the vector env: {mem['per_1000_kites_mb']:.1f} MB per 1,000 kites "
                      f"(N = {mem['kites']}); growth over {mem['kite_steps']:,} kite-steps: {mem['growth_mb']:+.1f} MB"]
    compile_info = None if args.no_compile_times else compile_times()
    if compile_info:
        lines.append(f"JIT compile and first steps in a fresh process: cold {compile_info['cold_s']:.1f} s, "
                     f"cached {compile_info['cached_s']:.1f} s")
    machine = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
               f"Python {platform.python_version()}, numba {numba.__version__}")
    lines.append(f"Machine: {machine}; NUMBA_NUM_THREADS {ALL_THREADS}; clock {args.clock}; load average "
                 f"(1, 5, 15 min) before {load_before}, after {load_after}")
    print("\n".join(lines))
    ratios = {k: v / pend for k, v in results.items()}
    write_measurement(args.out, {"steps_per_s": results, "ratio_to_pendulum": ratios, "vector_share_in_kernel": share,
                                 "busy_steps_per_s": {c.name: c.rate("busy") for c in busy} if kept else None,
                                 "busy_kept": kept or None, "after_over_before": before_after or None,
                                 "baseline_tree": str(args.baseline_tree) if baseline else None,
                                 "memory": mem, "compile": compile_info,
                                 "machine": machine, "numba_num_threads": ALL_THREADS, "clock": args.clock,
                                 "load_before": load_before, "load_after": load_after}, argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
