"""Seeds as a tool: the mean, min and max table and the gap table (hand-computed), recipes/seeds.py trained,
evaluated, resumed, and recipes/release.py on its runs."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from dwqpp.evaluation.seeds import bar_markdown, gap_markdown, health_markdown, run_health, seed_table, seeds_markdown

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


def test_gap_markdown_hand_case() -> None:
    ours = seed_table({0: results(0.9, 0.0), 1: results(0.7, 0.0)})             # 80.0 (70.0-90.0)
    level = seed_table({0: results(0.75, 0.1)})                                  # inside that range
    behind = seed_table({0: results(0.2, 0.1), 1: results(0.4, 0.3)})           # 30.0 (20.0-40.0)
    md = gap_markdown({"nominal": ours}, {"nominal": behind}, "dwqpp", "blind")
    assert "| stairs | 80.0 (70.0-90.0) | 30.0 (20.0-40.0) | +50.0 | ahead |" in md
    assert "| stairs | 30.0 (20.0-40.0) | 80.0 (70.0-90.0) | -50.0 | behind |" in gap_markdown(
        {"nominal": behind}, {"nominal": ours}, "a", "b")
    assert "| +5.0 | no |" in gap_markdown({"nominal": ours}, {"nominal": level}, "a", "b")
    assert "###" not in gap_markdown({"nominal": ours}, {"randomized": ours}, "a", "b")  # no physics in common


def test_bar_markdown_hand_case() -> None:
    def res(scores: dict[str, tuple[float, float, float]]) -> dict:
        return {"checkpoints": {"any": {sc: {"success_rate": s, "fall_rate": f, "track_err_mean": t}
                                        for sc, (s, f, t) in scores.items()}}}

    ours = seed_table({0: res({"stairs_rise0.15_run0.3": (0.85, 0.0, 0.3), "stairs_rise0.20_run0.6": (0.4, 0.1, 0.3),
                               "stairs_rise0.05_run0.3": (1.0, 0.0, 0.1), "flat": (1.0, 0.06, 0.1)})})
    blind = seed_table({0: res({"stairs_rise0.15_run0.3": (0.6, 0.0, 0.3), "stairs_rise0.20_run0.6": (0.1, 0.0, 0.3)})})
    md = bar_markdown({"nominal": ours}, {"nominal": blind})
    assert "| success >= 80 % | nominal | stairs_rise0.15_run0.3 | 85.0 | yes |" in md
    assert "| lead >= 20 points | nominal | stairs_rise0.15_run0.3 | +25.0 | yes |" in md
    assert "| success >= 50 % | nominal | stairs_rise0.20_run0.6 | 40.0 | **no** |" in md
    assert "| lead >= 20 points | nominal | stairs_rise0.20_run0.6 | +30.0 | yes |" in md
    assert "| falls < 5 % | nominal | flat | 6.0 | **no** |" in md
    assert "| tracking < 0.15 m/s | nominal | flat | 0.100 | yes |" in md
    assert "rise0.05" not in md and "4 of 6 figures meet it." in md                # 5 cm is not on the bar
    assert bar_markdown({"nominal": seed_table({0: res({"discrete": (1.0, 0.0, 0.1)})})}) == ""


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
    level = {"stairs_up_level": 1.5, "stairs_up_rise_cm": 10.3}
    assert "| 4 | 1 | 3 | 1.50 (10.3 cm) |" in health_markdown({7: h | level})
    f.write_text("iteration,frames\n")
    assert run_health(f) is None and run_health(tmp_path / "missing.csv") is None


def load_recipe(name: str):
    spec = importlib.util.spec_from_file_location(f"{name}_recipe", ROOT / "recipes" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


ARGV = ["--sets", "stairs_10", "--robots", "2", "--physics", "nominal", "--", "--preset", "smoke", "--iterations", "1",
        "--env.num-envs", "8"]


@pytest.fixture(scope="module")
def seeds_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two seeds trained and evaluated by two jobs side by side."""
    out = tmp_path_factory.mktemp("seeds")
    load_recipe("seeds").main(["--seeds", "0", "1", "--jobs", "2", "--out-dir", str(out), *ARGV])
    return out


