"""A design's key figures and its response surface against its table (thesis fig 7.3).

    python scripts/design_report.py deep_green [--out out/design_report]

Prints (and writes as ``report.md``) mass, buoyancy, mass centre, inertia, added mass, tether,
best L/D and its CL, Loyd power at 1.0/1.5/2.0/2.5 m/s and the fit quality; plots each
coefficient over alpha and beta with the table points on the fitted surface
(``coefficients.png``) and the cuts through trim (``cuts.png``).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from kite_env import load_design
from kite_env.hydro import COEFFICIENTS
from kite_env.trim import glide_figures, loyd_power_w, tether_drag_coefficient, turbine_thrust_coefficient

FLOWS = (1.0, 1.5, 2.0, 2.5)


def matrix_md(m: np.ndarray, fmt: str = "{:.0f}") -> str:
    return "\n".join("    " + "  ".join(fmt.format(v).rjust(9) for v in row) for row in m)


def report(design) -> str:
    g = glide_figures(design)
    g0 = glide_figures(design, with_tether=False)
    loyd = loyd_power_w(design, np.array(FLOWS), g)
    t = design.tether
    lines = [
        f"# {design.name}", "", design.description, "",
        "| quantity | value |", "|---|---|",
        f"| mass | {design.mass_kg:,.0f} kg |",
        f"| displaced volume | {design.volume_m3:.3f} m^3 |",
        f"| buoyancy - weight | {design.buoyancy_n - design.weight_n:+,.0f} N |",
        f"| mass centre (design frame) | {np.round(design.mass_centre_design_m, 3).tolist()} m |",
        f"| centre of volume (from the mass centre) | {np.round(design.centre_of_volume_m, 3).tolist()} m |",
        f"| tether attachment (from the mass centre) | {np.round(t.attachment_m, 3).tolist()} m |",
        f"| tether | {t.length_m:g} m, k = {t.stiffness_n_per_m / 1e3:,.0f} kN/m, "
        f"c = {t.damping_n_s_per_m / 1e3:,.1f} kN s/m, "
        f"breaking {t.breaking_load_n / 1e3:,.0f} kN |",
        f"| tether drag (1/4 rule) | Cd {t.drag_coefficient:g} on {t.diameter_m:g} m: {t.drag_area_m2:.3f} m^2, "
        f"dCD = {tether_drag_coefficient(design):.4f} |",
        f"| turbine | {design.turbine.count} x {design.turbine.diameter_m:g} m, "
        f"CT {design.turbine.thrust_coefficient:g}, "
        f"CP {design.turbine.power_coefficient:g}, rated {design.turbine.rated_power_w / 1e3:,.0f} kW; "
        f"thrust per qS {turbine_thrust_coefficient(design):.4f} |",
        f"| trim angle of attack | {math.degrees(design.trim_alpha_rad):.1f} deg |",
        f"| best L/D (with tether) | {g['best_ld']:.2f} at CL {g['best_ld_cl']:.3f}, "
        f"alpha {math.degrees(g['best_ld_alpha_rad']):.1f} deg |",
        f"| best L/D (kite alone) | {g0['best_ld']:.2f} at CL {g0['best_ld_cl']:.3f} |",
        f"| Loyd optimum CL^3/CD^2 (with tether) | {g['loyd_factor']:.1f} at CL {g['loyd_cl']:.3f}, "
        f"CD {g['loyd_cd']:.4f}, "
        f"alpha {math.degrees(g['loyd_alpha_rad']):.1f} deg |",
        f"| kite speed at Loyd's optimum, 2/3 (CL/CD) | {2 / 3 * g['loyd_cl'] / g['loyd_cd']:.1f} x the flow |",
        "| Loyd power | " + ", ".join(f"{v:g} m/s: {p / 1e3:,.0f} kW" for v, p in zip(FLOWS, loyd, strict=True)) + " |",
        f"| roll, pitch damping Clp, Cmq | {design.damping.roll_clp:.3f}, {design.damping.pitch_cmq:.2f} |",
        f"| inertia realizable (I1 + I2 >= I3) | {design.inertia_realizable} |",
        "", "Inertia about the mass centre (kg m^2):", "", matrix_md(design.inertia_kg_m2), "",
        "Added mass (kg, kg m, kg m^2), body axes at the mass centre:", "", matrix_md(design.added_mass), "",
    ]
    if design.mass_breakdown:
        lines += ["| component | mass (kg) |", "|---|---|"]
        lines += [f"| {n} | {m:,.0f} |" for n, m in design.mass_breakdown]
        lines.append("")
    lines += ["Response surface (dense tensor " + "x".join(map(str, design.hydro.shape))
              + f", {design.hydro.coef.shape[1]} terms):", "", design.hydro.report_table, ""]
    return "\n".join(lines)


def plot(design, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = design.hydro
    table = s.table.to_body_frame()
    x = table.inputs
    v_levels = np.unique(x[:, 2])
    v_mid = v_levels[len(v_levels) // 2]
    on = (x[:, 2] == v_mid) & (x[:, 3] == 0) & (x[:, 4] == 0)
    a = np.linspace(*s.envelope[0], 40)
    b = np.linspace(*s.envelope[1], 30)
    aa, bb = np.meshgrid(a, b)
    fit = s.coefficients(aa, bb, v_mid, 0.0, 0.0)
    fig = plt.figure(figsize=(15, 9))
    for k, name in enumerate(COEFFICIENTS):
        ax = fig.add_subplot(2, 3, k + 1, projection="3d")
        ax.plot_surface(np.degrees(aa), np.degrees(bb), fit[..., k], cmap="viridis", alpha=0.6, linewidth=0)
        ax.scatter(np.degrees(x[on, 0]), np.degrees(x[on, 1]), table.outputs[on, k], color="r", s=8)
        ax.set_xlabel("alpha (deg)")
        ax.set_ylabel("beta (deg)")
        ax.set_title(f"{name}  (R^2 {s.report[name]['r2']:.4f})")
    fig.suptitle(f"{design.name}: table (red) over the fitted surface, V = {v_mid:g} m/s, r = 0, rudder 0")
    fig.tight_layout()
    fig.savefig(out / "coefficients.png", dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(3, 6, figsize=(18, 8))
    trim = x[np.argmin(np.abs(x[:, 0] - design.trim_alpha_rad)), 0]
    cuts = [("alpha (deg)", 0, on & (x[:, 1] == 0)),
            ("beta (deg)", 1, (x[:, 0] == trim) & (x[:, 2] == v_mid) & (x[:, 3] == 0) & (x[:, 4] == 0)),
            ("rudder (deg)", 4, (x[:, 0] == trim) & (x[:, 2] == v_mid) & (x[:, 3] == 0) & (x[:, 1] == 0))]
    for row, (label, var, mask) in enumerate(cuts):
        grid = np.linspace(*s.envelope[var], 60)
        args = [np.full_like(grid, trim), np.zeros_like(grid), np.full_like(grid, v_mid), np.zeros_like(grid),
                np.zeros_like(grid)]
        args[var] = grid
        curve = s.coefficients(*args)
        for k, name in enumerate(COEFFICIENTS):
            ax = axes[row, k]
            ax.plot(np.degrees(grid), curve[:, k], "b-", linewidth=1)
            ax.plot(np.degrees(x[mask, var]), table.outputs[mask, k], "r.", markersize=5)
            ax.set_xlabel(label)
            if row == 0:
                ax.set_title(name)
            ax.grid(True, alpha=0.3)
    fig.suptitle(f"{design.name}: cuts through trim (alpha {math.degrees(trim):.0f} deg), table points red, fit blue")
    fig.tight_layout()
    fig.savefig(out / "cuts.png", dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("design", nargs="+", help="built-in design names or design files")
    ap.add_argument("--out", type=Path, default=Path("out/design_report"))
    args = ap.parse_args(argv)
    for name in args.design:
        design = load_design(name)
        out = args.out / design.name
        out.mkdir(parents=True, exist_ok=True)
        text = report(design)
        print(text)
        (out / "report.md").write_text(text + "\n")
        plot(design, out)
        print(f"wrote {out}/report.md, coefficients.png, cuts.png\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
