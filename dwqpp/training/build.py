"""Assembly in the order of the paper's method: env -> observation pipeline -> networks -> losses."""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictModuleBase, TensorDictSequential
from tensordict.utils import NestedKey
from torch import Tensor, nn
from torchrl.envs import Compose, TransformedEnv
from torchrl.modules import ProbabilisticActor, ValueOperator
from torchrl.modules.distributions import IndependentNormal

from dwqpp import keys
from dwqpp.envs import layout
from dwqpp.envs.observations import PRIVILEGED_DIM
from dwqpp.envs.quadruped import QuadrupedEnv
from dwqpp.envs.terrain import TerrainData
from dwqpp.modules.actor_critic import Actor, Critic
from dwqpp.modules.context import DreamWaQEncoder, DreamWaQppEncoder
from dwqpp.modules.fusion import HeightEncoder
from dwqpp.modules.policy import PolicyModule
from dwqpp.objectives.adaboot import AdaBoot
from dwqpp.objectives.dreamwaqpp_loss import DreamWaQppLoss
from dwqpp.training.config import TrainCfg
from dwqpp.training.seeding import derived_seed, generator, seed_global
from dwqpp.transforms.delay import ProprioDelay
from dwqpp.transforms.history import ProprioHistory
from dwqpp.transforms.memory import ExteroceptiveMemory
from dwqpp.transforms.point_noise import PointNoise
from dwqpp.transforms.proprio_noise import ProprioNoise
from dwqpp.transforms.roll_drop import RollDrop
from dwqpp.transforms.sensor_bias import SensorBias


def make_env(cfg: TrainCfg, *, seed: int, terrain: TerrainData | None = None,
             extra: list | None = None) -> TransformedEnv:
    """The quadruped env wrapped in the paper's observation pipeline (each transform its generator of ``seed``).

    Order: delay (200 Hz) -> proprio noise -> Roll-Drop -> history; [extra (e.g. a failure mode) -> sensor bias ->
    point noise -> memory]. Evaluation switches the randomisers off with ``transforms.base.set_evaluation``.
    The transforms draw on the env's device (their generators live there) and keep their state there.
    """
    base = QuadrupedEnv(cfg.env, terrain=terrain, seed=derived_seed(seed, "env"))
    dev = base.device
    o = cfg.obs

    def gen(name: str) -> torch.Generator:
        return generator(seed, name, dev)

    chain = [ProprioDelay(o.delay, generator=gen("delay")),
             ProprioNoise(o.proprio_noise, generator=gen("proprio_noise")),
             RollDrop(o.roll_drop, generator=gen("roll_drop")), ProprioHistory(o.history)]
    if not cfg.blind:
        chain += [*(extra or []), SensorBias(o.sensor_bias, generator=gen("sensor_bias")),
                  PointNoise(o.point_noise, generator=gen("point_noise")), ExteroceptiveMemory(o.memory)]
    return TransformedEnv(base, Compose(*chain).to(dev))


def quadruped(env: TransformedEnv) -> QuadrupedEnv:
    """The :class:`QuadrupedEnv` under a :func:`make_env` pipeline (a TypeError for another env)."""
    base = env.base_env
    if not isinstance(base, QuadrupedEnv):
        raise TypeError(f"expected a pipeline over a QuadrupedEnv, got {type(base).__name__}")
    return base


