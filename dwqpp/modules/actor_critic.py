"""Asymmetric actor and critic (DreamWaQ++ Sec. Overview; PPO, Schulman 2017).

    actor:  (o^p_t, v_t, z_t) -> mean of the 12 joint-target actions; state-independent std exp(log_std)
    critic: (s^priv_t, h_t) -> V(s_t)

v_t is the estimated or the ground-truth body velocity (AdaBoot, Eq. 7, decides outside); z_t is z^pe (DreamWaQ++)
or z^p (blind DreamWaQ). MLPs are 512-256-128 ELU by default (legged_gym); 256-128-64 halves the PPO update on CPU
(docs/reference.md, "Measured costs").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from dwqpp.modules.mlp import MLP


@dataclass(frozen=True, kw_only=True)
class ActorCriticCfg:
    """Actor and critic MLPs (DreamWaQ++ Sec. Overview; widths from legged_gym, paper silent)."""

    actor_hidden: tuple[int, ...] = (512, 256, 128)
    critic_hidden: tuple[int, ...] = (512, 256, 128)
    init_std: float = 1.0  # initial action std exp(log_std)
    max_std: float = 0.0   # > 0: the action std is min(exp(log_std), max_std) (not in the paper; 0 = no cap)
    min_std: float = 0.0   # > 0: the action std is max(exp(log_std), min_std) (not in the paper; 0 = no floor)
    proprio_dim: int = 45  # D
    velocity_dim: int = 3  # v
    num_actions: int = 12  # A

    def __post_init__(self) -> None:
        for name in ("actor_hidden", "critic_hidden"):
            widths = getattr(self, name)
            if not isinstance(widths, tuple) or min(widths, default=1) < 1:
                raise ValueError(f"{name} must be a tuple of widths >= 1, got {widths!r}")
        if not (self.init_std > 0.0 and math.isfinite(self.init_std)):
            raise ValueError(f"init_std must be > 0, got {self.init_std}")
        if not (0.0 <= self.max_std <= 10.0):
            raise ValueError(f"max_std must be in [0, 10] (0 = no cap), got {self.max_std}")
        if not (0.0 <= self.min_std <= 10.0):
            raise ValueError(f"min_std must be in [0, 10] (0 = no floor), got {self.min_std}")
        if self.max_std > 0.0 and self.min_std > self.max_std:
            raise ValueError(f"min_std ({self.min_std}) must be <= max_std ({self.max_std})")
        for name in ("proprio_dim", "velocity_dim", "num_actions"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")


class Actor(nn.Module):
    """pi(a | o^p_t, v_t, z_t) = N(MLP(o^p ++ v ++ z), exp(log_std)) (DreamWaQ++ Eq. 1 policy).

    Args:
        latent_dim: size of z (64 for z^pe, 32 for the blind z^p).
        cfg: :class:`ActorCriticCfg`.
    """

    def __init__(self, latent_dim: int, cfg: ActorCriticCfg = ActorCriticCfg()) -> None:
        super().__init__()
        self.net = MLP(cfg.proprio_dim + cfg.velocity_dim + latent_dim, cfg.actor_hidden, cfg.num_actions)
        self.log_std = nn.Parameter(torch.full((cfg.num_actions,), math.log(cfg.init_std)))
        self.latent_dim = latent_dim
        self.min_std, self.max_std = cfg.min_std, cfg.max_std

    def forward(self, proprio: Tensor, v: Tensor, z: Tensor) -> Tensor:
        """proprio [N, 45], v [N, 3], z [N, Z] -> action mean (loc) [N, 12]."""
        return self.net(torch.cat([proprio, v, z], dim=-1))

    def scale(self, loc: Tensor) -> Tensor:
        """State-independent std exp(log_std) broadcast to ``loc`` [N, 12], within [``min_std``, ``max_std``] when set.

        The bounds (``ActorCriticCfg.min_std`` / ``max_std``, not in the paper) hold the exploration noise below or
        above a level whatever the entropy bonus and the policy gradient do to log_std (docs/deviations.md,
        "Bounds on the action std"). A joint's log_std gets no gradient while its std is held at a bound.
        """
        std = self.log_std.exp()                                                         # [12]
        if self.min_std > 0.0 or self.max_std > 0.0:
            std = std.clamp(min=self.min_std if self.min_std > 0.0 else None,
                            max=self.max_std if self.max_std > 0.0 else None)
        return std.expand_as(loc)


class Critic(nn.Module):
    """V(s^priv_t, h_t) = MLP(s^priv ++ h) (asymmetric critic).

    Args:
        privileged_dim: D_priv.
        height_dim: G, the height scan concatenated to the privileged state (0: none).
        cfg: :class:`ActorCriticCfg`.
    """

    def __init__(self, privileged_dim: int, height_dim: int = 187, cfg: ActorCriticCfg = ActorCriticCfg()) -> None:
        super().__init__()
        self.net = MLP(privileged_dim + height_dim, cfg.critic_hidden, 1)
        self.height_dim = height_dim

    def forward(self, privileged: Tensor, height_scan: Tensor | None = None) -> Tensor:
        """privileged [N, D_priv], height_scan [N, G] | None -> value [N, 1]."""
        if self.height_dim == 0:
            return self.net(privileged)
        if height_scan is None:
            raise ValueError(f"this Critic was built with height_dim={self.height_dim}: pass height_scan [N, G]")
        return self.net(torch.cat([privileged, height_scan], dim=-1))
