"""Tidal sites: a speed and direction record over time and height, with where it comes from.

A site is a TOML file in ``configs/sites/`` (or any path) that names its record and says what it
is::

    name = "example"
    description = "..."
    provenance = "..."           # measured where and by whom, or how it was made up
    water_depth_m = 100.0
    table = "example.csv"        # beside the TOML file

The record is a CSV with the header ``time_s,height_m,speed_m_s,direction_deg`` and one row per
time and height above the seabed on a full grid (speed m/s >= 0, direction the compass direction
the water flows towards). :func:`read_site_table` checks it row by row and names what is wrong:
a value that is not a number or not finite, a speed or height out of range, a missing row, or a
gap in time (a step longer than ``MAX_GAP_FACTOR`` times the record's usual step).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kite_env._config import check_array, check_number, load_toml, resolve_config

COLUMNS = ("time_s", "height_m", "speed_m_s", "direction_deg")
RANGES = {"time_s": (0.0, 1e9), "height_m": (0.0, 1000.0), "speed_m_s": (0.0, 5.0), "direction_deg": (-360.0, 720.0)}
MAX_GAP_FACTOR = 1.5


@dataclass(frozen=True)
class SiteTable:
    """Measured flow at a site: speed (m/s) and direction (deg, towards) over time and height."""

    time_s: np.ndarray          # (nt,), increasing
    height_m: np.ndarray        # (nh,), increasing, above the seabed
    speed_m_s: np.ndarray       # (nt, nh)
    direction_deg: np.ndarray   # (nt, nh)

    def __post_init__(self):
        t = check_array("site.time_s", self.time_s, np.shape(self.time_s))
        h = check_array("site.height_m", self.height_m, np.shape(self.height_m))
        for name, a in (("site.time_s", t), ("site.height_m", h)):
            if a.ndim != 1 or a.size < 2 or np.any(np.diff(a) <= 0):
                raise ValueError(f"{name}: must be a strictly increasing 1-D array of at least 2 values")
        check_array("site.speed_m_s", self.speed_m_s, (t.size, h.size))
        check_array("site.direction_deg", self.direction_deg, (t.size, h.size))
        if np.any(np.asarray(self.speed_m_s) < 0):
            raise ValueError("site.speed_m_s: must be in [0, inf)")

    @classmethod
    def read_csv(cls, path) -> SiteTable:
        """A CSV with columns ``time_s, height_m, speed_m_s, direction_deg`` on a full grid, checked
        row by row (:func:`read_site_table`)."""
        return read_site_table(path)

    def velocity_grid(self) -> np.ndarray:
        """North/east components on the grid, shape (nt, nh, 2)."""
        rad = np.radians(self.direction_deg)
        return np.stack([self.speed_m_s * np.cos(rad), self.speed_m_s * np.sin(rad)], -1)

    def kernel_arrays(self, nt: int | None = None, nh: int | None = None):
        """``(site_v, site_t, site_h)`` of this table for the compiled flow, shapes ``(1, nt, nh, 4)``,
        ``(1, nt)``, ``(1, nh)``: channels 0, 1 of ``site_v`` the north/east velocity, 2, 3 its running
        integral from the first time (exact for the piecewise-linear record). ``nt``, ``nh`` larger
        than the record pad it, for stacking the tables of several sites: the last time and height
        repeat a second and a metre apart with the held velocity, as beyond the record."""
        t = np.asarray(self.time_s, float)
        h = np.asarray(self.height_m, float)
        nt, nh = nt or t.size, nh or h.size
        if nt < t.size or nh < h.size:
            raise ValueError(f"site: a table of {t.size} x {h.size} cannot be padded to {nt} x {nh}")
        vel = np.pad(self.velocity_grid(), ((0, 0), (0, nh - h.size), (0, 0)), mode="edge")
        steps = 0.5 * np.diff(t)[:, None, None] * (vel[1:] + vel[:-1])
        run = np.concatenate([np.zeros((1,) + vel.shape[1:]), np.cumsum(steps, axis=0)])
        beyond = np.arange(1, nt - t.size + 1, dtype=float)[:, None, None]
        vel = np.concatenate([vel, np.broadcast_to(vel[-1], (nt - t.size,) + vel.shape[1:])])
        run = np.concatenate([run, run[-1] + beyond * vel[t.size - 1]])
        t_pad = np.concatenate([t, t[-1] + beyond[:, 0, 0]])
        h_pad = np.concatenate([h, h[-1] + np.arange(1, nh - h.size + 1, dtype=float)])
        return np.concatenate([vel, run], axis=-1)[None], t_pad[None], h_pad[None]


def read_site_table(path: str | Path) -> SiteTable:
    """The validated record of a site CSV (see the module docstring)."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"site table: {path} does not exist")
    with open(path, newline="") as f:
        rows = [(n, r) for n, r in enumerate(csv.reader(f), start=1) if r and not r[0].lstrip().startswith("#")]
    if not rows or tuple(c.strip() for c in rows[0][1]) != COLUMNS:
        raise ValueError(f"{path}: the first line must be the header {','.join(COLUMNS)}")
    data = np.empty((len(rows) - 1, 4))
    for k, (line, row) in enumerate(rows[1:]):
        if len(row) != 4:
            raise ValueError(f"{path} line {line}: expected 4 values ({','.join(COLUMNS)}), got {len(row)}")
        for j, (name, text) in enumerate(zip(COLUMNS, row, strict=True)):
            lo, hi = RANGES[name]
            try:
                value = float(text)
            except ValueError:
                raise ValueError(f"{path} line {line}: {name} {text.strip()!r} is not a number; allowed range "
                                 f"[{lo}, {hi}]") from None
            if not (lo <= value <= hi):             # NaN fails this too
                raise ValueError(f"{path} line {line}: {name} {value!r} is outside the allowed range [{lo}, {hi}]")
            data[k, j] = value
    if len(data) < 4:
        raise ValueError(f"{path}: needs at least two times and two heights, got {len(data)} rows")
    times, heights = np.unique(data[:, 0]), np.unique(data[:, 1])
    if heights.size < 2 or times.size < 2:
        raise ValueError(f"{path}: needs at least two times and two heights, got {times.size} and {heights.size}")
    grid = np.full((times.size, heights.size, 2), np.nan)
    it, ih = np.searchsorted(times, data[:, 0]), np.searchsorted(heights, data[:, 1])
    seen = np.zeros((times.size, heights.size), dtype=int)
    np.add.at(seen, (it, ih), 1)
    if np.any(seen > 1):
        i, j = np.argwhere(seen > 1)[0]
        raise ValueError(f"{path}: time_s {times[i]:g} at height_m {heights[j]:g} appears {seen[i, j]} times")
    if np.any(seen == 0):
        i, j = np.argwhere(seen == 0)[0]
        raise ValueError(f"{path}: a gap: no row for time_s {times[i]:g} at height_m {heights[j]:g} (the rows must "
                         f"cover the full grid of {times.size} times x {heights.size} heights)")
    grid[it, ih, 0], grid[it, ih, 1] = data[:, 2], data[:, 3]
    steps = np.diff(times)
    usual = float(np.median(steps))
    if steps.max() > MAX_GAP_FACTOR * usual:
        i = int(np.argmax(steps))
        raise ValueError(f"{path}: a gap in time_s of {steps[i]:g} s after {times[i]:g} s; the record's step is "
                         f"{usual:g} s and at most {MAX_GAP_FACTOR:g} x that is allowed")
    return SiteTable(times, heights, grid[:, :, 0], grid[:, :, 1])


