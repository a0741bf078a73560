"""The ceiling's table (docs/ceiling.md): the optimum, its replay on the compiled plant and the
baseline's fraction of it, for designs at steady flows below rated.

    python scripts/ceiling_table.py --cases deep_green:1.3 ncsu_fullscale:1.4 --out out/ceiling
    python scripts/ceiling_table.py --cases deep_green:1.0 deep_green:1.3 --docs docs/_generated/ceiling

Each case writes ``ceiling.json``, ``orbit.png`` and ``orbit.npz`` under ``OUT/<design>_<speed>``
(``kite-env ceiling``'s output); the table goes to ``OUT/table.md`` and the records to
``OUT/table.json``. ``--docs DIR`` also copies each case's ``ceiling.json`` and ``orbit.png`` there.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from tqdm import tqdm

from agents import make_agent
from kite_env.ceiling.api import ceiling, write_ceiling


def table(records: list[dict]) -> str:
    rows = ["| design | flow m/s | ceiling kW | period s | replay kW (error) | baseline kW | period s | "
            "baseline / ceiling | IPOPT status, iterations, time |", "|---|---|---|---|---|---|---|---|---|"]
    for r in records:
        s = r["solver"]
        rows.append(f"| {r['design']} | {r['flow_speed_m_s']:g} | {r['mean_power_w'] / 1e3:.1f} | "
                    f"{r['period_s']:.1f} | "
                    f"{r['replay_mean_power_w'] / 1e3:.1f} ({100 * r['replay_error']:+.1f} %) | "
                    f"{r['baseline_mean_power_w'] / 1e3:.1f} | {r['baseline_period_s']:.1f} | "
                    f"{r['baseline_fraction_of_ceiling']:.3f} | {s['status']}, {s['iterations']}, "
                    f"{s['solve_time_s'] / 60:.1f} min (N = {s['n_intervals']}) |")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", required=True, help="DESIGN:SPEED ...")
    ap.add_argument("--intervals", type=int, default=None)
    ap.add_argument("--max-iter", type=int, default=400)
    ap.add_argument("--out", type=Path, default=Path("out/ceiling"))
    ap.add_argument("--docs", type=Path, default=None)
    args = ap.parse_args(argv)
    cases = []
    for c in args.cases:
        design, _, speed = c.partition(":")
        cases.append((design, float(speed)))
    records = []
    for design, speed in tqdm(cases, desc="ceilings", unit="case"):
        record = ceiling(make_agent("baseline", design=design), design, speed, n_intervals=args.intervals,
                         max_iter=args.max_iter, print_level=0)
        out = args.out / f"{design}_{speed:g}"
        write_ceiling(record, out)
        records.append({k: v for k, v in record.items() if k != "series"})
        tqdm.write(table(records[-1:]).splitlines()[-1])
        if args.docs:
            args.docs.mkdir(parents=True, exist_ok=True)
            for name in ("ceiling.json", "orbit.png"):
                shutil.copy(out / name, args.docs / f"{design}_{speed:g}_{name}")
    (args.out / "table.json").write_text(json.dumps(records, indent=1) + "\n")
    (args.out / "table.md").write_text(table(records) + "\n")
    print(table(records))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
