"""Write the example site of configs/sites/ (made up, not measured).

    python scripts/make_example_site.py

A semi-diurnal channel 100 m deep: the surface speed is the sum of two harmonic constituents,
M2 (1.9 m/s, 12.42 h) and S2 (0.5 m/s, 12.00 h), so that spring tides peak at 2.4 m/s and neap
tides at 1.4 m/s over the 14.77-day spring-neap cycle; flood towards 30 deg and ebb towards
210 deg (the flow directions of the thesis's figs 8.4 and 6.2); a 1/7 power-law profile with
height above the seabed. 15 days every 20 minutes at 5, 25, 50, 75 and 100 m.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "configs" / "sites"
M2 = (1.9, 44714.0)          # amplitude m/s, period s
S2 = (0.5, 43200.0)
WATER_DEPTH_M = 100.0
HEIGHTS_M = (5.0, 25.0, 50.0, 75.0, 100.0)
STEP_S = 1200.0
DAYS = 15.0

DESCRIPTION = ("Semi-diurnal channel, 100 m deep: M2 1.9 m/s + S2 0.5 m/s at the surface (springs 2.4, neaps 1.4), "
               "flood 30 deg / ebb 210 deg, 1/7 power-law shear; 15 days every 20 min at 5-100 m above the seabed")
TOML = f"""# A made-up tidal site (not measured): scripts/make_example_site.py wrote it and its record.
name = "example"
description = "{DESCRIPTION}"
provenance = "Made up for kite_env by scripts/make_example_site.py from two harmonic constituents; no measurement"
water_depth_m = {WATER_DEPTH_M}
table = "example.csv"
"""


def main() -> int:
    t = np.arange(0.0, DAYS * 86400.0 + 1.0, STEP_S)
    s = M2[0] * np.sin(2 * np.pi * t / M2[1]) + S2[0] * np.sin(2 * np.pi * t / S2[1])
    rows = ["time_s,height_m,speed_m_s,direction_deg"]
    for ti, si in zip(t, s, strict=True):
        for h in HEIGHTS_M:
            speed = abs(si) * (h / WATER_DEPTH_M) ** (1.0 / 7.0)
            rows.append(f"{ti:.0f},{h:g},{speed:.4f},{30.0 if si >= 0.0 else 210.0:g}")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "example.csv").write_text("\n".join(rows) + "\n")
    (OUT / "example.toml").write_text(TOML)
    print(f"wrote {OUT / 'example.toml'} and {OUT / 'example.csv'} ({len(rows) - 1} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
