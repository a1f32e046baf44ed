"""A run in declared phases (training/schedule.py): the phase arithmetic, and a two-phase run resumed phase by phase."""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
from pathlib import Path

import pytest
import torch

from dwqpp.training import presets as C
from dwqpp.training.checkpoint import CheckpointError
from dwqpp.training.config import Phase
from dwqpp.training.presets import LINEAGE, PAPER, smoke_preset, stairs_preset
from dwqpp.training.schedule import ScheduleError, check_schedule, current_phase, phase_argv, preflight, run_schedule

ROOT = Path(__file__).resolve().parents[2]
TWO = (Phase(name="a", until=1, flags=("--env.rewards.foot-clearance", "-1.0")),
       Phase(name="b", until=2, flags=("--env.rewards.foot-clearance", "-2.0", "--ppo.lr", "5e-4")))


def recipe_parse():
    spec = importlib.util.spec_from_file_location("dreamwaqpp_recipe", ROOT / "recipes" / "dreamwaqpp.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.parse


def test_phase_arithmetic() -> None:
    assert [current_phase(TWO, i) for i in (0, 1, 2, 5)] == [0, 1, None, None]
    argv = phase_argv(TWO[1], ["--ppo.lr", "1e-4"])
    assert argv == ["--env.rewards.foot-clearance", "-2.0", "--ppo.lr", "5e-4", "--ppo.lr", "1e-4",
                    "--iterations", "2", "--resume", "--fresh-if-missing", "--keep-at-end"]   # the command line's win
    check_schedule(TWO, 2)
    with pytest.raises(ScheduleError, match="increasing iterations"):
        check_schedule((TWO[1], TWO[0]), 1)
    with pytest.raises(ScheduleError, match="last phase ends at iteration 2 but the run's iterations is 3"):
        check_schedule(TWO, 3)
    with pytest.raises(ValueError, match="--resume is set by the schedule"):
        Phase(name="x", until=3, flags=("--resume",))
    check_schedule(LINEAGE, C.lineage_preset().iterations)


def test_the_lineage_phases_are_the_model_cards_commands() -> None:
    parse = recipe_parse()
    lineage = parse(["--preset", "lineage"])
    assert lineage.schedule == LINEAGE and lineage.iterations == 2027
    phase4 = parse(["--preset", "lineage", *LINEAGE[3].flags])
    assert phase4.env == stairs_preset().env                                 # phase 4 is --preset stairs
    last = parse(["--preset", "lineage", *LINEAGE[4].flags])
    assert (last.ppo.lr, last.ppo.ema_decay, last.env.rewards.foot_clearance) == (3e-4, 0.99, -5.0)
    assert (last.env.terrain.min_step_height, last.env.terrain.max_step_height) == (0.07, 0.16)
    card = (ROOT / "checkpoints" / "dreamwaqpp" / "README.md").read_text()
    assert "--preset lineage" in card


def test_the_default_is_the_schedule_to_the_papers_stair_range() -> None:
    parse = recipe_parse()
    default = parse([])
    assert default.schedule == PAPER and default.iterations == 3000 and default.out_dir == "runs/dreamwaqpp"
    check_schedule(PAPER, default.iterations)
    assert PAPER[:4] == LINEAGE[:4]                                          # the lineage's first four phases
    for phase, lr, ema in ((PAPER[4], 1e-3, 0.0), (PAPER[5], 3e-4, 0.99)):
        cfg = parse(list(phase.flags))
        assert (cfg.env.terrain.min_step_height, cfg.env.terrain.max_step_height) == (0.07, 0.27)
        assert (cfg.ppo.lr, cfg.ppo.ema_decay, cfg.env.rewards.foot_clearance) == (lr, ema, -5.0)
        assert cfg.env.rewards.foot_clearance_lookahead == 0.1 and cfg.env.commands.yaw_rate == (-0.25, 0.25)
    single = parse(["--preset", "cpu"])
    assert single.schedule == () and single.env == default.env              # the schedule's first phase
    spec = importlib.util.spec_from_file_location("dreamwaq_recipe", ROOT / "recipes" / "dreamwaq.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    blind = module.parse([])
    assert blind.blind and blind.schedule == PAPER and blind.out_dir == "runs/dreamwaq_blind"


def two_phase_recipe(monkeypatch: pytest.MonkeyPatch):
    """The recipe's parse with a preset "two": the schedule TWO over a tiny smoke config."""
    base = smoke_preset()
    tiny = dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=8, nthread=1), torch_threads=1,
                               ppo=dataclasses.replace(base.ppo, steps_per_env=8, minibatches=2, epochs=1),
                               schedule=TWO, iterations=2, checkpoint_every=1)
    monkeypatch.setitem(C.PRESETS, "two", lambda: tiny)
    return recipe_parse()


def test_a_two_phase_run_applies_each_phase_and_resumes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    parse = two_phase_recipe(monkeypatch)
    argv = ["--preset", "two", "--out-dir", str(tmp_path)]
    trainer, lines = run_schedule(parse, argv)
    assert trainer.iteration == 2 and len(lines) == 2 and lines[0].startswith("phase 1/2 (a): iteration 1")
    assert trainer.cfg.env.rewards.foot_clearance == -2.0 and trainer.cfg.ppo.lr == 5e-4
    saved = torch.load(tmp_path / "checkpoint.pt", weights_only=True)
    assert (tmp_path / "checkpoint_it00001.pt").exists() and (tmp_path / "checkpoint_it00002.pt").exists()
    assert saved["iteration"] == 2 and saved["config"]["env"]["rewards"]["foot_clearance"] == -2.0
    with (tmp_path / "metrics.csv").open() as f:
        assert [int(r["iteration"]) for r in csv.DictReader(f)] == [1, 2]
    assert run_schedule(parse, argv) == (None, [])                          # done: nothing runs again
    with pytest.raises(ScheduleError, match="--iterations and --resume are the schedule's"):
        run_schedule(parse, [*argv, "--iterations", "5"])
    with pytest.raises(ScheduleError, match="--iterations and --resume are the schedule's"):
        preflight(parse, [*argv, "--iterations", "5"])
    # the schedule's checkpoint is not continued as a single-phase run, nor the reverse
    single = ["--preset", "smoke", "--out-dir", str(tmp_path), "--resume", "--env.num-envs", "8",
              "--ppo.steps-per-env", "8"]
    with pytest.raises(CheckpointError, match="trained as the schedule \\[\\('a', 1\\), \\('b', 2\\)\\], this command "
                                              "runs a single-phase run"):
        preflight(parse, single)
    assert preflight(parse, [*single, "--resume-override"]) is None


def test_max_minutes_ends_the_schedule_between_phases(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    parse = two_phase_recipe(monkeypatch)
    trainer, lines = run_schedule(parse, ["--preset", "two", "--out-dir", str(tmp_path), "--max-minutes", "1e-6"])
    assert trainer.iteration == 1 and len(lines) == 2                 # phase a done; phase b is not built
    assert "stopped in phase 'a' at iteration 1" in lines[1] and "larger" in lines[1]