@dataclass(frozen=True)
class Site:
    """A site's record (:class:`kite_env.flow.tidal_flow.SiteTable`) with its water depth and provenance."""

    name: str
    description: str
    provenance: str
    water_depth_m: float
    table: SiteTable
    source: str = ""

    @property
    def duration_s(self) -> float:
        return float(self.table.time_s[-1] - self.table.time_s[0])

    def speed_at_height(self, height_m: float) -> np.ndarray:
        """The record's speed (m/s) at each of its times, at ``height_m`` above the seabed (linear
        between its heights, held beyond them)."""
        h = check_number("height_m", height_m, 0.0, self.water_depth_m)
        tab = self.table
        return np.array([np.interp(h, tab.height_m, row) for row in np.asarray(tab.speed_m_s)])


def resolve_site(spec, field: str = "site") -> Site | None:
    """A site given by name, TOML path or :class:`Site` (``None``: none), for configs that accept
    either; anything else is a ``ValueError`` naming ``field``."""
    if spec is None or isinstance(spec, Site):
        return spec
    if not isinstance(spec, str):
        raise ValueError(f"{field}: expected a site name, the path of its TOML file or a Site, got {spec!r}")
    return load_site(spec)


def load_site(name_or_path: str | Path) -> Site:
    """A site by name (``configs/sites/<name>.toml``) or by the path of its TOML file."""
    path = resolve_config(name_or_path, "sites")
    cfg = load_toml(path)
    unknown = set(cfg) - {"name", "description", "provenance", "water_depth_m", "table"}
    if unknown:
        raise ValueError(f"{path}: unknown keys {sorted(unknown)}; allowed: "
                         "['description', 'name', 'provenance', 'table', 'water_depth_m']")
    for key in ("provenance", "table", "water_depth_m"):
        if key not in cfg:
            raise ValueError(f"{path}: missing {key!r} (a site says where its record comes from)")
    water = check_number("water_depth_m", cfg["water_depth_m"], 5.0, 1000.0)
    table = read_site_table(path.parent / cfg["table"])
    if table.height_m[-1] > water:
        raise ValueError(f"{path}: the record's height {table.height_m[-1]:g} m is above the water depth {water:g} m; "
                         f"allowed range [0, {water:g}]")
    return Site(cfg.get("name", path.stem), cfg.get("description", ""), cfg["provenance"], water, table, str(path))