class RolloutNoise(TensorDictModuleBase):
    """Writes the latent noise (eps_p, eps_pe ~ N(0, I)) and the AdaBoot mask (~ Bernoulli(p_boot), Eq. 7) before
    the actor, so the PPO update can recompute the exact rollout policy. ``deterministic``: zeros and v_hat."""

    def __init__(self, eps_p_dim: int, eps_pe_dim: int | None, p_boot: AdaBoot, *,
                 generator: torch.Generator, scale: float = 1.0) -> None:
        super().__init__()
        self.scale = scale                      # 1: z ~ N(mu, sigma) as the paper; 0: the policy reads z = mu
        self.eps_p_dim, self.eps_pe_dim, self.p_boot, self.generator = eps_p_dim, eps_pe_dim, p_boot, generator
        self.in_keys = []
        self.out_keys = [keys.EPS_P, keys.BOOT_MASK] + ([keys.EPS_PE] if eps_pe_dim else [])  # pyright: ignore[reportAttributeAccessIssue]
        self.deterministic = False

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        n, dev = td.batch_size[0], self.generator.device                               # the noise lives there
        if self.deterministic:
            td.set(keys.EPS_P, torch.zeros(n, self.eps_p_dim, device=dev))
            td.set(keys.BOOT_MASK, torch.ones(n, 1, dtype=torch.bool, device=dev))
            if self.eps_pe_dim:
                td.set(keys.EPS_PE, torch.zeros(n, self.eps_pe_dim, device=dev))
            return td
        td.set(keys.EPS_P, self.scale * torch.randn(n, self.eps_p_dim, generator=self.generator, device=dev))
        if self.eps_pe_dim:
            td.set(keys.EPS_PE, self.scale * torch.randn(n, self.eps_pe_dim, generator=self.generator, device=dev))
        td.set(keys.BOOT_MASK, self.p_boot.sample(n, generator=self.generator)[:, None])   # AdaBoot, Eq. 7
        return td


class PrivilegedCritic(nn.Module):
    """V(s^priv, g_theta_h(h)): the critic reads the encoded height scan, the contrastive anchor of Eq. 12."""

    def __init__(self, critic: Critic, height_encoder: HeightEncoder) -> None:
        super().__init__()
        self.critic, self.height_encoder = critic, height_encoder

    def forward(self, privileged: Tensor, height_scan: Tensor) -> Tensor:
        return self.critic(privileged, self.height_encoder(height_scan))


@dataclass
class Agent:
    """Everything the PPO loop and the recipes need."""

    actor: ProbabilisticActor            # training actor (reads stored noise)
    rollout_policy: TensorDictSequential  # RolloutNoise + actor, for the collector
    noise: RolloutNoise
    critic: ValueOperator
    loss: DreamWaQppLoss
    encoder: nn.Module
    policy_module: PolicyModule


def make_agent(cfg: TrainCfg, *, seed: int) -> Agent:
    """Networks (DreamWaQ++ Sec. Encoders, Mixer; asymmetric actor-critic) and the composed loss (Eq. 6-14).

    Everything lives on the env's device (``cfg.env.device``), the loss's and the rollout noise's generators too.
    """
    seed_global(seed)                             # network initialisation, then the actor's samples (seeding.py)
    dev = cfg.env.device
    ctx, ac = cfg.context, cfg.actor_critic
    G = cfg.env.height_scan.num_points
    encoder = DreamWaQEncoder(ctx) if cfg.blind else DreamWaQppEncoder(ctx)
    policy = PolicyModule(encoder, Actor(ctx.z_p if cfg.blind else ctx.z_pe, ac))
    eps_pe = None if isinstance(encoder, DreamWaQEncoder) else ctx.eps_pe_dim
    height_decoder = None if isinstance(encoder, DreamWaQEncoder) else encoder.height_decoder
    policy.to(dev)
    module = TensorDictModule(policy, in_keys=cast(list[NestedKey], policy.in_keys),
                              out_keys=cast(list[NestedKey], policy.out_keys))
    actor = ProbabilisticActor(module, in_keys=[keys.LOC, keys.SCALE], distribution_class=IndependentNormal,
                               return_log_prob=True)
    height_encoder = HeightEncoder(G, ctx.z_pe, ctx.height_encoder_hidden).to(dev)
    critic = ValueOperator(PrivilegedCritic(Critic(PRIVILEGED_DIM, ctx.z_pe, ac).to(dev), height_encoder),
                           in_keys=[layout.PRIVILEGED, layout.HEIGHT_SCAN])
    loss = DreamWaQppLoss(actor, critic, cfg.loss, height_encoder=None if cfg.blind else height_encoder,
                          proprio_decoder=encoder.proprio.decoder, height_decoder=height_decoder,
                          generator=generator(seed, "loss", dev)).to(dev)
    noise = RolloutNoise(ctx.z_p, eps_pe, loss.adaboot,
                         generator=generator(seed, "rollout_noise", dev), scale=cfg.latent_noise)
    return Agent(actor=actor, rollout_policy=TensorDictSequential(noise, actor),  # pyright: ignore[reportArgumentType]
                 noise=noise, critic=critic,
                 loss=loss, encoder=encoder, policy_module=policy)
