"""Seeds as a tool: the mean, min and max table (hand-computed), and recipes/seeds.py trained, evaluated, resumed."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from dwqpp.evaluation.seeds import health_markdown, run_health, seed_table, seeds_markdown

ROOT = Path(__file__).resolve().parents[1]


def results(success: float, falls: float, track: float | None = None) -> dict:
    summary = {"success_rate": success, "fall_rate": falls} | ({"track_err_mean": track} if track is not None else {})
    return {"checkpoints": {"any": {"stairs": summary}}}


def test_seed_table_hand_case() -> None:
    table = seed_table({0: results(0.8, 0.1, 0.2), 1: results(0.5, 0.0, 0.1), 2: results(0.65, 0.05)})
    s = table["stairs"]["success_rate"]
    assert s["seeds"] == [0, 1, 2] and s["mean"] == pytest.approx(65.0) and (s["min"], s["max"]) == (50.0, 80.0)
    f = table["stairs"]["fall_rate"]
    assert f["mean"] == pytest.approx(5.0) and (f["min"], f["max"]) == (0.0, 10.0)
    t = table["stairs"]["track_err_mean"]                         # seed 2 has no tracking figure
    assert t["seeds"] == [0, 1] and t["mean"] == pytest.approx(0.15)
    md = seeds_markdown({"nominal": table}, "t", "cmd")
    assert "| stairs | 65.0 (50.0-80.0) | 5.0 (0.0-10.0) | 0.150 (0.100-0.200) |" in md


def test_run_health_hand_case(tmp_path: Path) -> None:
    f = tmp_path / "metrics.csv"
    # nonfinite_resets is the env's running total: +2 at iteration 2, a resume after 3 rebuilds the env (0), +1 at 5
    f.write_text("iteration,frames,wall_s,skipped_updates,kl_stop,nonfinite_resets\n"
                 "1,100,36.0,0,0,0\n2,200,72.0,3,0,2\n3,300,108.0,0,1,2\n4,400,144.0,nan,0,0\n"
                 "5,500,7200.0,1,,1\n")
    h = run_health(f)
    assert h == {"iteration": 5, "frames": 500, "wall_h": 2.0, "skipped_steps": 4.0, "guard_stops": 1.0,
                 "nonfinite_resets": 3.0}
    assert "| 7 | 5 | 500 | 2.00 | 4 | 1 | 3 |" in health_markdown({7: h})
    assert "| 8 | no metrics.csv |" in health_markdown({8: None})
    f.write_text("iteration,frames\n")
    assert run_health(f) is None and run_health(tmp_path / "missing.csv") is None


def test_seeds_recipe_trains_evaluates_and_resumes(tmp_path: Path) -> None:
    """Two seeds trained and evaluated by two jobs side by side, tabulated; a second call (one job) does nothing."""
    spec = importlib.util.spec_from_file_location("seeds_recipe", ROOT / "recipes" / "seeds.py")
    recipe = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(recipe)
    argv = ["--seeds", "0", "1", "--out-dir", str(tmp_path), "--sets", "stairs_10", "--robots", "2", "--physics",
            "nominal", "--", "--preset", "smoke", "--iterations", "1", "--env.num-envs", "8"]
    recipe.main([*argv[:3], "--jobs", "2", *argv[3:]])
    for job, seed in ((0, 0), (1, 1)):
        log = (tmp_path / f"job{job}.log").read_text()
        assert f"seed {seed}: " in log
        assert json.loads((tmp_path / f"seed{seed}" / "eval" / "results.json").read_text())["iteration"] == 1
    table = json.loads((tmp_path / "seeds.json").read_text())
    assert table["seeds"] == [0, 1] and table["runs"]["0"]["iteration"] == 1
    cell = table["tables"]["nominal"]["stairs_rise0.10_run0.3"]["success_rate"]
    assert cell["seeds"] == [0, 1] and cell["min"] <= cell["mean"] <= cell["max"]
    md = (tmp_path / "seeds.md").read_text()
    assert (tmp_path / "seeds.png").stat().st_size > 0 and "nominal physics (seeds 0, 1)" in md and "## Runs" in md
    evaluated = (tmp_path / "seed1" / "eval" / "results.json").stat().st_mtime_ns
    recipe.main(argv)                                             # again: nothing to train, nothing to re-evaluate
    assert (tmp_path / "seed1" / "eval" / "results.json").stat().st_mtime_ns == evaluated
    with pytest.raises(SystemExit, match="--seed is set per seed"):
        recipe.main([*argv, "--seed", "3"])
    with pytest.raises(SystemExit, match="--jobs must be in \\[1, 2\\]"):
        recipe.main([*argv[:3], "--jobs", "3", *argv[3:]])
