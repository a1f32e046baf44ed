"""What a run's checkpoint holds: :meth:`Trainer.state_dict` and :meth:`Trainer.load_state_dict`.

The trainer gets these from :class:`TrainerState`; ``training/checkpoint.py`` only writes and reads the files
(atomically, refusing non-finite weights). A resume restores the iteration, the networks (and their weight average),
the optimizer and its learning rate, beta, p_boot, the reward and terrain curricula and every random generator, so
the schedules continue where they stopped; the command line's configuration wins where it differs, with a warning.
"""

from __future__ import annotations

import warnings
from typing import cast

import torch
from torchrl.envs import Compose, TransformedEnv

from dwqpp.envs.quadruped import QuadrupedEnv
from dwqpp.envs.terrain_curriculum import levels_by_kind
from dwqpp.objectives.dreamwaqpp_loss import DreamWaQppLoss
from dwqpp.objectives.reward_curriculum import RewardCurriculum
from dwqpp.training.averaging import WeightAverage
from dwqpp.training.build import Agent, quadruped
from dwqpp.training.checkpoint import FORMAT_VERSION
from dwqpp.training.config import TrainCfg
from dwqpp.training.config_io import config_to_dict

# TorchRL's ClipPPOLoss keeps its coefficients as buffers, so they are in the state dict: loaded as they are, a
# checkpoint's values would silently override the resuming command line (a resume with --loss.ppo.entropy-coeff 0
# once trained with the checkpoint's 0.01 unnoticed). They are configuration, not state: the config's values are kept.
CONFIG_BUFFERS = ("ppo.entropy_coeff", "ppo.critic_coeff", "ppo.clip_epsilon", "ppo.clip_value")


class TrainerState:
    """``state_dict`` / ``load_state_dict`` of :class:`~dwqpp.training.trainer.Trainer` (a mixin over its fields)."""

    cfg: TrainCfg
    loss: DreamWaQppLoss
    average: WeightAverage | None
    optim: torch.optim.Optimizer
    curriculum: RewardCurriculum
    shuffle: torch.Generator
    iteration: int
    frames: int
    wall: float
    lr: float

    env: TransformedEnv  # make_env's pipeline over the QuadrupedEnv
    agent: Agent

    @property
    def base_env(self) -> QuadrupedEnv:
        return quadruped(self.env)

    def generators(self) -> dict[str, torch.Generator]:
        """Every random generator of the run, by name: minibatch shuffling, rollout noise, the env, the transforms."""
        gens = {"shuffle": self.shuffle, "noise": self.agent.noise.generator, "env": self.base_env.generator}
        for i, t in enumerate(cast(Compose, self.env.transform)):
            g = getattr(t, "generator", None)
            if isinstance(g, torch.Generator):
                gens[f"transform{i}"] = g
        return gens

    def level_metrics(self) -> dict[str, float]:
        """``level_<kind>``: each tile kind's mean curriculum level now (for ``metrics.csv``; none with Ray
        collection, whose curriculum runs in the workers' envs)."""
        if self.cfg.collector != "local":
            return {}
        task = self.base_env.task
        by_kind = levels_by_kind(task.levels, task.cols, self.cfg.env.terrain.columns)
        return {f"level_{k}": v for k, v in by_kind.items()}

    def state_dict(self) -> dict:
        """The run's state as plain data (tensors, numbers, the config as a dict): a checkpoint's content."""
        ema = self.average.state_dict() if self.average is not None else None
        return {
            "format": FORMAT_VERSION,
            "iteration": self.iteration,
            "frames": self.frames,
            "wall_s": self.wall,
            "lr": self.lr,
            "model": self.loss.state_dict(),
            **({"model_ema": ema, "ema_decay": self.average.decay} if self.average is not None else {}),
            "optimizer": self.optim.state_dict(),
            "reward_curriculum": self.curriculum.state_dict(),
            "terrain_levels": self.base_env.task.levels.clone(),
            "generators": {k: g.get_state() for k, g in self.generators().items()},
            "config": config_to_dict(self.cfg),           # plain data, rebuilt and validated by config_from_dict
        }

    def load_state_dict(self, state: dict, source: str = "the checkpoint") -> None:
        """Restore :meth:`state_dict`'s output into a freshly built trainer of the same sizes; ``source`` names the
        file in warnings."""
        configured = {k: v.clone() for k, v in self.loss.state_dict().items() if k in CONFIG_BUFFERS}
        self.loss.load_state_dict(state["model"])
        self._keep_configured_coefficients(configured, state["model"], source)
        if self.average is not None:      # an average turned on at this resume starts at the checkpoint's weights
            self.average.load_state_dict(state.get("model_ema", state["model"]))
        elif "model_ema" in state:
            warnings.warn(f"{source} holds a weight average (ppo.ema_decay = {state.get('ema_decay')}) but this run "
                          "has ppo.ema_decay = 0: the average is dropped and later checkpoints hold the PPO iterate "
                          "only", stacklevel=2)
        self.optim.load_state_dict(state["optimizer"])
        self.lr = state["lr"]             # the step size where the run left it (the KL-adaptive schedule moves it)
        saved_lr = state.get("config", {}).get("ppo", {}).get("lr")
        if saved_lr is not None and saved_lr != self.cfg.ppo.lr:       # ppo.lr changed on the resuming command line
            warnings.warn(f"ppo.lr is {self.cfg.ppo.lr} here and was {saved_lr} in {source}: the step size restarts "
                          f"at {self.cfg.ppo.lr} (it was {state['lr']} at the checkpoint)", stacklevel=2)
            self.lr = self.cfg.ppo.lr
        for group in self.optim.param_groups:
            group["lr"] = self.lr
        self.curriculum.load_state_dict(state["reward_curriculum"])
        levels = state["terrain_levels"]
        if levels.shape == self.base_env.task.levels.shape:
            self.base_env.task.levels.copy_(levels)
        # The running episode return and length are not restored: the resumed env starts every robot's episode
        # afresh, and counting on from the saved ones gave episodes of up to 1,300 steps (the limit is 1,000) right
        # after each restart, in the logged lengths and in the returns AdaBoot reads (Eq. 7).
        gens = self.generators()
        if not state["generators"]:     # a reseeded branch (dwqpp.training.branch --reseed)
            warnings.warn(f"{source}: no generator states saved (a reseeded branch); the random draws start from "
                          f"seed {self.cfg.seed}", stacklevel=2)
        for k, s in state["generators"].items():
            if k in gens:
                try:
                    gens[k].set_state(s)
                except RuntimeError:     # saved by a run on another device (CPU and CUDA generator states differ)
                    warnings.warn(f"{source}: generator {k!r} was saved on another device; it starts from its seed",
                                  stacklevel=2)
        self.iteration = state["iteration"]
        self.frames = state["frames"]
        self.wall = state["wall_s"]

    def _keep_configured_coefficients(self, configured: dict[str, torch.Tensor], saved: dict, source: str) -> None:
        """Put the config's loss coefficients back after loading; warn where the checkpoint's differ."""
        own = self.loss.state_dict(keep_vars=True)
        for key, value in configured.items():
            old = saved.get(key)
            if old is not None and not torch.equal(old.to(value.device), value):
                warnings.warn(f"loss.{key} is {value.item():g} here and was {old.item():g} in {source}: this run "
                              f"uses {value.item():g}", stacklevel=3)
            with torch.no_grad():
                own[key].copy_(value)
