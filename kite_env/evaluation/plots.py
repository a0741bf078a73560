"""Plots of trajectories in the manner of the thesis (figs 7.4, 8.1-8.8); needs matplotlib.

Imported lazily by scripts and the renderer: the core does not depend on matplotlib.
"""

from __future__ import annotations

import numpy as np

from kite_env.envs.render import draw_scene, pyplot
from kite_env.frames import sphere_coordinates


def trajectory_figure(traj, design, title: str = "", reference=None):
    """3-D trajectory with the tether sphere, seabed and surface, plus top and side views
    (thesis figs 8.1, 8.2, 8.4). ``reference`` is an optional (n, 3) NED path to overlay."""
    plt = pyplot()
    fig = plt.figure(figsize=(13, 5))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    draw_scene(ax, design.sphere_radius_m, traj.water_depth_m, traj.flow_direction_rad)
    n, e, h = traj.x[:, 3], traj.x[:, 4], -traj.x[:, 5]
    ax.plot(e, n, h, color="tab:red", linewidth=1.0)
    ax.scatter([e[0]], [n[0]], [h[0]], color="k", s=12)
    if reference is not None:
        ax.plot(reference[:, 1], reference[:, 0], -reference[:, 2], "k--", linewidth=0.8)
    ax.set_title(title or "trajectory")
    top = fig.add_subplot(1, 3, 2)
    top.plot(e, n, color="tab:red", linewidth=0.8)
    top.plot([0], [0], "k^")
    top.set_aspect("equal")
    top.set_xlabel("east (m)")
    top.set_ylabel("north (m)")
    top.set_title("seen from above")
    sph = traj.sphere
    side = fig.add_subplot(1, 3, 3)
    side.plot(np.degrees(sph["azimuth"]), np.degrees(sph["elevation"]), color="tab:red", linewidth=0.8)
    if reference is not None:
        ref = np.array([sphere_coordinates(p, traj.flow_direction_rad)[:2] for p in reference])
        side.plot(np.degrees(ref[:, 0]), np.degrees(ref[:, 1]), "k--", linewidth=0.8, label="reference")
        side.legend(loc="upper right")
    side.set_xlabel("azimuth from downstream (deg, + right seen from the swivel)")
    side.set_ylabel("elevation (deg)")
    side.set_title("on the tether sphere")
    side.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def time_series_figure(traj, design, title: str = ""):
    """Angle of attack, sideslip, speed (thesis figs 8.6-8.8), power, tension, rudder, depth."""
    plt = pyplot()
    L = traj.loads
    t = traj.t
    fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex=True)
    ax = axes.ravel()
    ax[0].plot(t, np.degrees(L["alpha"]))
    ax[0].set_ylabel("angle of attack (deg)")
    ax[1].plot(t, np.degrees(L["beta"]))
    ax[1].set_ylabel("sideslip (deg)")
    ax[2].plot(t, L["speed"], label="apparent")
    ax[2].plot(t, np.linalg.norm(L["flow_ned"], axis=1), label="flow")
    ax[2].set_ylabel("speed (m/s)")
    ax[2].legend(loc="upper right")
    ax[3].plot(t, L["power_w"] / 1e3)
    ax[3].set_ylabel("electrical power (kW)")
    ax[4].plot(t, L["tension_n"] / 1e3)
    ax[4].axhline(design.tether.breaking_load_n / 1e3, color="r", linestyle="--", linewidth=0.8)
    ax[4].set_ylabel("tether tension (kN)")
    ax[5].plot(t, np.degrees(traj.rudder), label="rudder")
    ax[5].plot(t, np.degrees(traj.rudder_cmd), linestyle=":", label="command")
    ax[5].set_ylabel("rudder (deg)")
    ax[5].legend(loc="upper right")
    for a in ax[4:]:
        a.set_xlabel("time (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def position_history_figure(traj, title: str = ""):
    """Position components and flow against time (thesis fig 7.4's history plot)."""
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for i, name in enumerate(("north", "east")):
        ax[0].plot(traj.t, traj.x[:, 3 + i], label=name)
    ax[0].plot(traj.t, -traj.x[:, 5], label="height above seabed")
    ax[0].set_ylabel("position (m)")
    ax[0].legend(loc="upper right")
    flow = traj.loads["flow_ned"]
    ax[1].plot(traj.t, flow[:, 0], label="flow north")
    ax[1].plot(traj.t, flow[:, 1], label="flow east")
    ax[1].set_ylabel("flow (m/s)")
    ax[1].set_xlabel("time (s)")
    ax[1].legend(loc="upper right")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    return fig
