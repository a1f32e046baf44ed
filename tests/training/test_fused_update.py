"""The trainer's fused update (ppo.fused, the default) trains exactly as the TorchRL loss path: same metrics rows
and bit-identical weights after two iterations of collection and update on the same seed."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import pytest
import torch

from dwqpp.training.config import TrainCfg
from dwqpp.training.presets import smoke_preset
from dwqpp.training.trainer import Trainer


def _cfg(out: Path, fused: bool) -> TrainCfg:
    base = smoke_preset()
    return dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=8, nthread=1), torch_threads=1,
                               out_dir=str(out), iterations=2, checkpoint_every=2,
                               ppo=dataclasses.replace(base.ppo, steps_per_env=8, minibatches=2, epochs=2,
                                                       chunk=16, fused=fused, compile=False))


def test_fused_and_torchrl_paths_train_the_same_weights(tmp_path: Path) -> None:
    runs = {}
    for fused in (True, False):
        trainer = Trainer(_cfg(tmp_path / str(fused), fused))
        assert (trainer.fused is not None) == fused
        trainer.run()
        runs[fused] = trainer
    a, b = runs[True].loss.state_dict(), runs[False].loss.state_dict()
    for k, v in a.items():
        if torch.is_tensor(v):
            assert torch.equal(v, b[k]), k
    rows = {f: list(csv.DictReader((tmp_path / str(f) / "metrics.csv").open())) for f in (True, False)}
    skip = {"wall_s", "fps"}
    for ra, rb in zip(rows[True], rows[False], strict=True):
        assert {k: v for k, v in ra.items() if k not in skip} == {k: v for k, v in rb.items() if k not in skip}


def test_bf16_is_refused_where_the_hardware_has_no_native_bf16(monkeypatch, tmp_path) -> None:
    """A one-line error naming the field, before any env is built."""
    import dwqpp.training.trainer as trainer_mod
    from dwqpp.objectives.fused_loss import native_bf16
    from dwqpp.training.presets import PRESETS
    assert isinstance(native_bf16(torch.device("cpu")), bool) and not native_bf16(torch.device("meta"))
    monkeypatch.setattr(trainer_mod, "native_bf16", lambda device: False)
    monkeypatch.setattr(trainer_mod, "make_env", lambda *a, **k: pytest.fail("the env was built"))
    cfg = dataclasses.replace(PRESETS["smoke"](), out_dir=str(tmp_path),
                              ppo=dataclasses.replace(PRESETS["smoke"]().ppo, precision="bf16"))
    with pytest.raises(trainer_mod.SetupError, match=r"ppo\.precision bf16"):
        trainer_mod.Trainer(cfg)
