"""Seeds as a tool: the mean, min and max table (hand-computed), and recipes/seeds.py trained, evaluated, resumed."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from dwqpp.evaluation.seeds import seed_table, seeds_markdown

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


def test_seeds_recipe_trains_evaluates_and_resumes(tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location("seeds_recipe", ROOT / "recipes" / "seeds.py")
    recipe = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(recipe)
    argv = ["--seeds", "0", "1", "--out-dir", str(tmp_path), "--sets", "stairs_10", "--robots", "2", "--physics",
            "nominal", "--", "--preset", "smoke", "--iterations", "1", "--env.num-envs", "8", "--env.nthread", "1",
            "--torch-threads", "1"]
    recipe.main(argv)
    table = json.loads((tmp_path / "seeds.json").read_text())
    assert table["seeds"] == [0, 1]
    cell = table["tables"]["nominal"]["stairs_rise0.10_run0.3"]["success_rate"]
    assert cell["seeds"] == [0, 1] and cell["min"] <= cell["mean"] <= cell["max"]
    assert (tmp_path / "seeds.png").stat().st_size > 0 and "nominal physics (seeds 0, 1)" in (
        tmp_path / "seeds.md").read_text()
    evaluated = (tmp_path / "seed1" / "eval" / "results.json").stat().st_mtime_ns
    recipe.main(argv)                                             # again: nothing to train, nothing to re-evaluate
    assert (tmp_path / "seed1" / "eval" / "results.json").stat().st_mtime_ns == evaluated
    with pytest.raises(SystemExit, match="--seed is set per seed"):
        recipe.main([*argv, "--seed", "3"])
