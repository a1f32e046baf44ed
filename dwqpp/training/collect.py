"""Rollout collection: TorchRL's single-process ``Collector`` or its Ray-backed ``RayCollector`` (one learner).

``cfg.collector = "local"`` (default) steps the learner's own env with the learner's own policy. ``"ray"`` starts
``cfg.ray_workers`` Ray actors (TorchRL's ``RayCollector``, ``sync=True``), each a ``Collector`` over its own CPU
env batch and its own copy of the rollout policy:

- **Env split.** Worker i runs N / W robots (N = ``cfg.env.num_envs``, W = ``cfg.ray_workers``; the config refuses
  an N that W does not divide), built by ``make_env`` with seed ``cfg.seed + 1000 * i``, so a batch still holds
  ``cfg.frames_per_iteration`` = N * T frames. Worker 0 has the learner's seed: one worker reproduces the local
  collector's batches exactly. Each worker generates its own terrain grid from its seed and keeps its own terrain
  curriculum.
- **Policy copy.** Worker i builds ``make_agent(cfg, seed=cfg.seed + 1000 * i).rollout_policy`` in its process
  (env first, then policy, as ``Collector`` does): its latent-noise generator and the process's global torch RNG,
  which the action sampling draws from, are seeded per worker, so workers explore independently and reproducibly.
  Its initial weights are overwritten by the learner's before the first batch.
- **Sync.** :func:`sync_collector` pushes the learner's rollout-policy parameters and buffers (including AdaBoot's
  p_boot) and the reward-curriculum weights (Eq. 15) to every worker; the trainer calls it after each update, so
  every batch is collected by the current policy, as with the local collector.
- **Layout.** ``RayCollector`` stacks the W worker batches to [W, N / W, T]; a postproc flattens that to [N, T],
  robots of worker 0 first, with the local collector's keys, shapes and dtypes, so ``Trainer._update`` is
  unchanged. ``("collector", "traj_ids")`` are numbered per worker, so they repeat across workers.

``ray_address = ""`` starts a private Ray runtime on loopback (stopped with the collector); otherwise
``ray.init(address=cfg.ray_address)`` joins a running cluster (``"auto"`` or ``"HOST:6379"``). A runtime that is
already initialised in the process (a test fixture, a user script) is reused as it is.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import warnings
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.collectors import BaseCollector, Collector
from torchrl.collectors.distributed import RayCollector  # importable without Ray; constructing one needs it
from torchrl.envs import EnvBase

from dwqpp.training.build import make_agent, make_env
from dwqpp.training.config import TrainCfg

SEED_STRIDE = 1000        # worker i's seed is cfg.seed + SEED_STRIDE * i (make_agent offsets it by up to +303)


def worker_seed(cfg: TrainCfg, index: int) -> int:
    """The seed of Ray worker ``index``'s env batch and policy copy."""
    return cfg.seed + SEED_STRIDE * index


def worker_cfg(cfg: TrainCfg) -> TrainCfg:
    """One worker's config: N / W robots, everything else the learner's."""
    return dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, num_envs=cfg.env.num_envs // cfg.ray_workers))


@dataclass(frozen=True)
class WorkerEnv:
    """Picklable env factory run inside a Ray worker: ``make_env(cfg, seed=seed)``."""

    cfg: TrainCfg
    seed: int

    def __call__(self) -> EnvBase:
        return make_env(self.cfg, seed=self.seed)


@dataclass(frozen=True)
class WorkerPolicy:
    """Picklable policy factory run inside a Ray worker: the rollout policy of ``make_agent(cfg, seed=seed)``."""

    cfg: TrainCfg
    seed: int

    def __call__(self) -> TensorDictModuleBase:
        # the worker process's counterpart of Trainer.__init__; 0 (torch's default) would oversubscribe W workers
        torch.set_num_threads(self.cfg.torch_threads or 1)
        return make_agent(self.cfg, seed=self.seed).rollout_policy


class WorkerCollector(Collector):
    """TorchRL's ``Collector`` with a one-line repr: Ray prefixes every log line of an actor with its repr."""

    def __repr__(self) -> str:
        return f"WorkerCollector(worker={self.worker_idx})"


