"""The results table on a toy budget: runs two at a time, honest selection, figures, resumability."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

from agents.cli import rl_table  # noqa: E402

SCENARIO = """
[[scenarios]]
name = "{name}"
design = "{design}"
flow = {{ speed = {speed}, direction_deg = {direction}, turbulence_intensity = 0.05, water_depth_m = 105.0 }}
depth = 50.0
seed = {seed}
"""


def suite(path: Path, rows) -> str:
    text = "[defaults]\nduration_s = 20.0\n" + "".join(
        SCENARIO.format(name=n, design=d, speed=s, direction=a, seed=k) for n, d, s, a, k in rows)
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    root = tmp_path_factory.mktemp("table")
    nominal = suite(root / "nominal.toml", [("n-dg", "deep_green", 1.6, 30.0, 1), ("n-ncsu", "ncsu_fullscale", 1.6,
                                                                                   200.0, 2)])
    hard = suite(root / "hard.toml", [("h-dg", "deep_green", 2.3, 120.0, 3)])
    pick = suite(root / "pick.toml", [("p-dg", "deep_green", 1.4, 300.0, 4)])
    ev = f"eval={{suite='{pick}',freq_steps=400}}"
    config = root / "table.toml"
    config.write_text(f"""budget_min = 0.2
seeds = [0, 1]
parallel = 2
suites = ["{nominal}", "{hard}"]
selection = "{pick}"
[algorithms]
ppo = {{ config = "ppo_scratch", hyperparams = [
    "n_steps=64", "batch_size=64", "n_epochs=2", "designs={{deep_green=2}}", "{ev}"] }}
ars_small = {{ algo = "ars", config = "ars", hyperparams = [
    "n_delta=2", "designs={{deep_green=1}}", "env_kwargs={{episode_length_s=10.0}}", "{ev}"] }}
