"""Velocity commands (vx, vy, yaw rate), resampled every 10 s (legged_gym convention).

Ranges: docs/reference.md, "Commands and episodes".
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor


@dataclass(frozen=True, kw_only=True)
class CommandCfg:
    """Uniform command ranges; commands with ||v_xy|| below ``min_norm`` are zeroed (standing still is a skill)."""

    lin_vel_x: tuple[float, float] = (-1.0, 1.0)      # [m/s]
    lin_vel_y: tuple[float, float] = (-1.0, 1.0)      # [m/s]
    yaw_rate: tuple[float, float] = (-1.0, 1.0)       # [rad/s]
    resample_s: float = 10.0                          # [s]
    min_norm: float = 0.2                             # [m/s]

    def __post_init__(self) -> None:
        for name in ("lin_vel_x", "lin_vel_y", "yaw_rate"):
            r = getattr(self, name)
            if len(r) != 2 or not (-5.0 <= r[0] <= r[1] <= 5.0):
                raise ValueError(f"{name} must be (low, high) with -5 <= low <= high <= 5, got {r}")
        if self.resample_s <= 0:
            raise ValueError(f"resample_s must be > 0 s, got {self.resample_s}")
        if not (0.0 <= self.min_norm <= 1.0):
            raise ValueError(f"min_norm must be in [0, 1] m/s, got {self.min_norm}")


def sample_commands(n: int, cfg: CommandCfg, *, generator: torch.Generator) -> Tensor:
    """c = (vx, vy, omega_z), each ~ U(range); ||c_xy|| < min_norm -> c_xy = 0. Returns [n, 3]."""
    lo = torch.tensor([cfg.lin_vel_x[0], cfg.lin_vel_y[0], cfg.yaw_rate[0]])
    hi = torch.tensor([cfg.lin_vel_x[1], cfg.lin_vel_y[1], cfg.yaw_rate[1]])
    c = lo + (hi - lo) * torch.rand(n, 3, generator=generator)
    small = c[:, :2].norm(dim=-1, keepdim=True) < cfg.min_norm
    c[:, :2] = torch.where(small, torch.zeros_like(c[:, :2]), c[:, :2])
    return c
