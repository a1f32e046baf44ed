"""The local collector of ``training/collect.py`` (the Ray one: ``test_ray_collector.py``)."""

from __future__ import annotations

import dataclasses
import warnings

import torch

from dwqpp.training.build import make_agent, make_env
from dwqpp.training.collect import make_collector
from dwqpp.training.presets import smoke_preset


def test_local_collector_appends_no_policy_transforms_and_does_not_warn() -> None:
    """The policies are stateless: no InitTracker ("is_init") is appended, and TorchRL's FutureWarning about
    appending one by default from 0.15 is not raised (the flag is passed explicitly)."""
    base = smoke_preset()
    cfg = dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=4, nthread=1),
                              ppo=dataclasses.replace(base.ppo, steps_per_env=3, minibatches=1))
    env = make_env(cfg, seed=cfg.seed)
    policy = make_agent(cfg, seed=cfg.seed).rollout_policy
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)
        col = make_collector(cfg, env, policy)
        batch = next(iter(col))
    col.shutdown()
    assert batch.batch_size == torch.Size([4, 3])
    assert "is_init" not in batch.keys(True, True) and ("next", "is_init") not in batch.keys(True, True)
