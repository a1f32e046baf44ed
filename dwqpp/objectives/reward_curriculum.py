"""Reward curriculum: exponential annealing of the style-reward weights (DreamWaQ++ Eq. 15, Sec. Reward Functions)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import torch
from torch import Tensor, nn

# The style terms the curriculum anneals (DreamWaQ++ Sec. Reward Functions, Table "Initial weight w_0 for selected style
# rewards"), keyed by the term names of ``dwqpp.envs.rewards.RewardCfg``. Their initial weights w_0 are the env's own
# reward weights (``RewardCfg.style_*``, the one place they are set); the curriculum only schedules them.
STYLE_TERMS: tuple[str, ...] = ("style_joint_torque", "style_joint_vel", "style_joint_acc", "style_action_rate",
                                "style_smoothness")


def annealed_weights(w0: Tensor, decay: float, iteration: Tensor | int) -> Tensor:
    """w_i = λ^i·w_0, the closed form of w_{i+1} = λ·w_i (DreamWaQ++ Eq. 15). Returns ``w0``'s shape.

    The closed form avoids the drift of repeated float multiplication and makes resuming exact.

    Args:
        w0: initial weights w_0, any shape.
        decay: annealing rate λ ∈ (0, 1] (paper: 0.998).
        iteration: learning iteration i ≥ 0.
    """
    i = torch.as_tensor(iteration, dtype=w0.dtype, device=w0.device)
    return w0 * torch.pow(torch.as_tensor(decay, dtype=w0.dtype, device=w0.device), i)


@dataclass(frozen=True, kw_only=True)
class RewardCurriculumCfg:
    """Reward curriculum (DreamWaQ++ Eq. 15): which terms are annealed, and how fast."""

    decay: float = 0.998  # λ, per learning iteration
    terms: tuple[str, ...] = STYLE_TERMS  # annealed terms; w_0 of each is its weight in the env's reward config

    def __post_init__(self) -> None:
        if not 0.0 < self.decay <= 1.0:
            raise ValueError(f"decay (λ) must be in (0, 1], got {self.decay}")
        if len(set(self.terms)) != len(self.terms):
            raise ValueError(f"terms has duplicate term names: {self.terms}")


class RewardCurriculum(nn.Module):
    """Stateful wrapper of :func:`annealed_weights`; the iteration counter lives in a buffer (``state_dict`` resumes).

    Args:
        cfg: decay and annealed terms.
        initial_weights: w_0 of every term in ``cfg.terms`` (the trainer passes the env's reward weights, so they
            are defined once).

    The recipe calls :meth:`step` once per learning iteration and hands the returned ``{name: w_i}`` to the env
    (``QuadrupedEnv.set_reward_weights``). :meth:`weights` gives the current weights without stepping.
    """

    iteration: Tensor
    w0: Tensor

    def __init__(self, cfg: RewardCurriculumCfg, initial_weights: Mapping[str, float]) -> None:
        super().__init__()
        self.cfg = cfg
        missing = [n for n in cfg.terms if n not in initial_weights]
        if missing:
            raise ValueError(f"reward curriculum: no initial weight for term {missing[0]!r} (initial_weights has "
                             f"{sorted(initial_weights)})")
        w0 = [float(initial_weights[n]) for n in cfg.terms]
        for n, w in zip(cfg.terms, w0, strict=True):
            if not math.isfinite(w):
                raise ValueError(f"reward curriculum: initial weight of {n!r} must be finite, got {w}")
        self.names = cfg.terms
        self.register_buffer("iteration", torch.zeros((), dtype=torch.int64))
        self.register_buffer("w0", torch.tensor(w0, dtype=torch.float64), persistent=False)  # config, not state

    def weights(self) -> dict[str, float]:
        """Current weights w_i, keyed by term name."""
        w = annealed_weights(self.w0, self.cfg.decay, self.iteration)
        return dict(zip(self.names, w.tolist(), strict=True))

    def step(self) -> dict[str, float]:
        """Advances i -> i + 1 and returns the new weights w_{i+1}."""
        self.iteration += 1
        return self.weights()
