"""The composed DreamWaQ++ loss on plain tensors: the fast path of the PPO update (DreamWaQ++ Eq. 1, 6, 8, 9, 12, 14).

:class:`DreamWaQppLoss` is the TorchRL form: per chunk it indexes the whole rollout tensordict, shallow-copies it,
runs the actor's TensorDictModule (14 output keys), builds an ``IndependentNormal``, runs ClipPPOLoss' bookkeeping
and one output tensordict per auxiliary term. On the CPU preset that bookkeeping cost as much as the critic and the
auxiliary losses together. :class:`FusedDreamWaQppLoss` computes the same numbers from the same modules and buffers:

- :meth:`gather` copies the keys the loss reads out of the rollout once per iteration (``[N*T, ...]`` plain tensors);
- :meth:`__call__` indexes those tensors for a chunk, calls the policy and critic ``nn.Module`` s directly (in the
  order of their TensorDictModules' ``in_keys`` / ``out_keys``), the PPO terms of ``dwqpp.objectives.ppo`` and each
  auxiliary term's ``terms`` (the function its ``forward`` wraps), and returns a ``dict``.

It shares every parameter and buffer with the wrapped loss (β, p_boot, the contrastive loss's generator), so the two
can be swapped at any iteration; ``tests/objectives/test_fused_loss.py`` asserts that both give the same losses and
gradients on one batch. The stochastic latents are replayed from the stored noise as in :class:`DreamWaQppLoss`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from typing import cast

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torch import Tensor, nn

from dwqpp import keys
from dwqpp.objectives.dreamwaqpp_loss import DreamWaQppLoss, gaussian_policy_kl
from dwqpp.objectives.ppo import clipped_ppo_terms, diag_normal_entropy, diag_normal_log_prob

LOC, SCALE = keys.LOC, keys.SCALE                      # the ProbabilisticActor's distribution parameters
MASK_KEYS = (("collector", "mask"), "shifted_valid")   # validity masks ClipPPOLoss would reduce with


class FusedDreamWaQppLoss:
    """Plain-tensor twin of a :class:`DreamWaQppLoss` (same modules, same buffers, same outputs).

    Args:
        loss: the TorchRL loss whose actor (``loss.latent_module``: a TensorDictModule over an ``nn.Module`` that
            returns ``loc``, ``scale`` and the latents) and critic (``loss.ppo.critic_network``) are called.
        compile: run the actor's and the critic's ``nn.Module`` through ``torch.compile`` (inductor, static
            shapes: one graph per chunk size) when gradients are on; under ``no_grad`` (the trust-region check)
            and if compilation fails (inductor needs a C++ compiler; warned once) the eager modules run. They
            share their parameters with the eager modules, which the rollout, the checkpoint and the TorchRL path
            keep using. The compiled kernels reassociate float sums, so losses and gradients differ from the eager
            ones by float rounding (``tests/objectives/test_fused_loss.py``).
    """

    def __init__(self, loss: DreamWaQppLoss, *, compile: bool = False) -> None:
        ppo = loss.ppo
        if ppo.delay_actor or getattr(ppo, "max_importance_ratio", None) is not None or ppo.advantage_norm is not None:
            raise ValueError("the fused loss implements ClipPPOLoss without delay_actor, max_importance_ratio and "
                             "advantage_norm: use the TorchRL loss (ppo.fused=False) for those")
        self.loss = loss
        self.actor = cast(TensorDictModule, loss.latent_module)
        self.critic = cast(TensorDictModule, ppo.critic_network)
        actor_module, critic_module = cast(nn.Module, self.actor.module), cast(nn.Module, self.critic.module)
        self.actor_net: Callable[..., tuple[Tensor, ...]] = actor_module
        self.critic_net: Callable[..., Tensor] = critic_module
        if compile:
            self.actor_net = CompiledOrEager(actor_module)
            self.critic_net = CompiledOrEager(critic_module)
        if LOC not in self.actor.out_keys or SCALE not in self.actor.out_keys:
            raise ValueError(f"the actor's module must write {LOC!r} and {SCALE!r}, got {self.actor.out_keys}")
        k = ppo.tensor_keys
        self.action: NestedKey = cast(NestedKey, k.action)
        self.log_prob: NestedKey = cast(NestedKey, k.sample_log_prob)
        self.advantage: NestedKey = cast(NestedKey, k.advantage)
        self.value: NestedKey = cast(NestedKey, k.value)
        self.value_target: NestedKey = cast(NestedKey, k.value_target)
        live = set(self.actor.out_keys)
        need: list[NestedKey] = [*cast(list[NestedKey], self.actor.in_keys),
                                 *cast(list[NestedKey], self.critic.in_keys), self.action, self.log_prob,
                                 self.advantage, self.value_target, self.value, LOC, SCALE]
        for term in loss.aux_losses:
            need += [k for k in term.tensor_keys.__dict__.values() if k not in live]
        self.keys: tuple[NestedKey, ...] = tuple(dict.fromkeys(need))       # ordered, unique

    def gather(self, batch: TensorDictBase) -> dict[NestedKey, Tensor]:
        """The tensors the loss reads, flattened to [N*T, ...] and contiguous (once per iteration, after GAE)."""
        flat = batch.reshape(-1)
        missing = [k for k in self.keys if k not in flat.keys(include_nested=True)]
        if missing:
            raise KeyError(f"the rollout lacks {missing} (run GAE before gather: advantage, value_target)")
        for key in MASK_KEYS:
            if key in flat.keys(include_nested=True) and not bool(flat.get(key).all()):
                raise ValueError(f"the rollout has invalid steps ({key!r} is False somewhere), which the fused loss "
                                 "does not mask: use the TorchRL loss (ppo.fused=False)")
        return {k: flat.get(k).detach().contiguous() for k in self.keys}

    def __call__(self, data: Mapping[NestedKey, Tensor], index: Tensor | None = None) -> dict[str, Tensor]:
        """Losses (``loss_*``, 0-d) and diagnostics on the rows ``index`` of ``data`` (all rows if ``None``)."""
        loss, ppo = self.loss, self.loss.ppo
        v: dict[NestedKey, Tensor] = dict(data) if index is None else {k: t[index] for k, t in data.items()}
        rollout_loc, rollout_scale = v[LOC], v[SCALE]
        outs = self.actor_net(*(v[k] for k in self.actor.in_keys))
        v.update(zip(self.actor.out_keys, outs, strict=True))              # live latents replace the stored ones
        loc, scale = v[LOC], v[SCALE]
        value = self.critic_net(*(v[k] for k in self.critic.in_keys))  # [N, 1]
        out = clipped_ppo_terms(
            diag_normal_log_prob(v[self.action], loc, scale), v[self.log_prob], v[self.advantage],
            diag_normal_entropy(scale), value, v[self.value], v[self.value_target],
            clip_epsilon=cast(Tensor, ppo.clip_epsilon), entropy_coeff=cast(Tensor, ppo.entropy_coeff),
            critic_coeff=cast(Tensor, ppo.critic_coeff), value_clip=cast(Tensor | None, ppo.clip_value),
            normalize_advantage=ppo.normalize_advantage,
            loss_critic_type=ppo.loss_critic_type,
        )
        if not ppo.entropy_bonus:                                          # ClipPPOLoss then writes neither
            del out["loss_entropy"], out["entropy"]
        for term in loss.aux_losses:
            out |= term.terms(v.__getitem__)
        out["p_boot"] = loss.adaboot.p_boot.detach().clone()
        out["kl_gauss"] = gaussian_policy_kl(rollout_loc, rollout_scale, loc.detach(), scale.detach())
        return out



class CompiledOrEager:
    """``torch.compile(module)`` while gradients are on, the eager ``module`` otherwise or once compiling failed."""

    def __init__(self, module: nn.Module) -> None:
        self.eager = module
        self.compiled = torch.compile(module, dynamic=False)
        self.failed = False

    def __call__(self, *args: Tensor):
        if self.failed or not torch.is_grad_enabled():
            return self.eager(*args)
        try:
            return self.compiled(*args)
        except Exception as err:  # any backend failure: fall back; the eager call raises the real errors
            self.failed = True
            warnings.warn(f"torch.compile of {type(self.eager).__name__} failed ({type(err).__name__}: "
                          f"{str(err).splitlines()[0] if str(err) else ''}); running it eagerly. Set "
                          "--ppo.compile False to skip compiling.", RuntimeWarning, stacklevel=2)
            return self.eager(*args)