def test_seeds_recipe_trains_evaluates_and_resumes(seeds_run: Path) -> None:
    """The two jobs' seeds tabulated; a second call (one job) does nothing but the table, with a baseline's gap."""
    recipe, tmp_path = load_recipe("seeds"), seeds_run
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
    assert (tmp_path / "seed0" / "eval" / "nominal" / "report.md").exists()
    evaluated = (tmp_path / "seed1" / "eval" / "results.json").stat().st_mtime_ns
    argv = ["--seeds", "0", "1", "--out-dir", str(tmp_path), *ARGV]
    recipe.main([*argv[:3], "--baseline", str(tmp_path), *argv[3:]])   # nothing to train or evaluate; its own gap
    assert (tmp_path / "seed1" / "eval" / "results.json").stat().st_mtime_ns == evaluated
    md = (tmp_path / "seeds.md").read_text()
    assert f"## {tmp_path.name} against {tmp_path.name}" in md and "## Against the release bar" in md
    assert table["starts"] == {"yaw": 0.15, "joint_noise": 0.02} and "headings ~ U(-0.15, 0.15) rad" in md
    with pytest.raises(SystemExit, match=r"--baseline .* was evaluated from other starts than this command's: "
                                         r"--start-yaw 0.15 --start-joint-noise 0.02 against --start-yaw 0.1 "):
        recipe.main([*argv[:3], "--baseline", str(tmp_path), "--start-yaw", "0.1", *argv[3:]])
    recipe.main(["--seeds", "1", "--out-dir", str(tmp_path), "--start-joint-noise", "0", *ARGV])  # evaluated again
    again = json.loads((tmp_path / "seed1" / "eval" / "results.json").read_text())
    assert again["starts"] == {"yaw": 0.15, "joint_noise": 0.0} == again["physics"]["nominal"]["starts"]
    recipe.write_summary(tmp_path, [0, 1], ["nominal"], "c", again["starts"])  # seed 0's starts differ: left out
    assert json.loads((tmp_path / "seeds.json").read_text())["seeds"] == [1]
    assert "joints at the default pose." in (tmp_path / "seeds.md").read_text()
    recipe.main(argv)                                                             # seed 1 back to the protocol's
    assert json.loads((tmp_path / "seeds.json").read_text())["seeds"] == [0, 1]
    with pytest.raises(SystemExit, match="--start-yaw / --start-joint-noise: start yaw must be in"):
        recipe.main([*argv[:3], "--start-yaw", "4", *argv[3:]])
    with pytest.raises(SystemExit, match="--seed is set per seed"):
        recipe.main([*argv, "--seed", "3"])
    with pytest.raises(SystemExit, match="--jobs must be in \\[1, 2\\]"):
        recipe.main([*argv[:3], "--jobs", "3", *argv[3:]])
    with pytest.raises(SystemExit, match=r"--baseline .* is not a folder"):
        recipe.main([*argv[:3], "--baseline", str(tmp_path / "missing"), *argv[3:]])


def test_release_of_a_seed(seeds_run: Path, tmp_path: Path) -> None:
    """recipes/release.py: the release's files and model card, and what it refuses before writing anything."""
    release = load_recipe("release").main
    args = [str(seeds_run / "seed0"), "--name", "smoke", "--to", str(tmp_path), "--command", "python x.py"]
    with pytest.raises(SystemExit, match="does not exist: RUN must be"):
        release([str(seeds_run), *args[1:]])
    release([*args, "--seeds-dir", str(seeds_run), "--pair", "other"])
    dest = tmp_path / "smoke"
    for f in ("checkpoint.pt", "metrics.csv", "learning_curve.png", "eval/results.json", "eval/report.md",
              "eval/nominal/results.json", "eval/nominal/report.md"):
        assert (dest / f).stat().st_size > 0, f
    card = (dest / "README.md").read_text()
    assert card.startswith("# `checkpoints/smoke/`: DreamWaQ++ on the Go1") and "`python x.py`" in card
    assert "`checkpoints/other/`" in card and "## Run health" in card and "This run is seed 0." in card
    assert "Starts: on a line across the tile, headings ~ U(-0.15, 0.15) rad" in card
    assert "### stairs_10\n" in card and "| stairs_rise0.10_run0.3 | nominal |" in card   # a set, not a sweep
    assert "## Against the release bar" in (dest / "eval" / "seeds" / "seeds.md").read_text()
    with pytest.raises(SystemExit, match="exists and is not empty; pass --force"):
        release(args)
    release([*args, "--force"])
    assert "Among its seeds" not in (dest / "README.md").read_text()
    with pytest.raises(SystemExit, match="overlaps the run"):
        release([str(seeds_run / "seed0"), "--name", "seed0", "--to", str(seeds_run), "--command", "c", "--force"])
    assert (seeds_run / "seed0" / "checkpoint.pt").exists()


def test_release_refusals_and_an_older_evaluation(seeds_run: Path, tmp_path: Path) -> None:
    """An eval/ of an older recipes/seeds.py (no top-level report, robots or seed) is completed; a stale evaluation,
    one not written by recipes/seeds.py and an unfinished run are refused before anything is written."""
    import shutil

    import torch

    run = tmp_path / "run"
    shutil.copytree(seeds_run / "seed0", run)
    top = json.loads((run / "eval" / "results.json").read_text())
    for r in top["physics"].values():                 # written before the evaluation recorded its starts
        r.pop("starts")
    (run / "eval" / "results.json").write_text(json.dumps({"iteration": top["iteration"], "physics": top["physics"]}))
    (run / "eval" / "report.md").unlink()
    release = load_recipe("release").main
    args = [str(run), "--name", "old", "--to", str(tmp_path / "out"), "--command", "c"]
    with pytest.raises(SystemExit, match=r"--seeds-dir: its seeds were evaluated from other starts \(Starts: on a line "
                                         r"across the tile, headings"):
        release([*args, "--seeds-dir", str(seeds_run)])     # the old evaluation has none recorded: line starts
    release(args)
    assert "# dwqpp evaluation report: nominal physics" in (tmp_path / "out" / "old" / "eval" / "report.md").read_text()
    (run / "eval" / "results.json").write_text(json.dumps({"iteration": 0, "physics": top["physics"]}))
    with pytest.raises(SystemExit, match="evaluated iteration 0, the checkpoint is at 1"):
        release([*args[:2], "new", *args[3:]])
    (run / "eval" / "results.json").write_text(json.dumps({"robots": 2, "physics": top["physics"]}))
    with pytest.raises(SystemExit, match=r"was not written by recipes/seeds\.py"):
        release([*args[:2], "new", *args[3:]])
    state = torch.load(run / "checkpoint.pt", weights_only=True)
    state["config"]["iterations"] = 5
    torch.save(state, run / "checkpoint.pt")
    with pytest.raises(SystemExit, match="stands at iteration 1 of 5; finish it, or release it as it is with --unf"):
        release([*args[:2], "new", *args[3:]])
    assert not (tmp_path / "out" / "new").exists()
