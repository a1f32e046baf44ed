"""Per-robot physics randomization (DreamWaQ++ Table: Domain randomization ranges)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor


def _check_range(name: str, r: tuple[float, float], lo: float, hi: float) -> None:
    if len(r) != 2 or not (lo <= r[0] <= r[1] <= hi):
        raise ValueError(f"{name} must be (low, high) with {lo} <= low <= high <= {hi}, got {r}")


@dataclass(frozen=True, kw_only=True)
class RandomizationCfg:
    """Ranges sampled uniformly per robot at every reset. Set ``enabled=False`` for nominal physics."""

    enabled: bool = True
    payload: tuple[float, float] = (-1.0, 2.0)          # added trunk mass [kg]
    kp_factor: tuple[float, float] = (0.9, 1.1)
    kd_factor: tuple[float, float] = (0.9, 1.1)
    motor_strength: tuple[float, float] = (0.9, 1.1)    # torque scale
    com_shift: tuple[float, float] = (-0.05, 0.05)      # trunk CoM shift per axis [m]
    friction: tuple[float, float] = (0.2, 1.25)
    push_interval_s: float = 15.0                       # random pushes (legged_gym): v_xy += U(+-push_vel) every T
    push_vel: float = 1.0                               # [m/s]

    def __post_init__(self) -> None:
        _check_range("payload", self.payload, -3.0, 10.0)
        _check_range("kp_factor", self.kp_factor, 0.1, 10.0)
        _check_range("kd_factor", self.kd_factor, 0.0, 10.0)
        _check_range("motor_strength", self.motor_strength, 0.1, 10.0)
        _check_range("com_shift", self.com_shift, -0.2, 0.2)
        _check_range("friction", self.friction, 0.0, 3.0)
        if self.push_interval_s <= 0:
            raise ValueError(f"push_interval_s must be > 0 s, got {self.push_interval_s}")
        if not (0.0 <= self.push_vel <= 5.0):
            raise ValueError(f"push_vel must be in [0, 5] m/s, got {self.push_vel}")


PARAM_NAMES = ("payload", "kp_factor", "kd_factor", "motor_strength", "com_x", "com_y", "com_z", "friction")


def _u(n: int, r: tuple[float, float], generator: torch.Generator) -> Tensor:
    return r[0] + (r[1] - r[0]) * torch.rand(n, generator=generator)


def sample_physics(n: int, cfg: RandomizationCfg, *, generator: torch.Generator) -> Tensor:
    """Physics parameters [n, 8] in PARAM_NAMES order; each ~ U(range), or the nominal values when disabled."""
    if not cfg.enabled:
        return nominal_physics(n)
    com = [_u(n, cfg.com_shift, generator) for _ in range(3)]
    return torch.stack(
        (
            _u(n, cfg.payload, generator),
            _u(n, cfg.kp_factor, generator),
            _u(n, cfg.kd_factor, generator),
            _u(n, cfg.motor_strength, generator),
            *com,
            _u(n, cfg.friction, generator),
        ),
        dim=-1,
    )


def nominal_physics(n: int) -> Tensor:
    """No payload, nominal gains, no CoM shift, friction 1. [n, 8]."""
    return torch.tensor([0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0]).expand(n, -1).clone()


def physics_extremes(cfg: RandomizationCfg) -> Tensor:
    """All 2^8 corners of the randomization box, [256, 8] (for the stand-still test)."""
    ranges = [cfg.payload, cfg.kp_factor, cfg.kd_factor, cfg.motor_strength, cfg.com_shift, cfg.com_shift,
              cfg.com_shift, cfg.friction]
    corners = torch.cartesian_prod(*[torch.tensor(r, dtype=torch.float32) for r in ranges])
    return corners
