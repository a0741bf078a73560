"""Configuration plumbing shared by designs, flows, envs and benchmark suites.

All configs are TOML (read with the standard library's ``tomllib``, so the core needs no YAML
parser). Every object that takes a config has one declarative ``default_config()``; user values are
merged over it by :func:`merge_config`, which rejects unknown keys by name.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np


def configs_dir() -> Path:
    """Directory of the built-in configs (``configs/`` of the checkout, shipped as package data)."""
    return Path(str(resources.files("kite_env.configs")))


def resolve_config(name_or_path: str | Path, kind: str, suffix: str = ".toml") -> Path:
    """A config file by path, or by name among the built-in ``configs/<kind>/``."""
    path = Path(name_or_path)
    if path.suffix and path.exists():
        return path
    builtin = configs_dir() / kind / f"{name_or_path}{suffix}"
    if builtin.exists():
        return builtin
    available = sorted(p.stem for p in (configs_dir() / kind).glob(f"*{suffix}"))
    raise ValueError(f"no {kind} config named {str(name_or_path)!r}; built-in: {available}")


def load_toml(path: str | Path) -> dict[str, Any]:
    with open(path, "rb") as f:
        try:
            return tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"{path}: not valid TOML: {e}") from e


def merge_config(defaults: Mapping[str, Any], overrides: Mapping[str, Any] | None,
                 where: str = "config", free_keys: tuple[str, ...] = ()) -> dict[str, Any]:
    """Recursively merge ``overrides`` over a deep copy of ``defaults``; unknown keys raise, except
    inside the top-level ``free_keys``: mappings whose keys their consumer checks (merged as given)."""
    merged = copy.deepcopy(dict(defaults))
    for key, value in (overrides or {}).items():
        if key not in merged:
            raise ValueError(f"{where}: unknown key {key!r}; allowed: {sorted(merged)}")
        if key in free_keys and isinstance(merged[key], dict) and isinstance(value, Mapping):
            merged[key] = merge_free(merged[key], value)
        elif isinstance(merged[key], dict) and isinstance(value, Mapping):
            merged[key] = merge_config(merged[key], value, f"{where}.{key}")
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def merge_free(base: dict, overrides: Mapping) -> dict:
    """``overrides`` merged recursively over a deep copy of ``base``, any keys (their consumer checks them)."""
    out = copy.deepcopy(base)
    for key, value in overrides.items():
        if isinstance(out.get(key), dict) and isinstance(value, Mapping):
            out[key] = merge_free(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


# --- validation helpers: every error names the field and the allowed range ----------------------

def check_number(field: str, value: Any, lo: float = -math.inf, hi: float = math.inf,
                 lo_open: bool = False, hi_open: bool = False) -> float:
    """A finite float within ``[lo, hi]`` (ends optionally open), else a ``ValueError``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{field}: must be finite, got {x!r}")
    below = x <= lo if lo_open else x < lo
    above = x >= hi if hi_open else x > hi
    if below or above:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ValueError(f"{field}: {x!r} is outside the allowed range {lb}{lo}, {hi}{rb}")
    return x


def check_positive(field: str, value: Any, hi: float = math.inf) -> float:
    return check_number(field, value, 0.0, hi, lo_open=True)


def check_array(field: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """A finite float array of the given shape (read-only copy)."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{field}: expected a numeric array of shape {shape}, got {value!r}") from None
    if a.shape != shape:
        raise ValueError(f"{field}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{field}: all entries must be finite, got {a.tolist()}")
    a.setflags(write=False)
    return a


def check_choice(field: str, value: Any, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"{field}: {value!r} is not one of {list(allowed)}")
    return value


def check_spd(field: str, matrix: np.ndarray, rtol: float = 1e-9) -> None:
    """Symmetric (to ``rtol`` of its largest entry) and positive definite."""
    scale = max(float(np.max(np.abs(matrix))), 1e-300)
    asym = float(np.max(np.abs(matrix - matrix.T)))
    if asym > rtol * scale:
        raise ValueError(f"{field}: must be symmetric; largest |M - M^T| is {asym:.3g} "
                         f"(allowed {rtol:.0e} of the largest entry)")
    eig = np.linalg.eigvalsh(0.5 * (matrix + matrix.T))
    if eig[0] <= 0.0:
        raise ValueError(f"{field}: must be positive definite; smallest eigenvalue {eig[0]:.6g} "
                         "is not in the allowed range (0, inf)")
