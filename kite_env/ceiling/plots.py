"""The ceiling's figure (:doc:`/ceiling`): the optimal orbit against the baseline's, in the
crosswind plane and over the phase; needs matplotlib (imported lazily)."""

from __future__ import annotations

import numpy as np

from kite_env.plant.layout import STATE_SIZE


def orbit_figure(opt, flown, baseline, record):
    """Four panels: the path in the crosswind plane (east against height above the seabed), and
    electrical power, tension and rudder against the phase ``t / T``, each for the optimum (its
    collocation points), its open-loop replay on the compiled plant, and the baseline's cycle."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True)
    phase_opt = opt.points["t"] / opt.period_s
    phase_rep = flown["t"] / opt.period_s
    phase_base = baseline.t / baseline.period_s
    lines = (("optimum", "C0", "-"), ("replay on the compiled plant", "C2", "--"), ("baseline", "C3", "-"))
    ax = axes[0, 0]
    ax.plot(opt.points["x"][:, 4], -opt.points["x"][:, 5], lines[0][1], label=lines[0][0])
    ax.plot(flown["x"][:, 4], -flown["x"][:, 5], lines[1][1], ls="--", label=lines[1][0])
    ax.plot(baseline.x[:, 4], -baseline.x[:, 5], lines[2][1], label=lines[2][0])
    lim = record["limits"]
    ax.axhline(lim["seabed_m"], color="k", lw=0.8, ls=":")
    ax.axhline(lim["water_depth_m"] - lim["surface_m"], color="k", lw=0.8, ls=":", label="depth limits")
    ax.set_xlabel("east (crosswind), m")
    ax.set_ylabel("height above the seabed, m")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    series = ((axes[0, 1], "power_w", 1e-3, "electrical power, kW"),
              (axes[1, 0], "tension_n", 1e-3, "tension, kN"),
              (axes[1, 1], "rudder", np.degrees(1.0), "rudder, deg"))
    for ax, key, k, label in series:
        if key == "rudder":
            ys = (opt.points["x"][:, STATE_SIZE], flown["rudder_rad"], baseline.rudder_rad)
        else:
            ys = (opt.points[key], flown[key], getattr(baseline, key))
        for (name, colour, style), phase, y in zip(lines, (phase_opt, phase_rep, phase_base), ys, strict=True):
            ax.plot(phase, k * np.asarray(y), color=colour, ls=style, label=name)
        ax.set_xlabel("phase t / T")
        ax.set_ylabel(label)
    axes[1, 0].axhline(1e-3 * lim["tension_n"], color="k", lw=0.8, ls=":", label="breaking load / 1.5")
    axes[1, 1].axhline(np.degrees(lim["rudder_rad"]), color="k", lw=0.8, ls=":")
    axes[1, 1].axhline(-np.degrees(lim["rudder_rad"]), color="k", lw=0.8, ls=":")
    fig.suptitle(f"{record['design']} at {record['flow_speed_m_s']:g} m/s: ceiling "
                 f"{record['mean_power_w'] / 1e3:.1f} kW (T = {record['period_s']:.1f} s), replay "
                 f"{record['replay_mean_power_w'] / 1e3:.1f} kW, "
                 f"baseline {record['baseline_mean_power_w'] / 1e3:.1f} kW "
                 f"(T = {record['baseline_period_s']:.1f} s)")
    return fig
