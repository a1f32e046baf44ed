"""Roll-Drop: dropout on the observations during rollouts (Campanaro et al. 2023; DreamWaQ++ Sec. Domain Randomization).

One parameter, the rate p: every element of the listed observations is zeroed with probability p and, as in
standard (inverted) dropout, the kept ones are scaled by 1 / (1 - p) so the expectation is unchanged. Applied only
while collecting training rollouts: :func:`dwqpp.transforms.base.set_evaluation` turns it off.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.data import Composite

from dwqpp.envs import layout
from dwqpp.transforms.base import ObsTransform, rand


@dataclass(frozen=True, kw_only=True)
class RollDropCfg:
    """Roll-Drop rate and the observations it applies to (Campanaro et al. 2023)."""

    rate: float = 0.05                               # p, dropout probability per element
    rescale: bool = True                             # kept elements x 1/(1-p) (inverted dropout)
    keys: tuple[str, ...] = (layout.PROPRIO,)        # float observations to drop
    enabled: bool = True

    def __post_init__(self) -> None:
        if not 0.0 <= self.rate < 1.0:
            raise ValueError(f"rate must be in [0, 1), got {self.rate}")
        if not self.keys:
            raise ValueError("keys must name at least one observation")


def roll_drop(x: Tensor, rate: float, *, rescale: bool, generator: torch.Generator) -> Tensor:
    """x * m / (1 - p) with m ~ Bernoulli(1 - p) per element (Campanaro 2023). Any shape -> same shape."""
    keep = rand(x.shape, generator=generator, like=x) >= rate
    out = x * keep
    return out / (1.0 - rate) if rescale else out


class RollDrop(ObsTransform):
    """TorchRL wrapper of :func:`roll_drop` on ``cfg.keys``, at every step and reset; never in evaluation mode."""

    def __init__(self, cfg: RollDropCfg = RollDropCfg(), *, generator: torch.Generator) -> None:
        super().__init__(list(cfg.keys), list(cfg.keys), enabled=cfg.enabled, in_eval=False, generator=generator)
        self.cfg = cfg

    def _process(self, td: TensorDictBase) -> TensorDictBase:
        if self.active and self.cfg.rate > 0.0:
            for key in self.cfg.keys:
                td.set(key, roll_drop(self.need(td, key), self.cfg.rate, rescale=self.cfg.rescale,
                                      generator=self.rng()))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._process(tensordict_reset)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._process(next_tensordict)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        for key in self.cfg.keys:
            if not observation_spec[key].dtype.is_floating_point:
                raise TypeError(f"RollDrop applies to float observations; {key!r} is {observation_spec[key].dtype}")
        return observation_spec
