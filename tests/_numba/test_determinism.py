"""Results do not depend on numba's cache: a process that compiles the kernels and one that loads
them from the cache fly the same trajectories, bit for bit (with fastmath flags they did not: the
code LLVM generated for a kernel depended on where it was inlined)."""

import os
import subprocess
import sys

# a turbulent flight of the plant (the core, flow, hydro and turbulence kernels) and a few steps of
# the vector env (the env kernels that call them), hashed
FLIGHT = """
import hashlib
import numpy as np
from kite_env import KitePlant, TidalFlow
from kite_env.envs.vector_env import TidalKiteVectorEnv

plant = KitePlant("deep_green", TidalFlow(speed=1.6, turbulence_intensity=0.1, seed=3, water_depth_m=80.0))
x = plant.initial_state(40.0)
h = hashlib.sha256()
for k in range(300):
    x = plant.step(0.1 * k, x, 0.05 * np.sin(0.05 * k), 0.1)
    h.update(x.tobytes())
env = TidalKiteVectorEnv(2)
obs, _ = env.reset(seed=5)
for k in range(50):
    obs, reward, _, _, _ = env.step(np.full((2, 1), 0.5 * np.sin(0.1 * k), dtype=np.float32))
    h.update(obs.tobytes() + reward.tobytes())
print(h.hexdigest())
"""


def _fly(cache_dir) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir), "NUMBA_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, "-c", FLIGHT], env=env, capture_output=True, text=True, check=True)
    return done.stdout.strip()


def test_cold_and_warm_cache_fly_the_same(tmp_path):
    cold = _fly(tmp_path)                  # compiles every kernel, and caches it
    assert any(tmp_path.rglob("*.nbc")), "the first run cached nothing: the test would compare two compilations"
    warm = _fly(tmp_path)                  # loads every kernel from that cache
    assert cold == warm
