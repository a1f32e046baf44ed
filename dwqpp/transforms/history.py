"""Proprioceptive history o^{p,H}_t (DreamWaQ++ Sec. Proprioceptive Encoder, H = 5, 100 ms at 50 Hz)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.data import Composite, Unbounded

from dwqpp import keys
from dwqpp.envs import layout
from dwqpp.transforms.base import ObsTransform


@dataclass(frozen=True, kw_only=True)
class HistoryCfg:
    """Proprioceptive history o^{p,H}_t (DreamWaQ++ Sec. Proprioceptive Encoder)."""

    length: int = 5                                  # H
    proprio_key: str = layout.PROPRIO
    out_key: str = keys.PROPRIO_HISTORY

    def __post_init__(self) -> None:
        if not 1 <= self.length <= 1000:
            raise ValueError(f"length (H) must be in [1, 1000], got {self.length}")


def push_history(hist: Tensor, o_t: Tensor) -> Tensor:
    """o^H_t = [o_{t-H+1}, ..., o_t] (history stack, newest last). hist [N, H, D], o_t [N, D] -> [N, H, D]."""
    return torch.cat((hist[:, 1:], o_t[:, None]), dim=1)


def refill_history(hist: Tensor, o_t: Tensor, rows: Tensor) -> Tensor:
    """Rows ``rows`` [N] bool restart with H copies of o_t; the others are unchanged. -> [N, H, D]."""
    return torch.where(rows[:, None, None], o_t[:, None].expand_as(hist), hist)


class ProprioHistory(ObsTransform):
    """TorchRL wrapper of :func:`push_history` / :func:`refill_history`; owns the [N, H, D] buffer. Always on."""

    def __init__(self, cfg: HistoryCfg = HistoryCfg()) -> None:
        super().__init__([cfg.proprio_key], [cfg.out_key])
        self.cfg = cfg
        self.register_state("hist")

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        o_t = self.need(tensordict_reset, self.cfg.proprio_key)                   # [N, D]
        n = o_t.shape[0]
        rows, first = self.rows_to_reset(tensordict, o_t, self.hist)
        if first:
            self.hist = o_t.new_zeros(n, self.cfg.length, o_t.shape[-1])
        self.hist = refill_history(self.hist, o_t, rows)
        return tensordict_reset.set(self.cfg.out_key, self.hist.clone())

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        self.hist = push_history(self.hist, self.need(next_tensordict, self.cfg.proprio_key))
        return next_tensordict.set(self.cfg.out_key, self.hist.clone())

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        spec = observation_spec[self.cfg.proprio_key]
        *n, d = spec.shape
        observation_spec[self.cfg.out_key] = Unbounded(torch.Size((*n, self.cfg.length, d)), dtype=spec.dtype,
                                                       device=spec.device)
        return observation_spec
