"""Resuming and reading checkpoints: refusals name the file and say what to do, before any work starts."""

from __future__ import annotations

import csv
import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from dwqpp.training.checkpoint import CheckpointError, read_policy, resume_source
from dwqpp.training.config import TrainCfg
from dwqpp.training.logs import truncate_scalar_csv
from dwqpp.training.presets import smoke_preset
from dwqpp.training.trainer import Trainer, summary

ROOT = Path(__file__).resolve().parents[2]


def tiny(out: Path, **kw) -> TrainCfg:
    base = smoke_preset()
    return dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=8, nthread=1), torch_threads=1,
                               out_dir=str(out), iterations=2, checkpoint_every=1,
                               ppo=dataclasses.replace(base.ppo, steps_per_env=8, minibatches=2, epochs=1), **kw)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run of 2 iterations: checkpoint.pt at iteration 2, checkpoint.prev.pt at 1, logs of both."""
    out = tmp_path_factory.mktemp("run")
    Trainer(tiny(out)).run()
    return out


def test_resume_without_a_checkpoint_is_refused_unless_asked_to_start_fresh(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match=r"no checkpoint at .*typo.*checkpoint\.pt; check --out-dir"):
        Trainer(tiny(tmp_path / "typo", resume=True))
    assert not (tmp_path / "typo").exists()                                         # refused before any work
    assert resume_source(tiny(tmp_path / "typo", resume=True, fresh_if_missing=True)) is None


def test_resume_falls_back_to_the_previous_checkpoint_when_the_newest_is_unreadable(run_dir: Path,
                                                                                   tmp_path: Path) -> None:
    out = tmp_path / "copy"
    out.mkdir()
    for name in ("checkpoint.pt", "checkpoint.prev.pt"):
        (out / name).write_bytes((run_dir / name).read_bytes())
    full = (out / "checkpoint.pt").read_bytes()
    (out / "checkpoint.pt").write_bytes(full[: len(full) // 2])                    # a truncated write
    with pytest.warns(UserWarning, match=r"checkpoint\.pt is not a readable checkpoint.*resuming from .*prev\.pt "
                                         r"\(iteration 1\)"):
        path, state = resume_source(tiny(out, resume=True))
    assert path.name == "checkpoint.prev.pt" and state["iteration"] == 1
    (out / "checkpoint.prev.pt").write_bytes(b"")                                  # both unusable now
    with pytest.raises(CheckpointError, match=r"checkpoint\.pt is not a readable.*checkpoint\.prev\.pt is not a "
                                              r"readable"):
        resume_source(tiny(out, resume=True))


def test_resume_with_other_sizes_is_refused_unless_overridden(run_dir: Path) -> None:
    cfg = tiny(run_dir, resume=True)
    bigger = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, num_envs=16))
    with pytest.raises(CheckpointError, match=r"other sizes \(env\.num_envs: 8 -> 16\).*--resume-override"):
        resume_source(bigger)
    wider = dataclasses.replace(cfg, actor_critic=dataclasses.replace(cfg.actor_critic, actor_hidden=(32,)))
    with pytest.raises(CheckpointError, match=r"actor_critic\.actor_hidden"):
        resume_source(wider)
    path, state = resume_source(dataclasses.replace(bigger, resume_override=True))
    assert path == run_dir / "checkpoint.pt" and state["iteration"] == 2
    assert resume_source(cfg)[1]["iteration"] == 2                                 # same sizes: accepted


def test_read_policy_takes_a_run_folder_and_names_a_bad_file(run_dir: Path, tmp_path: Path) -> None:
    folder, file = read_policy(run_dir), read_policy(run_dir / "checkpoint.pt")
    assert folder[2] == file[2] and all(torch.equal(folder[0][k], file[0][k]) for k in file[0])
    for name, content in (("empty.pt", b""), ("garbage.pt", b"not a checkpoint at all")):
        (tmp_path / name).write_bytes(content)
        with pytest.raises(CheckpointError, match=rf"{name} is not a readable checkpoint") as err:
            read_policy(tmp_path / name)
        assert "\n" not in str(err.value)
    torch.save({"weights": torch.zeros(1)}, tmp_path / "weights.pt")
    with pytest.raises(CheckpointError, match=r"weights\.pt is a torch file but not a dwqpp checkpoint"):
        read_policy(tmp_path / "weights.pt")
    with pytest.raises(CheckpointError, match=r"folder without checkpoint\.pt"):
        read_policy(tmp_path)
    with pytest.raises(CheckpointError, match=r"missing\.pt does not exist"):
        read_policy(tmp_path / "missing.pt")


def test_a_recipe_reports_a_bad_checkpoint_in_one_line(tmp_path: Path) -> None:
    (tmp_path / "bad.pt").write_bytes(b"\x00" * 100)
    done = subprocess.run([sys.executable, "recipes/export.py", str(tmp_path / "bad.pt"), "--out-dir",
                           str(tmp_path / "x")], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode != 0
    lines = [ln for ln in done.stderr.splitlines() if ln.strip() and "Warning" not in ln and "warn" not in ln]
    assert lines and "bad.pt is not a readable checkpoint" in lines[-1] and "Traceback" not in done.stderr


def test_resuming_a_finished_run_says_so_and_logs_no_duplicate_steps(run_dir: Path) -> None:
    trainer = Trainer(tiny(run_dir, resume=True))
    rows = trainer.run()
    assert rows == [] and "already at iteration 2 of 2, nothing to train; raise --iterations" in summary(trainer, rows)
    steps = [int(ln.split(",")[0]) for ln in (run_dir / "log" / "scalars" / "reward_per_step.csv").read_text().split()]
    assert steps == [1, 2]


def test_truncate_scalar_csv_drops_the_steps_past_the_checkpoint(tmp_path: Path) -> None:
    f = tmp_path / "x.csv"
    f.write_text("1,0.5\n2,0.25\n3,1.0\n4,2.0\n")
    assert truncate_scalar_csv(f, 2) == 2 and f.read_text() == "1,0.5\n2,0.25\n"
    assert truncate_scalar_csv(f, 5) == 0 and f.read_text() == "1,0.5\n2,0.25\n"


def test_metrics_csv_logs_each_tile_kinds_level(run_dir: Path) -> None:
    """One ``level_<kind>`` column per kind of the grid, each a mean level inside the grid's levels."""
    cfg = tiny(run_dir)
    rows = list(csv.DictReader((run_dir / "metrics.csv").open()))
    kinds = sorted(set(cfg.env.terrain.columns))
    assert kinds and all(f"level_{k}" in rows[-1] for k in kinds)
    values = [v for k in kinds if math.isfinite(v := float(rows[-1][f"level_{k}"]))]    # nan: no robot on it
    assert values and all(0.0 <= v <= len(cfg.env.terrain.difficulties) - 1 for v in values), values


def test_level_report_reads_a_run_folder(run_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``python -m dwqpp.training.levels``: a line per tile kind whose robots add up to the run's; a bad path in one
    line."""
    from dwqpp.training.levels import main

    main([str(run_dir)])
    out = capsys.readouterr().out.splitlines()
    cfg = tiny(run_dir)
    assert out[0].startswith(f"{run_dir / 'checkpoint.pt'}: iteration 2, 8 robots")
    rows = out[2:]
    assert sorted(r.split()[0] for r in rows) == sorted(set(cfg.env.terrain.columns))
    assert sum(int(r.split()[1]) for r in rows) == 8
    with pytest.raises(SystemExit, match="does not exist"):
        main([str(run_dir / "missing.pt")])
