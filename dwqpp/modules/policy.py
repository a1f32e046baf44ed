"""Encoder + actor: the training-time policy (wrapped by the recipe) and the deployed one (export), one class each;
the blind DreamWaQ variant is the same class over a :class:`DreamWaQEncoder` (no exteroceptive inputs or outputs).

Training (DreamWaQ++ Sec. Estimation Loss, AdaBoot Eq. 7): the actor reads v = v_hat.detach() where ``boot_mask``
and the ground truth elsewhere, so the PPO loss never trains the velocity head (Eq. 6 does). z^p, z^e, z^pe keep
their graph: the PPO loss trains the encoders jointly with the auxiliary losses (Sec. Overview).
Deployment: deterministic latents, v = v_hat, tensors in, action mean out; traceable and ONNX-exportable.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor, nn

from dwqpp import keys
from dwqpp.modules.actor_critic import Actor
from dwqpp.modules.context import DreamWaQEncoder, DreamWaQppEncoder


def bootstrap_velocity(v_hat: Tensor, v_true: Tensor, boot_mask: Tensor) -> Tensor:
    """v = v_hat.detach() where boot_mask else v_true (AdaBoot, DreamWaQ++ Eq. 7). [N, 3], [N, 3], [N, 1] -> [N, 3]."""
    return torch.where(boot_mask, v_hat.detach(), v_true)


class PolicyOutput(NamedTuple):
    """:class:`PolicyModule` outputs; every field is a tensor (TensorDictModule out_keys map onto them in order)."""

    loc: Tensor  # [N, 12] action mean
    scale: Tensor  # [N, 12] action std
    v_hat: Tensor  # [N, 3] (with graph, for Eq. 6)
    z_p: Tensor  # [N, 32]
    z_e: Tensor  # [N, 32]
    z_pe: Tensor  # [N, 64]
    mu_p: Tensor  # [N, 32]
    sigma_p: Tensor  # [N, 32]
    mu_pe: Tensor  # [N, 64]
    sigma_pe: Tensor  # [N, 64]
    o_next_hat: Tensor  # [N, 45]
    h_hat: Tensor  # [N, 187]
    eps_p: Tensor  # [N, 32] noise used: store it in the rollout, pass it back in the update
    eps_pe: Tensor  # [N, eps_pe_dim]


class BlindPolicyOutput(NamedTuple):
    """:class:`PolicyModule` outputs over a :class:`DreamWaQEncoder` (blind DreamWaQ)."""

    loc: Tensor  # [N, 12]
    scale: Tensor  # [N, 12]
    v_hat: Tensor  # [N, 3]
    z_p: Tensor  # [N, 32]
    mu_p: Tensor  # [N, 32]
    sigma_p: Tensor  # [N, 32]
    o_next_hat: Tensor  # [N, 45]
    eps_p: Tensor  # [N, 32]


# TensorDict keys of the policy's inputs, in :meth:`PolicyModule.forward`'s order (the blind variant: the first five)
IN_KEYS = (keys.PROPRIO, keys.PROPRIO_HISTORY, keys.BASE_LIN_VEL, keys.BOOT_MASK, keys.EPS_P, keys.MEMORY_POINTS,
           keys.MEMORY_MASK, keys.EPS_PE)
BLIND_IN_KEYS = IN_KEYS[:5]


class PolicyModule(nn.Module):
    """The policy: encoder + actor with AdaBoot velocity selection (DreamWaQ++ Eq. 1, 5, 7).

    Over a :class:`DreamWaQppEncoder` it reads the exteroceptive memory and returns a :class:`PolicyOutput`; over a
    :class:`DreamWaQEncoder` (``blind``, the DreamWaQ baseline) it reads proprioception only and returns a
    :class:`BlindPolicyOutput`. ``in_keys`` / ``out_keys`` name the TensorDict keys of its inputs and outputs.

    Args:
        encoder: :class:`DreamWaQppEncoder` or :class:`DreamWaQEncoder`.
        actor: :class:`Actor` with ``latent_dim`` the encoder's z^pe (blind: z^p).
    """

    def __init__(self, encoder: DreamWaQppEncoder | DreamWaQEncoder, actor: Actor) -> None:
        super().__init__()
        self.blind = isinstance(encoder, DreamWaQEncoder)
        latent = encoder.cfg.z_p if self.blind else encoder.cfg.z_pe
        if actor.latent_dim != latent:
            raise ValueError(f"actor latent_dim {actor.latent_dim} != encoder {'z_p' if self.blind else 'z_pe'} "
                             f"{latent}")
        self.encoder, self.actor = encoder, actor
        self.in_keys = list(BLIND_IN_KEYS if self.blind else IN_KEYS)
        self.out_keys = list((BlindPolicyOutput if self.blind else PolicyOutput)._fields)

    def forward(
        self,
        proprio: Tensor,
        proprio_history: Tensor,
        v_true: Tensor,
        boot_mask: Tensor,
        eps_p: Tensor | None = None,
        memory_points: Tensor | None = None,
        memory_mask: Tensor | None = None,
        eps_pe: Tensor | None = None,
        memory_age: Tensor | None = None,
        deterministic: bool = False,
        generator: torch.Generator | None = None,
        extero_features: Tensor | None = None,
    ) -> PolicyOutput | BlindPolicyOutput:
        """Act.

        Args:
            proprio: o^p_t [N, 45].
            proprio_history: [N, H, 45].
            v_true: ground-truth body velocity [N, 3] (same scaling as v_hat).
            boot_mask: [N, 1] bool, True: the actor reads v_hat (detached).
            eps_p: noise for z^p [N, 32] (``None``: drawn and returned).
            memory_points: [N, K*P, 3] (not blind; ``None`` only with ``extero_features``).
            memory_mask: [N, K*P] bool (likewise).
            eps_pe: noise for z^pe [N, eps_pe_dim] (``None``: drawn and returned).
            memory_age: [N, K*P] per-point age, if the encoder uses it.
            deterministic: latents = means.
            generator: RNG for drawn noise.
            extero_features: pooled PointNet features [N, F] stored at rollout time (``encoder.encode_memory``);
                skips the PointNet (see :meth:`DreamWaQppEncoder.forward`).

        Returns:
            :class:`PolicyOutput` (blind: :class:`BlindPolicyOutput`), in ``out_keys`` order.
        """
        if isinstance(self.encoder, DreamWaQEncoder):
            b = self.encoder(proprio_history, eps_p, deterministic, generator)
            loc = self.actor(proprio, bootstrap_velocity(b.v_hat, v_true, boot_mask), b.z_p)  # [N, 12]
            return BlindPolicyOutput(loc, self.actor.scale(loc), b.v_hat, b.z_p, b.mu_p, b.sigma_p, b.o_next_hat,
                                     b.eps_p)
        c = self.encoder(
            proprio_history, memory_points, memory_mask, memory_age, eps_p, eps_pe, deterministic, generator,
            extero_features,
        )  # fmt: skip
        v = bootstrap_velocity(c.v_hat, v_true, boot_mask)  # [N, 3]
        loc = self.actor(proprio, v, c.z_pe)  # [N, 12]
        return PolicyOutput(loc, self.actor.scale(loc), c.v_hat, c.z_p, c.z_e, c.z_pe, c.mu_p, c.sigma_p, c.mu_pe,
                            c.sigma_pe, c.o_next_hat, c.h_hat, c.eps_p, c.eps_pe)  # fmt: skip


class DeployedPolicy(nn.Module):
    """Deployment path: deterministic latents, v = v_hat -> action mean [N, 12]; for torch.jit.trace / ONNX export.

    Over a :class:`DreamWaQEncoder` (blind) it takes (proprio, proprio_history) only.
    """

    def __init__(self, encoder: DreamWaQppEncoder | DreamWaQEncoder, actor: Actor) -> None:
        super().__init__()
        self.encoder, self.actor = encoder, actor

    def forward(
        self,
        proprio: Tensor,
        proprio_history: Tensor,
        memory_points: Tensor | None = None,
        memory_mask: Tensor | None = None,
        memory_age: Tensor | None = None,
    ) -> Tensor:
        """proprio [N, 45], proprio_history [N, H, 45], memory_points [N, K*P, 3], memory_mask [N, K*P] -> [N, 12]."""
        return self.act(proprio, proprio_history, memory_points, memory_mask, memory_age)[0]

    def act(self, proprio: Tensor, proprio_history: Tensor, memory_points: Tensor | None = None,
            memory_mask: Tensor | None = None, memory_age: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """(action mean [N, 12], the estimated body velocity v_hat [N, 3]); the memory integrates v_hat (Eq. 3)."""
        if isinstance(self.encoder, DreamWaQEncoder):
            b = self.encoder(proprio_history, deterministic=True)
            return self.actor(proprio, b.v_hat, b.z_p), b.v_hat
        c = self.encoder(proprio_history, memory_points, memory_mask, memory_age, deterministic=True)
        return self.actor(proprio, c.v_hat, c.z_pe), c.v_hat


class ActionAndVelocity(nn.Module):
    """The exported graph: :meth:`DeployedPolicy.act` as ``forward``, outputs (action, v_hat)."""

    def __init__(self, policy: DeployedPolicy) -> None:
        super().__init__()
        self.policy = policy

    def forward(self, proprio: Tensor, proprio_history: Tensor, memory_points: Tensor | None = None,
                memory_mask: Tensor | None = None) -> tuple[Tensor, Tensor]:
        return self.policy.act(proprio, proprio_history, memory_points, memory_mask)
