"""Figures of the frozen turbulence: its spectrum and correlation against von Karman's, and what a
kite sees.

    python scripts/turbulence_report.py [--seeds 400] [--length 12] [--out out/turbulence]

Writes ``turbulence.png``: (a) the longitudinal 1-D spectrum of the modes (histogram of ``|k_x|``
weighted by each mode's variance along x, over ``--seeds`` seeds) against von Karman's over the
kept band, computed here by quadrature of ``E(k)``; (b) the ensemble's longitudinal correlation
along the flow against the same spectrum's, and its integral; (c) the longitudinal fluctuation
at a fixed point and along a kite's crosswind path at 12 m/s in a 1.5 m/s flow; (d) a horizontal
slice of the longitudinal fluctuation (the flow runs along x).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from tqdm import tqdm

from kite_env.flow.tidal_flow import TidalFlow
from kite_env.flow.turbulence import KE_TIMES_L, Y_HI, Y_LO, energy_spectrum_shape


def von_karman_longitudinal(k1, length_m):
    """``F11(k1)`` of the kept band, normalised to unit variance: ``int_k1 E(k)/k (1 - k1^2/k^2) dk``."""
    k_e = KE_TIMES_L / length_m
    k = np.geomspace(Y_LO * k_e, Y_HI * k_e, 20001)
    e = energy_spectrum_shape(k / k_e)
    out = np.array([np.trapezoid(np.where(k >= q, e / k * (1.0 - (q / k) ** 2), 0.0), k) for q in k1])
    return out / np.trapezoid(out, k1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=400)
    ap.add_argument("--length", type=float, default=12.0, help="integral length, m")
    ap.add_argument("--out", type=Path, default=Path("out/turbulence"))
    args = ap.parse_args(argv)
    length, speed, ti = args.length, 1.5, 0.1
    kx, wx = [], []
    for seed in tqdm(range(args.seeds), desc="seeds", unit="seed"):
        m = TidalFlow(speed=speed, turbulence_intensity=ti, turbulence_length_m=length, seed=seed).modes
        kx.append(np.abs(m[0]))
        wx.append(0.5 * m[4] ** 2 / args.seeds)
    kx, wx = np.concatenate(kx), np.concatenate(wx)
    k_e = KE_TIMES_L / length
    edges = np.geomspace(Y_LO * k_e / 20.0, Y_HI * k_e, 41)
    density = np.histogram(kx, edges, weights=wx)[0] / np.diff(edges)
    k1 = np.geomspace(edges[0], edges[-1], 300)
    f11 = von_karman_longitudinal(k1, length)

    r = np.linspace(0.0, 6.0 * length, 300)
    corr = np.array([np.sum(wx * np.cos(kx * x)) for x in r]) / np.sum(wx)
    corr_vk = np.array([np.trapezoid(f11 * np.cos(k1 * x), k1) for x in r])
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (corr[1:] + corr[:-1]) * np.diff(r))])

    flow = TidalFlow(speed=speed, turbulence_intensity=ti, turbulence_length_m=length, seed=1, water_depth_m=200.0)
    t = np.arange(0.0, 60.0, 0.05)
    p0 = np.array([0.0, 0.0, -100.0])
    fixed = np.array([flow.velocity(tt, p0)[0] - speed for tt in t])
    kite = np.array([flow.velocity(tt, p0 + np.array([speed * tt, 12.0 * tt - 360.0, 0.0]))[0] - speed for tt in t])
    xs = np.linspace(-100.0, 100.0, 161)
    field = np.array([[flow.velocity(0.0, np.array([x, y, -100.0]))[0] - speed for x in xs] for y in xs])

    fig, ax = plt.subplots(2, 2, figsize=(12, 9))
    a = ax[0, 0]
    a.loglog(0.5 * (edges[1:] + edges[:-1]) * length, density / length, "o", label=f"modes, {args.seeds} seeds")
    a.loglog(k1 * length, f11 / length, label="von Karman, kept band")
    a.set(xlabel="k1 L", ylabel="F11 / (sigma^2 L)", title="(a) longitudinal spectrum")
    a.legend()
    a = ax[0, 1]
    a.plot(r / length, corr, label="modes, ensemble")
    a.plot(r / length, corr_vk, "--", label="von Karman, kept band")
    a.plot(r / length, integral / length, ":", label="integral / L")
    a.axhline(0.0, color="k", lw=0.5)
    a.set(xlabel="r / L", ylabel="correlation", title="(b) longitudinal correlation along the flow")
    a.legend()
    a = ax[1, 0]
    a.plot(t, fixed / (ti * speed), label="fixed point")
    a.plot(t, kite / (ti * speed), label="kite crossing at 12 m/s")
    a.set(xlabel="t (s)", ylabel="u' / (TI U)", title=f"(c) what is seen, L = {length:g} m, U = {speed} m/s")
    a.legend()
    a = ax[1, 1]
    im = a.imshow(field / (ti * speed), origin="lower", extent=(xs[0], xs[-1], xs[0], xs[-1]), cmap="RdBu_r")
    fig.colorbar(im, ax=a, label="u' / (TI U)")
    a.set(xlabel="x, along the flow (m)", ylabel="y (m)", title="(d) longitudinal fluctuation at 100 m height")
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "turbulence.png"
    fig.savefig(path, dpi=110)
    print(f"integral length of the ensemble over 6 L: {integral[-1]:.2f} m (asked {length:g} m); wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
