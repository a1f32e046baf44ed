"""Clipped PPO surrogate, value and entropy terms on plain tensors (DreamWaQ++ Eq. 1; Schulman 2017, Eq. 7).

    r_i     = exp(log pi(a_i | o_i) - log pi_old(a_i | o_i))
    A_i     = (A_i - mean A) / std A                                    (per minibatch, unbiased std)
    L_clip  = -mean_i min(r_i A_i, clip(r_i, 1 - eps, 1 + eps) A_i)
    L_V     = c_V mean_i max((V_i - R_i)^2, (V_old,i + clip(V_i - V_old,i, -eps_V, eps_V) - R_i)^2)
    L_H     = -c_H mean_i H(pi(. | o_i))

This is the arithmetic of TorchRL 0.14's ``ClipPPOLoss`` with the options :class:`DreamWaQppLoss` uses
(``normalize_advantage``, ``clip_value=True``: eps_V = eps, reduction "mean", no loss mask, no delayed actor),
written out so the fused update (``dwqpp/objectives/fused_loss.py``) can run it without building tensordicts and
distributions for every chunk. The ratio is clipped in log space as TorchRL does (``log r`` clamped to
``[log(1 - eps), log(1 + eps)]``). ``tests/objectives/test_ppo.py`` checks it against ``ClipPPOLoss`` on the same
inputs.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor

LOG_SQRT_2PI = math.log(math.sqrt(2.0 * math.pi))
ENTROPY_CONST = 0.5 + 0.5 * math.log(2.0 * math.pi)
CRITIC_LOSSES = ("l1", "l2", "smooth_l1")


def diag_normal_log_prob(action: Tensor, loc: Tensor, scale: Tensor) -> Tensor:
    """log N(a; loc, diag scale^2) summed over the action dims. [N, A] x3 -> [N].

    The same expression as ``torch.distributions.Normal.log_prob`` (summed by ``Independent``), term for term.
    """
    var = scale**2
    return (-((action - loc) ** 2) / (2 * var) - scale.log() - LOG_SQRT_2PI).sum(-1)


def diag_normal_entropy(scale: Tensor) -> Tensor:
    """H(N(loc, diag scale^2)) = sum_a (1/2 + log(2 pi)/2 + log scale_a). [N, A] -> [N]."""
    return (ENTROPY_CONST + torch.log(scale)).sum(-1)


def standardize_advantage(advantage: Tensor, eps: float | None = None) -> Tensor:
    """(A - mean A) / max(std A, eps) over the whole minibatch (unbiased std; eps: float32 resolution)."""
    eps = torch.finfo(torch.float).resolution if eps is None else eps
    return (advantage - advantage.mean()) / advantage.std().clamp_min(eps)


def _distance(target: Tensor, value: Tensor, kind: str) -> Tensor:
    if kind == "l2":
        return F.mse_loss(target, value, reduction="none")
    if kind == "l1":
        return F.l1_loss(target, value, reduction="none")
    if kind == "smooth_l1":
        return F.smooth_l1_loss(target, value, reduction="none")
    raise ValueError(f"loss_critic_type must be one of {CRITIC_LOSSES}, got {kind!r}")


def clipped_ppo_terms(
    log_prob: Tensor,
    prev_log_prob: Tensor,
    advantage: Tensor,
    entropy: Tensor,
    value: Tensor,
    old_value: Tensor,
    value_target: Tensor,
    *,
    clip_epsilon: float | Tensor,
    entropy_coeff: float | Tensor,
    critic_coeff: float | Tensor,
    value_clip: float | Tensor | None = None,
    normalize_advantage: bool = True,
    loss_critic_type: str = "l2",
) -> dict[str, Tensor]:
    """The PPO part of the DreamWaQ++ loss (Eq. 1) on one minibatch.

    Args:
        log_prob: log pi(a | o) under the current parameters, [N] (with graph).
        prev_log_prob: log pi_old(a | o) stored at rollout time, [N].
        advantage: GAE advantages, [N, 1].
        entropy: H(pi(. | o)) under the current parameters, [N] (with graph).
        value: V(s) under the current parameters, [N, 1] (with graph).
        old_value: V_old(s) stored at rollout time, [N, 1].
        value_target: the GAE return R, [N, 1].
        clip_epsilon: eps of the ratio clip (and of the value clip when ``clip_value``).
        entropy_coeff: c_H.
        critic_coeff: c_V.
        value_clip: eps_V of the pessimistic clipped value loss (legged_gym / rsl_rl); ``None``: plain L_V.
        normalize_advantage: standardize A over the minibatch.
        loss_critic_type: "l2", "l1" or "smooth_l1".

    Returns:
        ``loss_objective``, ``loss_critic``, ``loss_entropy`` (0-d, to minimise) and the diagnostics ``entropy``,
        ``clip_fraction``, ``kl_approx`` (mean of log pi_old - log pi) and, with ``value_clip``,
        ``value_clip_fraction``.
    """
    if normalize_advantage and advantage.numel() > 1:
        advantage = standardize_advantage(advantage)
    log_weight = (log_prob - prev_log_prob).unsqueeze(-1)  # [N, 1]
    eps = torch.as_tensor(clip_epsilon, dtype=log_weight.dtype, device=log_weight.device)
    log_weight_clip = log_weight.clamp((-eps).log1p(), eps.log1p())  # [N, 1]
    gain = torch.minimum(log_weight.exp() * advantage, log_weight_clip.exp() * advantage)  # [N, 1]
    loss_value = _distance(value_target, value, loss_critic_type)  # [N, 1]
    out: dict[str, Tensor] = {}
    if value_clip is not None:
        pre = value - old_value
        eps_v = torch.as_tensor(value_clip, dtype=pre.dtype, device=pre.device)
        clipped = pre.clamp(-eps_v, eps_v)
        with torch.no_grad():
            out["value_clip_fraction"] = (pre != clipped).to(value.dtype).mean()
        loss_value = torch.maximum(loss_value, _distance(value_target, old_value + clipped, loss_critic_type))
    out |= {
        "loss_objective": (-gain).mean(),
        "loss_critic": (critic_coeff * loss_value).mean(),
        "loss_entropy": (-entropy_coeff * entropy.unsqueeze(-1)).mean(),
        "entropy": entropy.detach().mean(),
        "clip_fraction": (log_weight_clip != log_weight).to(log_weight.dtype).mean(),
        "kl_approx": (prev_log_prob - log_prob).detach().mean(),
    }
    return out
