"""The trust-region guard of the PPO update (``ppo.max_kl``, training/trainer.py).

(a) ``StepUndo`` takes an Adam step back exactly: parameters and moments, including the optimizer's first step.
(b) In a real update, a bound no step can satisfy leaves the networks as they were and reports ``kl_stop``; without
    the guard the same update moves them; a generous bound never fires.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from dwqpp.training.config import PPOCfg
from dwqpp.training.presets import smoke_preset
from dwqpp.training.step_undo import StepUndo
from dwqpp.training.trainer import Trainer


def adam_problem(seed: int) -> tuple[list[torch.nn.Parameter], torch.optim.Adam]:
    g = torch.Generator().manual_seed(seed)
    params = [torch.nn.Parameter(torch.randn(5, 3, generator=g)), torch.nn.Parameter(torch.randn(4, generator=g))]
    return params, torch.optim.Adam(params, lr=0.1)


def adam_step(params: list[torch.nn.Parameter], optim: torch.optim.Adam, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    optim.zero_grad()
    sum((p * torch.randn(p.shape, generator=g)).sum() for p in params).backward()
    optim.step()


def snapshot(params: list[torch.nn.Parameter], optim: torch.optim.Adam) -> list[torch.Tensor]:
    out = [p.detach().clone() for p in params]
    for p in params:
        out += [v.clone() for _, v in sorted(optim.state.get(p, {}).items()) if torch.is_tensor(v)]
    return out


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("steps_before", [0, 1, 3])
def test_undo_restores_parameters_and_adam_state(seed: int, steps_before: int) -> None:
    params, optim = adam_problem(seed)
    undo = StepUndo(params, optim)
    for s in range(steps_before):
        adam_step(params, optim, seed=100 * seed + s)
    before = snapshot(params, optim)
    undo.save()
    adam_step(params, optim, seed=999 + seed)
    assert not torch.equal(params[0], before[0])                          # the step moved something
    undo.restore()
    after = snapshot(params, optim)
    assert len(after) == len(before)                                      # first step: Adam's state is gone again
    for a, b in zip(after, before, strict=True):
        assert torch.equal(a, b)
    # the restored optimizer continues exactly as one that never took the undone step
    params2, optim2 = adam_problem(seed)
    for s in range(steps_before):
        adam_step(params2, optim2, seed=100 * seed + s)
    adam_step(params, optim, seed=7)
    adam_step(params2, optim2, seed=7)
    for a, b in zip(snapshot(params, optim), snapshot(params2, optim2), strict=True):
        assert torch.equal(a, b)


def test_restore_before_save_is_an_error() -> None:
    params, optim = adam_problem(0)
    with pytest.raises(RuntimeError, match="before save"):
        StepUndo(params, optim).restore()


def test_max_kl_is_range_checked() -> None:
    with pytest.raises(ValueError, match="max_kl"):
        PPOCfg(max_kl=-0.1)


def one_update(tmp_path: Path, max_kl: float) -> tuple[dict[str, float], bool]:
    """One collect + update of a tiny smoke trainer; (metrics row, did the networks change)."""
    base = smoke_preset()
    cfg = dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=16, nthread=1), torch_threads=1,
                              out_dir=str(tmp_path / f"kl{max_kl}"),
                              ppo=dataclasses.replace(base.ppo, steps_per_env=8, minibatches=2, epochs=2,
                                                      desired_kl=0.0, max_kl=max_kl))
    trainer = Trainer(cfg)
    before = TensorDict.from_module(trainer.loss).data.clone()
    with torch.no_grad():
        batch = trainer.env.rollout(cfg.ppo.steps_per_env, trainer.agent.rollout_policy, break_when_any_done=False)
    row = trainer._update(batch)
    after = TensorDict.from_module(trainer.loss).data
    keys = [k for k in before.keys(True, True) if before[k].is_floating_point() and "adaboot" not in str(k)
            and "beta" not in str(k)]
    changed = any(not torch.equal(before[k], after[k]) for k in keys)
    return row, changed


def test_guard_undoes_every_step_under_an_unreachable_bound(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    restores: list[int] = []
    restore = StepUndo.restore
    monkeypatch.setattr(StepUndo, "restore", lambda self: (restores.append(1), restore(self))[1])
    row, changed = one_update(tmp_path, max_kl=1e-12)     # KL 0 before the first step, > 0 after it: undone
    assert row["kl_stop"] == 1 and restores == [1] and not changed
    row, changed = one_update(tmp_path, max_kl=0.0)       # off: the same update moves the networks
    assert row["kl_stop"] == 0 and changed and row["kl_max"] > 1e-12
    row, changed = one_update(tmp_path, max_kl=100.0)     # a bound the update stays inside never fires
    assert row["kl_stop"] == 0 and changed
