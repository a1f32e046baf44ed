"""Uniform proprioceptive observation noise (DreamWaQ++ Sec. Adversarial Observations, Table "observation noise").

o^p_t <- o^p_t + u * a, u ~ U[-1, 1]^D fresh every control step, with a the paper's half-widths in physical units
times the layout scale of each slice (``proprio`` is scaled). The command and last-action slices are noise-free.
The gravity vector of the layout is a unit vector: its +/-0.05 (printed in m/s^2 in the paper) is applied to it
as legged_gym does. The body-linear-velocity noise (+/-0.1 m/s) has no slice in o^p and is not applied here.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.data import Composite

from dwqpp.envs import layout
from dwqpp.transforms.base import ObsTransform, uniform


@dataclass(frozen=True, kw_only=True)
class ProprioNoiseCfg:
    """Half-widths of the uniform proprioceptive noise, physical units (DreamWaQ++ Table "observation noise")."""

    ang_vel: float = 0.2                     # omega [rad/s]
    gravity: float = 0.05                    # projected gravity (unit vector)
    joint_pos: float = 0.01                  # q [rad]
    joint_vel: float = 1.5                   # qd [rad/s]
    scale: float = 1.0                       # global multiplier (noise level curriculum)
    custom_amplitude: tuple[float, ...] | None = None  # per-dim half-widths in o^p units: another layout
    proprio_key: str = layout.PROPRIO
    enabled: bool = True
    in_eval: bool = False

    def __post_init__(self) -> None:
        for name, top in (("ang_vel", 10.0), ("gravity", 1.0), ("joint_pos", 1.0), ("joint_vel", 50.0),
                          ("scale", 10.0)):
            if not 0.0 <= getattr(self, name) <= top:
                raise ValueError(f"{name} must be in [0, {top}], got {getattr(self, name)}")
        if self.custom_amplitude is not None and not all(a >= 0.0 for a in self.custom_amplitude):
            raise ValueError(f"custom_amplitude must be half-widths >= 0, got {self.custom_amplitude}")

    @property
    def amplitude(self) -> tuple[float, ...]:
        """Half-width per dim of the scaled o^p (layout order, [D] = 45), or ``scale * custom_amplitude``."""
        if self.custom_amplitude is not None:
            return tuple(self.scale * a for a in self.custom_amplitude)
        a = [0.0] * layout.PROPRIO_DIM
        for sl, value in ((layout.OMEGA, self.ang_vel * layout.ANG_VEL_SCALE), (layout.GRAVITY, self.gravity),
                          (layout.JOINT_POS, self.joint_pos * layout.JOINT_POS_SCALE),
                          (layout.JOINT_VEL, self.joint_vel * layout.JOINT_VEL_SCALE)):
            a[sl] = [self.scale * value] * (sl.stop - sl.start)
        return tuple(a)


def add_uniform_noise(o: Tensor, amplitude: Tensor, *, generator: torch.Generator) -> Tensor:
    """o + u * a, u ~ U[-1, 1] per element. o [N, D], amplitude [D] -> [N, D]."""
    return o + uniform(-1.0, 1.0, o.shape, generator=generator, like=o) * amplitude


class ProprioNoise(ObsTransform):
    """TorchRL wrapper of :func:`add_uniform_noise` on ``proprio``, at every step and at reset. Stateless."""

    amplitude: Tensor

    def __init__(self, cfg: ProprioNoiseCfg = ProprioNoiseCfg(), *, generator: torch.Generator) -> None:
        super().__init__([cfg.proprio_key], [cfg.proprio_key], enabled=cfg.enabled, in_eval=cfg.in_eval,
                         generator=generator)
        self.cfg = cfg
        self.register_buffer("amplitude", torch.tensor(cfg.amplitude))

    def _process(self, td: TensorDictBase) -> TensorDictBase:
        if self.active:
            o = self.need(td, self.cfg.proprio_key)                               # [N, D]
            td.set(self.cfg.proprio_key, add_uniform_noise(o, self.amplitude.to(o.dtype), generator=self.rng()))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._process(tensordict_reset)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._process(next_tensordict)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        d = observation_spec[self.cfg.proprio_key].shape[-1]
        if d != self.amplitude.numel():
            raise ValueError(f"ProprioNoise expects {self.cfg.proprio_key!r} of dim {self.amplitude.numel()}, got {d}")
        return observation_spec
