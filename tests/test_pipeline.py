"""The paper's observation pipeline composed over the Go1 env, as the training recipe builds it."""

from __future__ import annotations

import dataclasses

import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from dwqpp.envs.quadruped import QuadrupedCfg
from dwqpp.envs.terrain import TerrainCfg
from dwqpp.training.build import make_env
from dwqpp.training.config import TrainCfg
from dwqpp.transforms.base import set_evaluation

SMALL = TerrainCfg(num_levels=2, num_cols=4, tile_size=4.0, border_size=1.0, platform_size=1.0)
CFG = dataclasses.replace(TrainCfg(), env=QuadrupedCfg(num_envs=6, terrain=SMALL, nthread=1))


def test_full_chain_over_go1_specs_and_partial_reset() -> None:
    env = make_env(CFG, seed=0)
    check_env_specs(env)
    td = env.reset()
    for _ in range(7):
        td["action"] = 0.3 * torch.randn(6, 12)
        td = env.step(td)["next"]
    k, p = CFG.obs.memory.num_scans, CFG.env.sensor.num_points
    assert td["memory_points"].shape == (6, k * p, 3) and td["proprio_history"].shape == (6, 5, 45)
    before = td["proprio_history"].clone()
    mask = torch.tensor([True, False, False, True, False, False])[:, None]
    out = env.reset(td.set("_reset", mask))
    hist = out["proprio_history"]
    assert torch.equal(hist[~mask[:, 0]], before[~mask[:, 0]])               # untouched rows keep their history
    assert torch.equal(hist[mask[:, 0]], out["proprio"][mask[:, 0], None].expand(-1, 5, -1))   # refilled
    check_env_specs(env)


def test_evaluation_mode_switches_the_randomisers_off() -> None:
    env = make_env(CFG, seed=0)
    assert set_evaluation(env) > 0
    td = env.reset()
    td = env.step(td.set("action", torch.zeros(6, 12)))["next"]
    # no noise, no delay, no dropout: o^p is the newest substep exactly
    assert torch.equal(td["proprio"], td["proprio_substeps"][:, -1])
    assert isinstance(td, TensorDict)
