"""Ray-distributed collection (training/collect.py) on a private 2-CPU Ray runtime on loopback.

(a) Two Ray workers give the batch of two single-process collectors over the same per-worker envs, seeds and
weights, concatenated in worker order: same keys, shapes, dtypes and values, across a weight and reward-weight sync.
With one worker, the Ray batch is the local collector's batch exactly.
(b) The recipe trains with ``--collector ray`` for 2 iterations with finite losses.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
from collections.abc import Iterator
from pathlib import Path

import pytest
import ray
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.collectors import Collector

from dwqpp.objectives.reward_curriculum import RewardCurriculum
from dwqpp.training.build import make_agent, make_env
from dwqpp.training.collect import NO_POLICY_TRANSFORMS, make_collector, sync_collector, worker_seed
from dwqpp.training.config import TrainCfg
from dwqpp.training.presets import smoke_preset

ROOT = Path(__file__).resolve().parents[2]
N, W, T = 16, 2, 8                                   # robots in all, Ray workers, steps per batch


@pytest.fixture(scope="module")
def ray_runtime() -> Iterator[None]:
    """One local Ray for the module (starting one costs seconds); the collectors reuse it and leave it running."""
    ray.init(address="local", num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1",
             log_to_driver=False)
    yield
    ray.shutdown()


def tiny_cfg() -> TrainCfg:
    base = smoke_preset()
    return dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=N, nthread=1), collector="ray",
                               ray_workers=W, iterations=2,
                               ppo=dataclasses.replace(base.ppo, steps_per_env=T, minibatches=2))


def perturbed(weights: TensorDictBase, seed: int) -> TensorDictBase:
    """The learner after an 'update': every float parameter and buffer moved, p_boot (AdaBoot) included."""
    g = torch.Generator().manual_seed(seed)
    return weights.apply(lambda x: x + 0.05 * torch.randn(x.shape, generator=g) if x.is_floating_point() else x)


def test_two_ray_workers_match_two_local_collectors(ray_runtime: None) -> None:
    cfg = tiny_cfg()
    learner = make_agent(cfg, seed=cfg.seed).rollout_policy
    w1 = TensorDict.from_module(learner).data.clone()
    w2 = perturbed(w1, seed=1)
    r1 = RewardCurriculum(cfg.reward_curriculum, cfg.style_weights()).weights()
    r2 = {k: 3.0 * v + 0.1 for k, v in r1.items()}

    col = make_collector(cfg, None, learner, reward_weights=r1)         # syncs w1 and r1 before the first batch
    batches = iter(col)
    ray_b1 = next(batches)
    w2.to_module(learner)
    sync_collector(col, learner, r2)
    ray_b2 = next(batches)
    col.shutdown()

    # reference: worker i as one local Collector in this process, built in the worker's order (env, then agent,
    # whose make_agent seeds the global RNG the action sampling draws from), then given the learner's state
    wcfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, num_envs=N // W))
    ref: list[list[TensorDictBase]] = []
    for i in range(W):
        env = make_env(wcfg, seed=worker_seed(cfg, i))
        local = Collector(env, make_agent(wcfg, seed=worker_seed(cfg, i)).rollout_policy,
                          frames_per_batch=(N // W) * T, total_frames=-1, **NO_POLICY_TRANSFORMS)
        it = iter(local)
        w1.to_module(local.policy)
        env.base_env.set_reward_weights(r1)
        b1 = next(it)
        w2.to_module(local.policy)
        env.base_env.set_reward_weights(r2)
        ref.append([b1, next(it)])
        local.shutdown()

    for k, got in enumerate((ray_b1, ray_b2)):
        want = torch.cat([ref[i][k] for i in range(W)], dim=0)          # [N, T], worker 0's robots first
        assert got.batch_size == want.batch_size == torch.Size([N, T])
        keys = set(got.keys(include_nested=True, leaves_only=True))
        assert keys == set(want.keys(include_nested=True, leaves_only=True))
        for key in keys:
            a, b = got[key], want[key]
            assert a.shape == b.shape and a.dtype == b.dtype, key
            assert torch.equal(a, b), f"batch {k + 1}: {key} differs (max {float((a.float() - b.float()).abs().max())})"
    assert not torch.equal(ray_b1["action"], ray_b2["action"])        # the second batch did use the new weights


def test_one_ray_worker_reproduces_the_local_collector(ray_runtime: None) -> None:
    """W = 1: the worker has the learner's config and seed, so its batch is the trainer's local batch exactly."""
    cfg = dataclasses.replace(tiny_cfg(), ray_workers=1)
    env = make_env(cfg, seed=cfg.seed)                                  # the Trainer's order: env, then agent
    policy = make_agent(cfg, seed=cfg.seed).rollout_policy
    local = make_collector(dataclasses.replace(cfg, collector="local"), env, policy)
    want = next(iter(local))
    local.shutdown()
    col = make_collector(cfg, None, policy)
    got = next(iter(col))
    col.shutdown()
    assert got.batch_size == want.batch_size == torch.Size([N, T])
    assert set(got.keys(True, True)) == set(want.keys(True, True))
    for key in want.keys(True, True):
        assert got[key].dtype == want[key].dtype and torch.equal(got[key], want[key]), key


def test_recipe_trains_with_ray_collector(ray_runtime: None, tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location("dreamwaqpp_recipe", ROOT / "recipes" / "dreamwaqpp.py")
    recipe = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(recipe)
    cfg = recipe.parse(["--preset", "smoke", "--env.num-envs", "32", "--env.nthread", "1", "--ppo.steps-per-env", "8",
                        "--iterations", "2", "--collector", "ray", "--ray-workers", "2", "--out-dir", str(tmp_path)])
    assert (cfg.collector, cfg.ray_workers) == ("ray", 2)
    recipe.main(cfg)
    with (tmp_path / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["iteration"]) for r in rows] == [1, 2]
    assert [int(r["frames"]) for r in rows] == [32 * 8, 2 * 32 * 8]
    for r in rows:
        losses = {k: float(v) for k, v in r.items() if k.startswith("loss_") and v not in ("", "nan")}
        assert losses and all(torch.isfinite(torch.tensor(v)) for v in losses.values()), losses
        assert float(r["skipped_updates"]) == 0


def test_config_names_the_field_it_refuses() -> None:
    with pytest.raises(ValueError, match="collector must be one of"):
        dataclasses.replace(tiny_cfg(), collector="mpi")
    with pytest.raises(ValueError, match="ray_workers"):
        dataclasses.replace(tiny_cfg(), ray_workers=3)                   # 16 robots do not split over 3 workers
