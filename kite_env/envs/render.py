"""Rendering of a kite of the environment: a 3-D view of the tether sphere, seabed and surface
planes, the kite's recent trace, its attitude and the tether (matplotlib, imported lazily)."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from kite_env.envs.layout import INFO_KEYS, KS_PLANT_STATE, KS_RUDDER, KS_STEPS, KS_TIME
from kite_env.frames import rotation_matrix
from kite_env.plant.layout import A_ELECTRICAL_POWER, A_TENSION, STATE


def pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def draw_scene(ax, radius_m: float, water_depth_m: float, flow_direction_rad: float | None = None,
               extent_m: float | None = None) -> None:
    """Tether sphere (the half above the seabed), seabed and surface planes, on a 3-D axis whose
    axes are east, north and height above the seabed (so "up" is up)."""
    ext = extent_m or 1.1 * radius_m
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 37), np.linspace(0, 0.5 * np.pi, 10))
    ax.plot_wireframe(radius_m * np.cos(u) * np.cos(v), radius_m * np.sin(u) * np.cos(v),
                      np.minimum(radius_m * np.sin(v), water_depth_m), color="0.75", linewidth=0.4)
    gx, gy = np.meshgrid([-ext, ext], [-ext, ext])
    ax.plot_surface(gx, gy, np.zeros_like(gx), color="tan", alpha=0.25)
    ax.plot_surface(gx, gy, np.full_like(gx, water_depth_m), color="tab:blue", alpha=0.12)
    if flow_direction_rad is not None:
        ax.quiver(0, 0, 0.5 * water_depth_m, 0.3 * ext * math.sin(flow_direction_rad),
                  0.3 * ext * math.cos(flow_direction_rad), 0, color="tab:blue", arrow_length_ratio=0.2)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_zlabel("height above seabed (m)")
    ax.set_xlim(-ext, ext)
    ax.set_ylim(-ext, ext)
    ax.set_zlim(0, max(water_depth_m, radius_m) * 1.05)


class Renderer:
    """Draws the kites of a :class:`~kite_env.envs.batch.KiteBatch` one at a time on one figure, each with
    its recent trace (a kite's trace starts again with its episode); ``mode`` is rgb_array or human."""

    TRACE_S = 60.0
    WIDTH_PX, HEIGHT_PX = 640, 480

    def __init__(self, batch, mode: str):
        import matplotlib

        if mode == "rgb_array":
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        self.pyplot = plt
        self._draw_scene = draw_scene
        self.batch, self.mode = batch, mode
        self.traces: dict[int, deque] = {}
        self.trace_step: dict[int, float] = {}
        dpi = 80
        self.fig = plt.figure(figsize=(self.WIDTH_PX / dpi, self.HEIGHT_PX / dpi), dpi=dpi)
        self.ax = self.fig.add_subplot(1, 1, 1, projection="3d")
        self._scene_for = None
        if mode == "human":
            plt.ion()
            self.fig.show()

    def _trace(self, i: int, x: np.ndarray) -> np.ndarray:
        step = self.batch.kites[i, KS_STEPS]
        trace = self.traces.setdefault(i, deque(maxlen=int(self.TRACE_S / self.batch.dt)))
        if step <= self.trace_step.get(i, -1.0):            # a new episode since the last frame
            trace.clear()
        self.trace_step[i] = step
        trace.append(x[3:6].copy())
        return np.array(trace)

    def _scene(self, i: int) -> None:
        b = self.batch
        flow = b.flows[i]
        direction = float(b.info_buf[i, INFO_KEYS.index("flow_direction_deg")])
        key = (i, flow, direction)
        if self._scene_for == key:
            return
        ax = self.ax
        ax.clear()
        self._draw_scene(ax, b.radius_m, flow.water_depth_m, math.radians(direction))
        self.trace_line, = ax.plot([], [], [], color="tab:red", linewidth=1.0)
        self.tether_line, = ax.plot([], [], [], color="k", linewidth=0.8)
        self.body_lines = [ax.plot([], [], [], color=c, linewidth=2.0)[0]
                           for c in ("tab:green", "tab:orange", "tab:blue")]
        self.text = ax.text2D(0.02, 0.95, "", transform=ax.transAxes, fontsize=9)
        ax.view_init(elev=18, azim=-60 + direction)
        self._scene_for = key

    def render(self, i: int = 0):
        """Kite ``i``'s frame (rgb_array: an array; human: drawn, None)."""
        b = self.batch
        if b.flows[i] is None:
            return None
        self._scene(i)
        ks = b.kites[i]
        x = ks[KS_PLANT_STATE]
        tr = self._trace(i, x)
        self.trace_line.set_data_3d(tr[:, 1], tr[:, 0], -tr[:, 2])
        rot = rotation_matrix(x[STATE.slice("quaternion")])
        att = x[3:6] + rot @ b.design.tether.attachment_m
        self.tether_line.set_data_3d([0.0, att[1]], [0.0, att[0]], [0.0, -att[2]])
        scale = 0.08 * b.radius_m              # body axes x (nose), y (starboard), z (tether side)
        for k, line in enumerate(self.body_lines):
            tip = x[3:6] + scale * (1.0 if k == 0 else 0.6) * rot[:, k]
            line.set_data_3d([x[4], tip[1]], [x[3], tip[0]], [-x[5], -tip[2]])
        aux = b.aux[i]
        self.text.set_text(f"t = {ks[KS_TIME]:6.1f} s   power {aux[A_ELECTRICAL_POWER] / 1e3:6.0f} kW   "
                           f"tension {aux[A_TENSION] / 1e3:6.0f} kN   "
                           f"rudder {math.degrees(ks[KS_RUDDER]):+5.1f} deg")
        self.fig.canvas.draw()
        if self.mode == "human":
            self.fig.canvas.flush_events()
            self.pyplot.pause(1e-3)
            return None
        rgba = np.asarray(self.fig.canvas.buffer_rgba())
        return np.ascontiguousarray(rgba[..., :3])

    def close(self) -> None:
        self.pyplot.close(self.fig)