""")
    out = root / "out"
    assert rl_table.main(["--config", str(config), "--out", str(out)]) == 0
    return {"config": config, "out": out, "suites": {"nominal": nominal, "hard": hard}, "pick": pick}


def test_every_run_trains_within_its_budget_and_flies_the_reported_suites(toy):
    out = toy["out"]
    report = json.loads((out / "table.json").read_text())
    assert set(report["algorithms"]) == {"ppo", "ars_small"} and report["suites"] == ["nominal", "hard"]
    for row, runs in report["algorithms"].items():
        algo = row.split("_")[0]                                # a variant's row names its algorithm
        assert [r["seed"] for r in runs] == [0, 1]
        for r in runs:
            run = Path(r["run"])
            meta = json.loads((run / "policy.json").read_text())
            assert meta["algo"] == algo and meta["stopped_by"] == "time_budget"
            assert meta["wall_clock_s"] >= 12.0          # the 0.2-min budget spent (its promptness: TimeBudget's test)
            assert meta["cpu"] is not None
            # the model is the best evaluation on the selection suite, never a reported one
            assert r["model"] == str(run / "best" / "model.zip")
            assert json.loads((run / "best" / "policy.json").read_text())["hyperparams"]["eval"]["suite"] == toy["pick"]
            assert (run / "evaluations.csv").exists()
            for name in ("nominal", "hard"):
                flown = json.loads((run / f"eval_{name}" / "results.json").read_text())["scenarios"]
                fig = r["suites"][name]
                assert fig["mean_power_kw"] == pytest.approx(np.mean([s["mean_power_w"] for s in flown]) / 1e3)
                assert fig["return"] == pytest.approx(sum(s["return"] for s in flown))
                assert fig["energy_kwh"] == pytest.approx(sum(s["energy_kwh"] for s in flown))
                assert fig["flown_fraction"] == pytest.approx(np.mean([s["flown_fraction"] for s in flown]))
                assert fig["terminations"] == sum(s["terminated"] for s in flown)
            assert "--total-timesteps" in r["repeat_command"] and "--time-budget-min" not in r["repeat_command"]
    for name in ("nominal", "hard", "pick"):
        assert (out / f"baseline_{name}" / "results.json").exists()
    assert (out / "learning_curves.png").stat().st_size > 10_000
    assert (out / "table.csv").read_text().count("\n") == 4 + 1 + 1        # header, 4 runs, the baseline


def test_table_rows_are_mean_and_std_over_seeds(toy):
    report = json.loads((toy["out"] / "table.json").read_text())
    text = (toy["out"] / "table.md").read_text()
    for algo, runs in report["algorithms"].items():
        power = np.array([r["suites"]["nominal"]["mean_power_kw"] for r in runs])
        ret = np.array([r["suites"]["hard"]["return"] for r in runs])
        row = next(line for line in text.splitlines() if line.startswith(f"| {algo} |"))
        assert f"{power.mean():.0f} ± {power.std(ddof=1):.0f}" in row
        assert f"{ret.mean():.0f} ± {ret.std(ddof=1):.0f}" in row
    base = json.loads((toy["out"] / "baseline_nominal" / "results.json").read_text())["scenarios"]
    row = next(line for line in text.splitlines() if line.startswith("| baseline |"))
    assert f"| {np.mean([s['mean_power_w'] for s in base]) / 1e3:.0f} |" in row


def test_the_table_resumes_and_retrains_only_a_run_that_was_cut_off(toy):
    out = toy["out"]
    runs = sorted((out / "runs").iterdir())
    stamps = {p: p.stat().st_mtime_ns for r in runs for p in [r / "policy.json", *r.glob("eval_*/results.json")]}
    cut = out / "runs" / "ars_small_s1" / "policy.json"
    meta = json.loads(cut.read_text())
    del meta["wall_clock_s"]                                  # as a run killed before its end leaves it
    cut.write_text(json.dumps(meta))
    assert rl_table.main(["--config", str(toy["config"]), "--out", str(out), "--algos", "ars_small"]) == 0
    for path, stamp in stamps.items():
        if "ars_small_s1" in str(path):
            assert path.stat().st_mtime_ns != stamp, path     # trained and flown again
        else:
            assert path.stat().st_mtime_ns == stamp, path     # untouched
    assert json.loads(cut.read_text())["wall_clock_s"] > 0


def test_a_model_is_never_chosen_on_a_reported_suite(toy, tmp_path):
    cfg = toy["config"].read_text()
    same = tmp_path / "same.toml"
    same.write_text(cfg.replace(f'selection = "{toy["pick"]}"', f'selection = "{toy["suites"]["hard"]}"'))
    with pytest.raises(SystemExit, match="the selection suite .* is one of the reported suites"):
        rl_table.main(["--config", str(same), "--out", str(tmp_path / "o"), "--report-only"])
    chosen_on_hard = tmp_path / "hard_eval.toml"
    chosen_on_hard.write_text(cfg.replace(f"suite='{toy['pick']}'", f"suite='{toy['suites']['hard']}'"))
    with pytest.raises(SystemExit, match="selects its best model on .*, a reported suite"):
        rl_table.main(["--config", str(chosen_on_hard), "--out", str(tmp_path / "o")])


def test_learning_curves_read_the_evaluations_by_column_name(tmp_path):
    """The curve is the selection suite's power against the budget's clock and the steps, whatever
    the order of evaluations.csv's columns."""
    from agents.rl.runs import EVALUATION_COLUMNS

    rows = np.array([[5e5, 60.0, 30.0, 700.0, 210.0, 2.0], [1e6, 120.0, 66.0, 900.0, 240.0, 0.0]])
    order = list(reversed(EVALUATION_COLUMNS))
    with open(tmp_path / "evaluations.csv", "w") as f:
        f.write(",".join(order) + "\n")
        for r in rows:
            f.write(",".join(f"{r[EVALUATION_COLUMNS.index(c)]:g}" for c in order) + "\n")
    evals = rl_table.read_evaluations(tmp_path)
    for clock, t in (("cpu", [0.5, 1.1]), ("wall", [1.0, 2.0])):
        minutes, steps, power = rl_table.curve_points(evals, clock)
        np.testing.assert_allclose(minutes, t)
        np.testing.assert_allclose(steps, [5e5, 1e6])
        np.testing.assert_allclose(power, [210.0, 240.0])
