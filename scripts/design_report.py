"""A design's key figures and its response surface against its table (thesis fig 7.3).

    python scripts/design_report.py deep_green [ncsu_fullscale ...] [--out out/design_report] [--no-flight]

Prints (and writes as ``report.md``) mass, buoyancy, mass centre, inertia, added mass, tether,
best L/D and its CL, Loyd power at 1.0/1.5/2.0/2.5 m/s, the drag budget at trim (wing, bodies,
tail, induced, tether, turbine), the pitch stiffness with the tail at the free stream and in the
wing's downwash, the directional stability over alpha, the stall, and the fit quality; flies the
design's baseline for 300 s in a 1.6 m/s flow for the speed ratio it reaches; plots each
coefficient over alpha and beta with the table points on the fitted surface (``coefficients.png``),
the cuts through trim (``cuts.png``) and CL, CD and Cn_beta over alpha (``stall_stability.png``).
With several designs it ends with one table of them side by side (``summary.md``).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from kite_env import load_design
from kite_env.design.trim import (
    directional_stability,
    drag_budget,
    glide_figures,
    loyd_power_w,
    pitch_stiffness,
    rudder_power,
    tether_drag_coefficient,
    turbine_thrust_coefficient,
)
from kite_env.hydro.table import COEFFICIENTS

FLOWS = (1.0, 1.5, 2.0, 2.5)
STABILITY_ALPHAS_DEG = (-5.0, 0.0, 5.0, 10.0, 15.0)
FLIGHT = {"flow": {"speed": 1.6, "direction_deg": 200.0, "turbulence_intensity": 0.08}, "duration_s": 300.0,
          "seed": 102}


def flown_speed_ratio(design) -> dict:
    """The design's baseline in a 1.6 m/s turbulent flow for 300 s (water 0.98 tether-sphere
    radii, starting at 0.4 of them): mean apparent speed over the flow, power, Loyd efficiency."""
    from agents import make_agent
    from kite_env.evaluation.benchmark import run_episode

    r_m = design.sphere_radius_m
    sc = {**FLIGHT, "design": design.name, "flow": {**FLIGHT["flow"], "water_depth_m": round(0.98 * r_m, 1)},
          "depth": round(0.4 * r_m, 1)}
    r = run_episode(make_agent("baseline", design=design.name), sc, keep_trajectory=True)
    tr = r["trajectory"]
    ratio = float(np.mean(tr["plant"].loads["speed"][1:] / tr["flow_speed_m_s"][1:]))
    return {"speed_ratio": ratio, "mean_power_w": r["mean_power_w"], "loyd_efficiency": r["loyd_efficiency"],
            "outside_envelope": r["envelope_exceeded_fraction"], "end": r["termination_reason"] or "time limit"}


def figures(design, flight: bool = True) -> dict:
    """The design's figures of the summary table."""
    g, g0 = glide_figures(design), glide_figures(design, with_tether=False)
    budget = drag_budget(design)
    parts = budget["parts"]
    kite = sum(v for k, v in parts.items() if k not in ("tether", "turbine"))
    total = kite + parts["tether"] + parts["turbine"]
    alphas = np.radians(STABILITY_ALPHAS_DEG + (math.degrees(design.stall_alpha_rad),))
    out = {"mass_kg": design.mass_kg, "ld_tether": g["best_ld"], "ld_alone": g0["best_ld"],
           "loyd_factor": g["loyd_factor"], "predicted_ratio": budget["cl"] / total,
           "cn_beta": directional_stability(design, alphas), "stall_deg": math.degrees(design.stall_alpha_rad),
           "cl_max": design.hydro.lift_maximum(design.reference_speed_m_s)[1],
           "r2": {k: design.hydro.report[k]["r2"] for k in COEFFICIENTS}, "stiffness": pitch_stiffness(design)}
    if flight:
        out["flight"] = flown_speed_ratio(design)
    return out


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
    budget = drag_budget(design)
    parts = budget["parts"]
    kite = sum(v for k, v in parts.items() if k not in ("tether", "turbine"))
    total = kite + parts["tether"] + parts["turbine"]
    lines += [f"Drag budget at trim (alpha {budget['alpha_deg']:.1f} deg, CL {budget['cl']:.3f}), per qbar S "
              "(profile drag of each part, the airplane's induced drag, the tether by the 1/4 rule, the turbine "
              "C_T A / S):", "", "| part | CD | share |", "|---|---|---|"]
    lines += [f"| {k} | {v:.4f} | {v / total:.1%} |" for k, v in parts.items() if abs(v) > 0.0]
    lines += [f"| kite (sum; the surface has {budget['kite_cd_surface']:.4f}) | {kite:.4f} | {kite / total:.1%} |",
              f"| total | {total:.4f} | |",
              f"| L/D with tether and turbine (speed ratio of straight crosswind flight) | "
              f"{budget['cl'] / total:.2f} | |", ""]
    stiff = pitch_stiffness(design)
    lines += ["Pitch stiffness at trim, per rad (dCm/dalpha about the attachment includes the turbine and the "
              "sphere's pitch damping; each case with its own trim attachment):", "",
              "| case | CL_alpha | tail's share | dCm/dalpha (mass centre) | attachment x (m) | "
              "dCm/dalpha (attachment) |", "|---|---|---|---|---|---|"]
    for case, label in (("free_stream_tail", "tail at the free stream (before)"),
                        ("downwash", "tail in the downwash (now)"), ("surface", "fitted surface (now)")):
        if case in stiff:
            c = stiff[case]
            share = f"{c['tail_cl_alpha']:.3f}" if "tail_cl_alpha" in c else "-"
            lines.append(f"| {label} | {c['cl_alpha']:.3f} | {share} | {c['dcm_dalpha_cg']:.3f} | "
                         f"{c['attachment_x_m']:+.3f} | {c['dcm_dalpha_attachment']:.3f} |")
    dw = design.hydro.table.provenance.get("downwash")
    if dw:
        lines += ["", f"Downwash: {dw['model']}; eps0 {dw['eps0_deg']:.2f} deg, d eps/d alpha {dw['deps_dalpha']:.3f} "
                      f"(wing AR {dw['wing_aspect_ratio']:.2f})."]
    alphas = np.radians(STABILITY_ALPHAS_DEG
                        + (math.degrees(design.trim_alpha_rad), math.degrees(design.stall_alpha_rad)))
    cnb = directional_stability(design, alphas)
    cnd = rudder_power(design, alphas)
    lines += ["", "Directional stability about the mass centre (fitted surface, reference speed):", "",
              "| alpha (deg) | " + " | ".join(f"{math.degrees(a):.1f}" for a in alphas) + " |",
              "|---|" + "---|" * len(alphas),
              "| Cn_beta (/rad) | " + " | ".join(f"{v:+.4f}" for v in cnb) + " |",
              "| Cn_delta (/rad) | " + " | ".join(f"{v:+.4f}" for v in cnd) + " |",
              "| sideslip per rudder, Cn_delta / Cn_beta | " + " | ".join(f"{d / b:.2f}" for d, b in zip(cnd, cnb,
                                                                                                   strict=True)) + " |",
              "", f"Stall: CL max {design.hydro.lift_maximum(design.reference_speed_m_s)[1]:.3f} at "
                  f"{math.degrees(design.stall_alpha_rad):.1f} deg (the env's stall limit)."]
    post = design.hydro.table.provenance.get("post_stall")
    if post:
        lines += [f"Post-stall: {post['model']}; " + "; ".join(
            f"{ps['surface']} AR {ps['aspect_ratio']:.2f}, CD_max {ps['cd_max']:.3f}, stall at "
            + ", ".join(f"{a:.1f}" for a in ps["stall_alpha_deg"]) + " deg over "
            + ", ".join(f"{v:g}" for v in ps["speeds_m_s"]) + " m/s" for ps in post["surfaces"]) + "."]
    lines.append("")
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


