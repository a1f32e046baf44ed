"""Branching a run: a copy resumes draw for draw; a reseeded copy resumes with the resuming run's --seed."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from dwqpp.training.branch import branch_checkpoint, main
from dwqpp.training.checkpoint import read_state, save_checkpoint
from dwqpp.training.presets import smoke_preset
from dwqpp.training.trainer import Trainer


def _cfg(tmp_path, seed: int):
    base = smoke_preset()
    return dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=8, nthread=1), torch_threads=1,
                               out_dir=str(tmp_path / f"run{seed}"), seed=seed)


def test_branch_keeps_or_reseeds_the_generators(tmp_path) -> None:
    trainer = Trainer(_cfg(tmp_path, 0))
    torch.rand(5, generator=trainer.shuffle)                    # the saved run is past its first draws
    trainer.iteration = 11
    src = tmp_path / "src" / "checkpoint.pt"
    src.parent.mkdir()
    save_checkpoint(src, trainer.state_dict())
    (src.parent / "metrics.csv").write_text("iteration,frames\n11,88\n12,96\n")
    saved = trainer.shuffle.get_state()

    branch_checkpoint(src, tmp_path / "copy")
    copy = Trainer(_cfg(tmp_path, 1))
    copy.load_state_dict(read_state(tmp_path / "copy" / "checkpoint.pt"))
    assert copy.iteration == 11 and torch.equal(copy.shuffle.get_state(), saved)     # --seed 1 is not used
    assert (tmp_path / "copy" / "metrics.csv").read_text() == (src.parent / "metrics.csv").read_text()

    main([str(src), str(tmp_path / "reseeded"), "--reseed"])
    reseeded = Trainer(_cfg(tmp_path, 1))
    with pytest.warns(UserWarning, match="random draws start from seed 1"):
        reseeded.load_state_dict(read_state(tmp_path / "reseeded" / "checkpoint.pt"))
    fresh = Trainer(_cfg(tmp_path, 1))
    assert reseeded.iteration == 11
    assert torch.equal(reseeded.shuffle.get_state(), fresh.shuffle.get_state())
    assert not torch.equal(reseeded.shuffle.get_state(), saved)
    assert torch.equal(reseeded.base_env.generator.get_state(), fresh.base_env.generator.get_state())
    weights, run = reseeded.loss.state_dict(), trainer.loss.state_dict()
    assert all(torch.equal(weights[k], run[k]) for k in run)                           # the weights are the run's


def test_branch_refuses_to_overwrite_and_non_checkpoints(tmp_path) -> None:
    trainer = Trainer(_cfg(tmp_path, 0))
    src = tmp_path / "checkpoint.pt"
    save_checkpoint(src, trainer.state_dict())
    branch_checkpoint(src, tmp_path / "b")
    with pytest.raises(FileExistsError, match="out_dir"):
        branch_checkpoint(src, tmp_path / "b")
    with pytest.raises(FileNotFoundError, match="src"):
        branch_checkpoint(tmp_path / "missing.pt", tmp_path / "c")
    torch.save({"weights": torch.zeros(1)}, tmp_path / "weights.pt")
    with pytest.raises(ValueError, match=r"weights\.pt is a torch file but not a dwqpp checkpoint"):
        branch_checkpoint(tmp_path / "weights.pt", tmp_path / "d")
