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

``precision="bf16"`` runs the actor and the critic under ``torch.autocast(bfloat16)``: their matrix products take
bf16 inputs (fp32 accumulation), their outputs are cast back to fp32 before any loss term, and the parameters, their
gradients and the optimizer stay fp32 (mixed precision). bf16 keeps 8 bits of mantissa, so the networks' outputs
move by about 1 % relative; on the released policy's rollout (action std 0.46) that moved the PPO ratio of the
rollout's own actions by 5.5 % on average and put 2.4 % of them outside the clip range before any step
(``benchmarks/bf16_ratio.py``): the train/rollout mismatch of low-precision policy gradients. :meth:`match_behaviour`
removes it: it recomputes the rollout's action mean, scale and log-prob with the update's own networks (with
``compile``, a no-grad graph whose numbers equal the gradient pass's exactly: ratio 1, Gaussian KL 0), so PPO's ratio
and the trust region measure the update's own steps. The actions were drawn by the fp32 rollout policy, which
differs from the behaviour the ratio now names by that bf16 rounding.
"""

from __future__ import annotations

import contextlib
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
PRECISIONS = ("fp32", "bf16")


def native_bf16(device: torch.device) -> bool:
    """Whether ``device`` multiplies bf16 natively (CPU: AVX512-BF16 or AMX; CUDA: ``is_bf16_supported``).

    Elsewhere bf16 matrix products are emulated and slower than fp32, so ``precision="bf16"`` is refused there.
    """
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    if device.type != "cpu":
        return False
    cpu = torch.cpu
    return any(bool(getattr(cpu, name, lambda: False)()) for name in ("_is_avx512_bf16_supported",
                                                                       "_is_amx_tile_supported"))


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
        precision: ``"fp32"`` or ``"bf16"`` (the actor and critic under ``torch.autocast``, module docstring; call
            :meth:`match_behaviour` on each gathered batch). With ``compile`` and bf16 the no-grad calls run compiled
            too, so :meth:`match_behaviour` and the trust-region check use the gradient pass's kernels.
    """

    def __init__(self, loss: DreamWaQppLoss, *, compile: bool = False, precision: str = "fp32") -> None:
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
        self.precision = precision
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
            self.actor_net = CompiledOrEager(actor_module, no_grad_compiled=precision != "fp32")
            self.critic_net = CompiledOrEager(critic_module, no_grad_compiled=precision != "fp32")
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
        with self._autocast(rollout_loc.device):
            outs = self.actor_net(*(v[k] for k in self.actor.in_keys))
        v.update(zip(self.actor.out_keys, map(_fp32, outs), strict=True))  # live latents replace the stored ones
        loc, scale = v[LOC], v[SCALE]
        with self._autocast(rollout_loc.device):
            value = _fp32(self.critic_net(*(v[k] for k in self.critic.in_keys)))  # [N, 1]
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

    def match_behaviour(self, data: dict[NestedKey, Tensor], chunk: int) -> None:
        """Recompute ``data``'s action mean, scale and log-prob with this loss's actor, in place (bf16 only).

        Rows in chunks of ``chunk`` (the update's, so a compiled actor reuses its graph), no gradients, the stored
        latent noise replayed. Afterwards the first gradient pass sees ratio 1 and Gaussian KL 0 on every row.
        A no-op at fp32, where the rollout's own numbers are the update's to float rounding.
        """
        if self.precision == "fp32":
            return
        with torch.no_grad():
            loc, scale, log_prob = self.policy_on(data, chunk)
        data[LOC], data[SCALE] = loc.reshape(data[LOC].shape), scale.reshape(data[SCALE].shape)
        data[self.log_prob] = log_prob.reshape(data[self.log_prob].shape)

    def policy_on(self, data: Mapping[NestedKey, Tensor], chunk: int) -> tuple[Tensor, Tensor, Tensor]:
        """(loc, scale, log-prob of ``data``'s actions) of this loss's actor at this precision, in fp32, over all rows
        in chunks of ``chunk``; in the caller's grad mode. [N*T, 12], [N*T, 12], [N*T]."""
        n = data[LOC].shape[0]
        locs, scales = [], []
        for c in range(0, n, chunk):
            with self._autocast(data[LOC].device):
                outs = dict(zip(self.actor.out_keys,
                                self.actor_net(*(data[k][c:c + chunk] for k in self.actor.in_keys)), strict=True))
            locs.append(_fp32(outs[LOC]))
            scales.append(_fp32(outs[SCALE]))
        loc, scale = torch.cat(locs), torch.cat(scales)                        # [N*T, 12]
        return loc, scale, diag_normal_log_prob(data[self.action], loc, scale)  # [N*T]

    def _autocast(self, device: torch.device) -> contextlib.AbstractContextManager:
        if self.precision == "bf16":
            return torch.autocast(device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()


def _fp32(t: Tensor) -> Tensor:
    """bf16 outputs of an autocast region back to fp32 (other dtypes as they are)."""
    return t.float() if t.dtype == torch.bfloat16 else t


class CompiledOrEager:
    """``torch.compile(module)`` while gradients are on (and under ``no_grad`` with ``no_grad_compiled``, a second
    graph), the eager ``module`` otherwise or once compiling failed."""

    def __init__(self, module: nn.Module, *, no_grad_compiled: bool = False) -> None:
        self.eager = module
        self.compiled = torch.compile(module, dynamic=False)
        self.no_grad_compiled = no_grad_compiled
        self.failed = False

    def __call__(self, *args: Tensor):
        if self.failed or not (torch.is_grad_enabled() or self.no_grad_compiled):
            return self.eager(*args)
        try:
            return self.compiled(*args)
        except Exception as err:  # any backend failure: fall back; the eager call raises the real errors
            self.failed = True
            warnings.warn(f"torch.compile of {type(self.eager).__name__} failed ({type(err).__name__}: "
                          f"{str(err).splitlines()[0] if str(err) else ''}); running it eagerly. Set "
                          "--ppo.compile False to skip compiling.", RuntimeWarning, stacklevel=2)
            return self.eager(*args)
