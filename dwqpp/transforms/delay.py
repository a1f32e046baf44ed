"""Proprioceptive observation delay (DreamWaQ++ Sec. Domain Randomization, "system delay" [0, 15] ms).

The env emits o^p after each of the S physics substeps of the current control step (newest last). A robot with
latency tau sees the substep d = round(tau / physics_dt) steps before the newest: o^p_delayed = o^p_substeps[S-1-d].
Rounding to the nearest substep keeps the mean delay of U[0, 15] ms (7.5 ms); at 200 Hz d in {0, 1, 2, 3} with
probabilities (1/6, 1/3, 1/3, 1/6). The command and last-action slices are taken from the newest substep: they do
not change within a control step, and the policy knows its own last action.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.data import Composite

from dwqpp.envs import layout
from dwqpp.transforms.base import ObsTransform

_NEWEST = ((layout.COMMAND.start, layout.COMMAND.stop), (layout.LAST_ACTION.start, layout.LAST_ACTION.stop))


@dataclass(frozen=True, kw_only=True)
class DelayCfg:
    """Per-robot proprioceptive latency tau ~ U[min_delay, max_delay], resolved at the physics rate."""

    min_delay: float = 0.0                            # [s]
    max_delay: float = 0.015                          # [s]
    physics_dt: float = 0.005                         # substep period [s] (200 Hz)
    substeps: int = 4                                 # S
    per_step: bool = False                            # resample tau every control step (jitter), else per episode
    newest_slices: tuple[tuple[int, int], ...] = _NEWEST  # [start, stop) slices of o^p never delayed
    substeps_key: str = layout.PROPRIO_SUBSTEPS
    proprio_key: str = layout.PROPRIO
    enabled: bool = True
    in_eval: bool = False

    def __post_init__(self) -> None:
        if not 0.0 < self.physics_dt <= 1.0:
            raise ValueError(f"physics_dt must be in (0, 1] s, got {self.physics_dt}")
        if not 1 <= self.substeps <= 1000:
            raise ValueError(f"substeps (S) must be in [1, 1000], got {self.substeps}")
        top = (self.substeps - 0.5) * self.physics_dt
        if not 0.0 <= self.min_delay <= self.max_delay < top:
            raise ValueError(f"min_delay, max_delay must satisfy 0 <= min_delay <= max_delay < (S - 1/2) physics_dt "
                             f"= {top:.4g} s, got {self.min_delay}, {self.max_delay}")
        for a, b in self.newest_slices:
            if not 0 <= a < b:
                raise ValueError(f"newest_slices must be [start, stop) pairs with 0 <= start < stop, got {(a, b)}")


def sample_delay_steps(n: int, min_delay: float, max_delay: float, physics_dt: float, *,
                       generator: torch.Generator, device: torch.device) -> Tensor:
    """d = round(tau / physics_dt), tau ~ U[min_delay, max_delay]. Returns [n] int64 substeps."""
    u = torch.rand(n, generator=generator, device=generator.device, dtype=torch.float64).to(device)
    return torch.round((min_delay + (max_delay - min_delay) * u) / physics_dt).long()


def delay_select(substeps: Tensor, d: Tensor, newest: Tensor) -> Tensor:
    """o^p = o^p_substeps[:, S-1-d] except the ``newest`` dims, from o^p_substeps[:, S-1].

    Args:
        substeps: [N, S, D] o^p after each substep of the control step, newest last.
        d: [N] int64 delay in substeps, 0 <= d < S.
        newest: [D] bool, dims taken from the newest substep.

    Returns:
        [N, D] delayed observation.
    """
    n, s, dim = substeps.shape
    idx = (s - 1 - d).view(n, 1, 1).expand(n, 1, dim)                       # [N, 1, D]
    delayed = substeps.gather(1, idx).squeeze(1)                             # [N, D]
    return torch.where(newest, substeps[:, -1], delayed)


class ProprioDelay(ObsTransform):
    """TorchRL wrapper of :func:`delay_select`: writes ``proprio`` from ``proprio_substeps``; d [N] in a buffer."""

    def __init__(self, cfg: DelayCfg = DelayCfg(), *, generator: torch.Generator) -> None:
        super().__init__([cfg.substeps_key], [cfg.proprio_key], enabled=cfg.enabled, in_eval=cfg.in_eval,
                         generator=generator)
        self.cfg = cfg
        self.register_state("d", dtype=torch.long)

    def _sample(self, n: int, device: torch.device) -> Tensor:
        c = self.cfg
        return sample_delay_steps(n, c.min_delay, c.max_delay, c.physics_dt, generator=self.rng(), device=device)

    def _process(self, td: TensorDictBase) -> TensorDictBase:
        if not self.active:
            return td
        sub = self.need(td, self.cfg.substeps_key)                                # [N, S, D]
        newest = torch.zeros(sub.shape[-1], dtype=torch.bool, device=sub.device)
        for a, b in self.cfg.newest_slices:
            newest[a:b] = True
        return td.set(self.cfg.proprio_key, delay_select(sub, self.d, newest))

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        sub = self.need(tensordict_reset, self.cfg.substeps_key)
        n = sub.shape[0]
        rows, first = self.rows_to_reset(tensordict, sub, self.d)
        if first:                         # the first reset: check the env
            self._check_env(sub)
            self.d = torch.zeros(n, dtype=torch.long, device=sub.device)
        self.d = torch.where(rows, self._sample(n, sub.device), self.d)
        return self._process(tensordict_reset)

    def _check_env(self, sub: Tensor) -> None:
        c, name = self.cfg, type(self).__name__
        if sub.dim() != 3 or sub.shape[1] != c.substeps:
            raise ValueError(f"{name}: {c.substeps_key!r} must be [N, S, D] with S = DelayCfg.substeps = {c.substeps}, "
                             f"got {tuple(sub.shape)}")
        d = sub.shape[-1]
        outside = [sl for sl in c.newest_slices if sl[1] > d]
        if outside:
            raise ValueError(f"{name}: DelayCfg.newest_slices {outside} reach past the observation's D = {d} channels "
                             "(the defaults are the Go1's command and last-action slices); give your env's slices, or "
                             "() for none")

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        if self.cfg.per_step:
            self.d = self._sample(self.d.shape[0], self.d.device)
        return self._process(next_tensordict)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        s = observation_spec[self.cfg.substeps_key].shape[-2]
        if s != self.cfg.substeps:
            raise ValueError(f"DelayCfg.substeps is {self.cfg.substeps} but {self.cfg.substeps_key!r} has S = {s}")
        return observation_spec