def flatten_workers(batch: TensorDictBase) -> TensorDictBase:
    """[W, N / W, T] -> [N, T], worker 0's robots first (the local collector's layout)."""
    return batch.reshape(-1, batch.shape[-1])


def ray_init_config(cfg: TrainCfg) -> dict[str, Any]:
    """``ray.init`` kwargs: a private runtime on loopback for ``ray_address = ""``, else join that cluster."""
    if cfg.ray_address:
        return {"address": cfg.ray_address}
    return {"address": "local", "include_dashboard": False, "_node_ip_address": "127.0.0.1",
            "num_cpus": max(os.cpu_count() or 1, cfg.ray_workers)}   # each worker reserves 1 CPU: never left pending


# The policies are stateless (the implicit-memory LSTM starts from zero every step): no InitTracker ("is_init") or
# primer is appended to the env. TorchRL 0.14 warns that 0.15 will append an InitTracker by default otherwise.
NO_POLICY_TRANSFORMS: dict[str, Any] = {"auto_register_policy_transforms": False}


def make_collector(cfg: TrainCfg, env: EnvBase | None, policy: TensorDictModuleBase, *,
                   reward_weights: dict[str, float] | None = None) -> BaseCollector:
    """The collector named by ``cfg.collector``; yields [N, T] batches of ``cfg.frames_per_iteration`` frames.

    Args:
        cfg: the run's config (``collector``, ``ray_workers``, ``ray_address``).
        env: the learner's env, stepped by the local collector; unused (may be None) with Ray, whose workers build
            their own.
        policy: the learner's rollout policy; the Ray workers get its weights (their copies are built in-process).
        reward_weights: the reward-curriculum weights the workers' envs start with (the local env already has them).
    """
    if cfg.collector == "local":
        if env is None:
            raise ValueError('collector="local" steps the learner\'s env; got env=None')
        return Collector(env, policy, frames_per_batch=cfg.frames_per_iteration, total_frames=-1,
                         **NO_POLICY_TRANSFORMS)
    if importlib.util.find_spec("ray") is None:
        raise ImportError('collector="ray" needs Ray, an optional extra: pip install -e ".[distributed]"')
    wcfg = worker_cfg(cfg)
    seeds = [worker_seed(cfg, i) for i in range(cfg.ray_workers)]
    with warnings.catch_warnings():
        # RayCollector warns that a policy_factory leaves it no weights to send; sync_collector sends them explicitly
        warnings.filterwarnings("ignore", message="The policy is not an nn.Module")
        collector = RayCollector(
            [WorkerEnv(wcfg, s) for s in seeds],
            policy_factory=[WorkerPolicy(wcfg, s) for s in seeds],
            frames_per_batch=cfg.frames_per_iteration,
            # RayCollector yields nothing for total_frames = -1 (it loops while collected < total): bound it by the run
            total_frames=cfg.iterations * cfg.frames_per_iteration,
            collector_class=WorkerCollector,  # pyright: ignore[reportArgumentType]
            # one dict per worker: RayCollector repeats a single dict W times and writes each worker's
            # policy_factory into it, so with one shared dict every worker would get the last worker's factory
            collector_kwargs=[dict(NO_POLICY_TRANSFORMS) for _ in seeds],
            sync=True,
            postproc=flatten_workers,
            ray_init_config=ray_init_config(cfg),
            remote_configs={"num_cpus": 1},
        )
    sync_collector(collector, policy, reward_weights)
    return collector


def sync_collector(collector: BaseCollector, policy: TensorDictModuleBase,
                   reward_weights: dict[str, float] | None = None) -> None:
    """Push the learner's policy weights (parameters and buffers) and reward weights to the Ray workers.

    The local collector shares the learner's policy and env objects, so there is nothing to push.
    """
    if not isinstance(collector, RayCollector):
        return
    collector.update_policy_weights_(TensorDict.from_module(policy).data)  # pyright: ignore[reportAttributeAccessIssue]
    if reward_weights is not None:
        collector.map_fn("env.base_env.set_reward_weights", [(reward_weights,)] * collector.num_workers)