def plot_stall_stability(design, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = design.hydro
    a = np.linspace(*s.envelope[0], 300)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for v in np.unique(s.table.inputs[:, 2]):
        c = s.coefficients(a, 0.0, v, 0.0, 0.0)
        axes[0].plot(np.degrees(a), c[:, 1], label=f"{v:g} m/s")
        axes[1].plot(np.degrees(a), c[:, 0], label=f"{v:g} m/s")
    t = s.table.to_body_frame()
    on = (t.inputs[:, 1] == 0) & (t.inputs[:, 3] == 0) & (t.inputs[:, 4] == 0)
    axes[0].plot(np.degrees(t.inputs[on, 0]), t.outputs[on, 1], "k.", markersize=3, label="table")
    axes[1].plot(np.degrees(t.inputs[on, 0]), t.outputs[on, 0], "k.", markersize=3, label="table")
    axes[0].axvline(math.degrees(design.stall_alpha_rad), color="r", linestyle="--", label="stall angle")
    axes[2].plot(np.degrees(a), directional_stability(design, a), "b-")
    axes[2].axhline(0.05, color="r", linestyle="--", label="0.05 /rad")
    for ax, label in zip(axes, ("CL", "CD", "Cn_beta about the mass centre (/rad)"), strict=True):
        ax.set_xlabel("alpha (deg)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{design.name}: stall and directional stability (beta, yaw rate, rudder 0)")
    fig.tight_layout()
    fig.savefig(out / "stall_stability.png", dpi=100)
    plt.close(fig)


def summary(named: dict[str, dict]) -> str:
    """The designs side by side."""
    names = list(named)
    rows = [("mass (kg)", lambda f: f"{f['mass_kg']:,.0f}"),
            ("best L/D with tether / kite alone", lambda f: f"{f['ld_tether']:.1f} / {f['ld_alone']:.1f}"),
            ("Loyd factor CL^3/CD^2 (tether included)", lambda f: f"{f['loyd_factor']:.0f}"),
            ("speed ratio at trim, CL / CD with tether and turbine", lambda f: f"{f['predicted_ratio']:.1f}"),
            ("speed ratio flown (baseline, 1.6 m/s, 300 s)",
             lambda f: f"{f['flight']['speed_ratio']:.2f} ({f['flight']['end']})" if "flight" in f else "-"),
            ("  its power, Loyd efficiency, time outside the table",
             lambda f: (f"{f['flight']['mean_power_w'] / 1e3:.0f} kW, {f['flight']['loyd_efficiency']:.3f}, "
                        f"{f['flight']['outside_envelope']:.1%}") if "flight" in f else "-"),
            ("Cn_beta (/rad) at alpha " + ", ".join(f"{a:g}" for a in STABILITY_ALPHAS_DEG) + ", stall",
             lambda f: ", ".join(f"{v:+.3f}" for v in f["cn_beta"])),
            ("stall angle (deg), CL max", lambda f: f"{f['stall_deg']:.1f}, {f['cl_max']:.3f}"),
            ("fit R^2 CD, CL, CSF, Croll, Cpitch, Cyaw",
             lambda f: ", ".join(f"{f['r2'][k]:.4f}" for k in COEFFICIENTS)),
            ("CL_alpha, tail's share (/rad): free stream -> downwash",
             lambda f: (_before_after(f["stiffness"], "cl_alpha") + "; "
                        + _before_after(f["stiffness"], "tail_cl_alpha"))),
            ("dCm/dalpha about the attachment (/rad): free stream -> downwash",
             lambda f: _before_after(f["stiffness"], "dcm_dalpha_attachment"))]
    lines = ["| | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    lines += [f"| {label} | " + " | ".join(fn(named[n]) for n in names) + " |" for label, fn in rows]
    return "\n".join(lines)


def _before_after(stiff: dict, key: str) -> str:
    if "free_stream_tail" not in stiff:
        return "- (no tail)"
    return f"{stiff['free_stream_tail'][key]:.3f} -> {stiff['downwash'][key]:.3f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("design", nargs="+", help="built-in design names or design files")
    ap.add_argument("--out", type=Path, default=Path("out/design_report"))
    ap.add_argument("--no-flight", action="store_true", help="skip the baseline flight (the flown speed ratio)")
    args = ap.parse_args(argv)
    named = {}
    for name in args.design:
        design = load_design(name)
        out = args.out / design.name
        out.mkdir(parents=True, exist_ok=True)
        text = report(design)
        print(text)
        (out / "report.md").write_text(text + "\n")
        plot(design, out)
        plot_stall_stability(design, out)
        named[design.name] = figures(design, flight=not args.no_flight)
        print(f"wrote {out}/report.md, coefficients.png, cuts.png, stall_stability.png\n")
    table = summary(named)
    print(table)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.md").write_text(table + "\n")
    print(f"wrote {args.out}/summary.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
