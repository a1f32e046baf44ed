"""Reward curriculum: exponential annealing of the style-reward weights (DreamWaQ++ Eq. 15, Sec. Reward Functions)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor, nn

# Initial weights w_0 (paper Table "Initial weight w_0 for selected style rewards"; docs/reference.md, "Reward
# curriculum"), keyed by the term names of ``dwqpp.envs.rewards.RewardCfg``; before the x dt scaling the env applies.
STYLE_WEIGHTS_W0: tuple[tuple[str, float], ...] = (
    ("style_joint_torque", -5e-6),
    ("style_joint_vel", -6e-6),
    ("style_joint_acc", -7.5e-8),
    ("style_action_rate", -1.5e-5),
    ("style_smoothness", -1.5e-5),
)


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
    """Reward curriculum (DreamWaQ++ Eq. 15)."""

    decay: float = 0.998  # λ, per learning iteration
    initial_weights: tuple[tuple[str, float], ...] = STYLE_WEIGHTS_W0  # (term name, w_0)

    def __post_init__(self) -> None:
        if not 0.0 < self.decay <= 1.0:
            raise ValueError(f"decay (λ) must be in (0, 1], got {self.decay}")
        names = [n for n, _ in self.initial_weights]
        if len(set(names)) != len(names):
            raise ValueError(f"initial_weights has duplicate term names: {names}")
        for n, w in self.initial_weights:
            if not math.isfinite(w):
                raise ValueError(f"initial_weights[{n!r}] must be finite, got {w}")


class RewardCurriculum(nn.Module):
    """Stateful wrapper of :func:`annealed_weights`; the iteration counter lives in a buffer (``state_dict`` resumes).

    The recipe calls :meth:`step` once per learning iteration and hands the returned ``{name: w_i}`` to the env
    (``QuadrupedEnv.set_reward_weights``). :meth:`weights` gives the current weights without stepping.
    """

    iteration: Tensor
    w0: Tensor

    def __init__(self, cfg: RewardCurriculumCfg | None = None) -> None:
        super().__init__()
        self.cfg = cfg if cfg is not None else RewardCurriculumCfg()
        self.names = tuple(n for n, _ in self.cfg.initial_weights)
        self.register_buffer("iteration", torch.zeros((), dtype=torch.int64))
        self.register_buffer(
            "w0", torch.tensor([w for _, w in self.cfg.initial_weights], dtype=torch.float64), persistent=False
        )  # from the cfg, not checkpointed

    def weights(self) -> dict[str, float]:
        """Current weights w_i, keyed by term name."""
        w = annealed_weights(self.w0, self.cfg.decay, self.iteration)
        return dict(zip(self.names, w.tolist(), strict=True))

    def step(self) -> dict[str, float]:
        """Advances i -> i + 1 and returns the new weights w_{i+1}."""
        self.iteration += 1
        return self.weights()
