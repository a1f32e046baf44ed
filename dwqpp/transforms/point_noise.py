"""Exteroceptive measurement noise at three levels (DreamWaQ++ Sec. Adversarial Observations).

Interpretation of the paper's table: at reset each robot draws a level l in {low, medium, high} with probabilities
(0.3, 0.5, 0.2), then an amplitude a ~ U[range_l] ([0, 0.03], [0.03, 0.1], [0.1, 0.3] m) kept for the episode.
Every valid point of a scan gets eps ~ U[-a, a]^3 (per axis, body frame, sensor-agnostic). The noise is a property
of the measurement: it is drawn when a scan arrives (``scan_age == 0``) and held while the same scan is repeated,
so the memory (which stores a scan once) and a reader of ``points`` see the same values.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.data import Composite

from dwqpp.envs import layout
from dwqpp.transforms.base import ObsTransform, rand, uniform

_LEVELS = ((0.0, 0.03), (0.03, 0.1), (0.1, 0.3))


@dataclass(frozen=True, kw_only=True)
class PointNoiseCfg:
    """Per-robot noise level and amplitude, per-point uniform noise (DreamWaQ++ Table "observation noise")."""

    levels: tuple[tuple[float, float], ...] = _LEVELS       # amplitude range [m] of each level: low, medium, high
    probabilities: tuple[float, ...] = (0.3, 0.5, 0.2)      # share of robots at each level
    hold_between_scans: bool = True                         # False: fresh noise every control step
    points_key: str = layout.POINTS
    mask_key: str = layout.POINTS_MASK
    age_key: str = layout.SCAN_AGE
    enabled: bool = True
    in_eval: bool = False

    def __post_init__(self) -> None:
        if len(self.levels) != len(self.probabilities) or not self.levels:
            raise ValueError(f"levels and probabilities must have the same length >= 1, got {len(self.levels)} and "
                             f"{len(self.probabilities)}")
        for lo, hi in self.levels:
            if not 0.0 <= lo <= hi <= 10.0:
                raise ValueError(f"levels must be ranges 0 <= low <= high <= 10 m, got {(lo, hi)}")
        if any(p < 0.0 for p in self.probabilities) or abs(sum(self.probabilities) - 1.0) > 1e-6:
            raise ValueError(f"probabilities must be >= 0 and sum to 1, got {self.probabilities}")


def sample_noise_levels(n: int, levels: tuple[tuple[float, float], ...], probabilities: tuple[float, ...], *,
                        generator: torch.Generator, like: Tensor) -> tuple[Tensor, Tensor]:
    """l ~ Categorical(probabilities), a ~ U[levels[l]]. Returns level [n] int64 and amplitude [n] [m]."""
    cum = torch.tensor(probabilities, dtype=torch.float64).cumsum(0)[:-1].to(like.device)  # [L-1]
    level = torch.bucketize(rand((n,), generator=generator, like=cum), cum, right=True)  # [n]
    bounds = like.new_tensor(levels)                                         # [L, 2]
    lo, hi = bounds[level, 0], bounds[level, 1]
    return level, uniform(lo, hi, (n,), generator=generator, like=like)


def sample_point_noise(amplitude: Tensor, num_points: int, *, generator: torch.Generator) -> Tensor:
    """eps ~ U[-a, a]^3 per point. amplitude [N] -> [N, P, 3]."""
    n = amplitude.shape[0]
    return uniform(-1.0, 1.0, (n, num_points, 3), generator=generator, like=amplitude) * amplitude[:, None, None]


class PointNoise(ObsTransform):
    """TorchRL wrapper: ``points`` += eps * mask; level, amplitude [N] and eps [N, P, 3] in buffers."""

    def __init__(self, cfg: PointNoiseCfg = PointNoiseCfg(), *, generator: torch.Generator) -> None:
        super().__init__([cfg.points_key, cfg.mask_key, cfg.age_key], [cfg.points_key], enabled=cfg.enabled,
                         in_eval=cfg.in_eval, generator=generator)
        self.cfg = cfg
        self.register_state("level", dtype=torch.long)
        self.register_state("amplitude", "eps")

    def _redraw(self, rows: Tensor) -> None:
        idx = rows.nonzero().squeeze(-1)
        if idx.numel():
            eps = sample_point_noise(self.amplitude[idx], self.eps.shape[1], generator=self.rng())
            self.eps = self.eps.index_copy(0, idx, eps)

    def _process(self, td: TensorDictBase) -> TensorDictBase:
        if self.active:
            c = self.cfg
            td.set(c.points_key, (self.need(td, c.points_key) + self.eps) * self.need(td, c.mask_key)[..., None])
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        c = self.cfg
        points = self.need(tensordict_reset, c.points_key)                        # [N, P, 3]
        n = points.shape[0]
        rows, first = self.rows_to_reset(tensordict, points, self.eps)
        if first:
            self.level = torch.zeros(n, dtype=torch.long, device=points.device)
            self.amplitude = points.new_zeros(n)
            self.eps = torch.zeros_like(points)
        idx = rows.nonzero().squeeze(-1)
        level, amp = sample_noise_levels(idx.numel(), c.levels, c.probabilities, generator=self.rng(),
                                         like=points)
        self.level = self.level.index_copy(0, idx, level)
        self.amplitude = self.amplitude.index_copy(0, idx, amp)
        self._redraw(rows)
        return self._process(tensordict_reset)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        if self.active:
            age = self.need(next_tensordict, self.cfg.age_key)                    # [N]
            self._redraw(age == 0 if self.cfg.hold_between_scans else torch.ones_like(age, dtype=torch.bool))
        return self._process(next_tensordict)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        return observation_spec
