"""Exteroception failure modes for evaluation (DreamWaQ++ Supp. Locomotion under Exteroception Failure).

Modes, applied to a share of the robots from ``onset`` control steps after their reset:

- ``"white_noise"``: every ray returns a point uniform in a body-frame box (the paper's white-noise input).
- ``"missing"``: no point at all (all masked, zeros).
- ``"frozen"``: the camera is detached: the stream stops refreshing, ``points`` (and their mask, ``scan_time``)
  stay those of the last scan before the onset while ``scan_age`` keeps growing, so the memory never re-anchors.
- ``"calibration"``: a large extrinsic error (the camera knocked loose), p' = T_s E T_s^{-1} p as in
  :mod:`dwqpp.transforms.sensor_bias`, E drawn per episode from the wider ranges below.

Put it before the sensor bias, noise and memory transforms. It is active in training and evaluation when enabled.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.data import Composite

from dwqpp.envs import layout
from dwqpp.transforms.base import ObsTransform, rand, uniform
from dwqpp.transforms.sensor_bias import apply_extrinsic_error, sample_extrinsic_error

MODES = ("white_noise", "missing", "frozen", "calibration")


@dataclass(frozen=True, kw_only=True)
class FailureCfg:
    """One exteroception failure mode and who gets it, when."""

    mode: str = "frozen"                                         # one of MODES
    probability: float = 1.0                                     # share of robots failing, drawn at reset
    onset: int = 0                                               # control steps after reset before the failure
    box_low: tuple[float, float, float] = (-1.0, -1.0, -0.6)     # white-noise box, body frame [m]
    box_high: tuple[float, float, float] = (1.5, 1.0, 0.3)
    calibration_rpy: tuple[float, float, float] = (0.6, 0.6, 0.6)  # large error ~ U(-r, r) [rad]
    calibration_xyz: tuple[float, float, float] = (0.2, 0.2, 0.2)  # [m]
    points_key: str = layout.POINTS
    mask_key: str = layout.POINTS_MASK
    age_key: str = layout.SCAN_AGE
    time_key: str = layout.SCAN_TIME                             # frozen too when present
    sensor_pose_key: str = layout.SENSOR_POSE
    enabled: bool = True

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if not 0.0 <= self.probability <= 1.0:
            raise ValueError(f"probability must be in [0, 1], got {self.probability}")
        if not 0 <= self.onset <= 10**6:
            raise ValueError(f"onset must be in [0, 1e6] control steps, got {self.onset}")
        if not all(lo < hi for lo, hi in zip(self.box_low, self.box_high, strict=True)):
            raise ValueError(f"box_low must be < box_high per axis, got {self.box_low}, {self.box_high}")
        for name in ("calibration_rpy", "calibration_xyz"):
            if not all(0.0 <= r <= 3.15 for r in getattr(self, name)):
                raise ValueError(f"{name} must be half-widths in [0, 3.15], got {getattr(self, name)}")


def white_noise_points(n: int, p: int, low: Tensor, high: Tensor, *, generator: torch.Generator) -> Tensor:
    """Points ~ U[low, high]^3 in the body frame. low, high [3] -> [n, p, 3]."""
    return uniform(low, high, (n, p, 3), generator=generator, like=low)


class ExteroFailure(ObsTransform):
    """TorchRL wrapper of the failure modes; per-robot flags, step counters and the frozen scan in buffers."""

    def __init__(self, cfg: FailureCfg = FailureCfg(), *, generator: torch.Generator) -> None:
        c = cfg
        keys = [c.points_key, c.mask_key, c.age_key]
        super().__init__([*keys, c.time_key, c.sensor_pose_key], keys, enabled=c.enabled, in_eval=True,
                         generator=generator)
        self.cfg = cfg
        self.register_state("failing", "steps", "r_err", "t_err", "frozen_points", "frozen_mask", "frozen_age",
                            "frozen_time")

    def _freeze(self, td: TensorDictBase, rows: Tensor) -> None:
        """Capture the scan of ``rows`` (the last one the detached camera delivered)."""
        idx = rows.nonzero().squeeze(-1)
        if idx.numel():
            c = self.cfg
            self.frozen_points = self.frozen_points.index_copy(0, idx, self.need(td, c.points_key)[idx])
            self.frozen_mask = self.frozen_mask.index_copy(0, idx, self.need(td, c.mask_key)[idx])
            self.frozen_age = self.frozen_age.index_copy(0, idx, self.need(td, c.age_key)[idx])
            if c.time_key in td.keys():
                self.frozen_time = self.frozen_time.index_copy(0, idx, self.need(td, c.time_key)[idx])

    def _process(self, td: TensorDictBase, rows: Tensor) -> TensorDictBase:
        """Apply the failure; the frozen scan is captured only in ``rows`` [N] bool (the rows stepped or reset)."""
        if not self.active:
            return td
        c = self.cfg
        on = self.failing & (self.steps >= c.onset)                         # [N]
        if c.mode == "frozen":
            self._freeze(td, rows & self.failing & (self.steps == c.onset))
        pts, mask = self.need(td, c.points_key), self.need(td, c.mask_key)               # [N, P, 3], [N, P]
        n, p = mask.shape
        if c.mode == "white_noise":
            low, high = pts.new_tensor(c.box_low), pts.new_tensor(c.box_high)
            new_pts, new_mask = white_noise_points(n, p, low, high, generator=self.rng()), torch.ones_like(mask)
        elif c.mode == "missing":
            new_pts, new_mask = torch.zeros_like(pts), torch.zeros_like(mask)
        elif c.mode == "calibration":
            new_pts = apply_extrinsic_error(pts, mask, self.need(td, c.sensor_pose_key), self.r_err, self.t_err)
            new_mask = mask
        else:
            new_pts, new_mask = self.frozen_points, self.frozen_mask
            age = self.frozen_age + (self.steps - c.onset).clamp_min(0)
            td.set(c.age_key, torch.where(on, age, self.need(td, c.age_key)))
            if c.time_key in td.keys():
                td.set(c.time_key, torch.where(on, self.frozen_time, self.need(td, c.time_key)))
        td.set(c.points_key, torch.where(on[:, None, None], new_pts, pts))
        return td.set(c.mask_key, torch.where(on[:, None], new_mask, mask))

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        c = self.cfg
        pts = self.need(tensordict_reset, c.points_key)                            # [N, P, 3]
        n = pts.shape[0]
        rows, first = self.rows_to_reset(tensordict, pts, self.failing)
        if first:
            self.failing = torch.zeros(n, dtype=torch.bool, device=pts.device)
            self.steps = torch.zeros(n, dtype=torch.long, device=pts.device)
            self.r_err, self.t_err = pts.new_zeros(n, 3, 3), pts.new_zeros(n, 3)
            self.frozen_points = torch.zeros_like(pts)
            self.frozen_mask = self.need(tensordict_reset, c.mask_key).clone()
            self.frozen_age = self.need(tensordict_reset, c.age_key).clone()
            self.frozen_time = pts.new_zeros(n)
        idx = rows.nonzero().squeeze(-1)
        self.failing = self.failing.index_copy(0, idx, rand((idx.numel(),), generator=self.rng(), like=pts)
                                               < c.probability)
        self.steps = self.steps.index_fill(0, idx, 0)
        r, t = sample_extrinsic_error(idx.numel(), c.calibration_rpy, c.calibration_xyz, generator=self.rng(),
                                      like=pts)
        self.r_err, self.t_err = self.r_err.index_copy(0, idx, r), self.t_err.index_copy(0, idx, t)
        return self._process(tensordict_reset, rows)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        self.steps = self.steps + 1
        return self._process(next_tensordict, torch.ones_like(self.failing))

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        return observation_spec
