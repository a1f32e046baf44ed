"""Exteroceptive sensor alignment bias (DreamWaQ++ Sec. Adversarial Observations, Table "observation noise").

A robot whose extrinsic calibration is off by E (an error transform in the sensor frame) believes the sensor sits at
T_s E instead of T_s. It measures p_s = T_s^{-1} p in the true sensor frame and computes p' = T_s E T_s^{-1} p.
E is sampled once per episode, roll/pitch/yaw and x/y/z uniform in +/- the configured ranges.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.data import Composite

from dwqpp.envs import layout
from dwqpp.transforms.base import ObsTransform, uniform
from dwqpp.transforms.se3 import quat_to_matrix, rpy_to_matrix, transform_points


@dataclass(frozen=True, kw_only=True)
class SensorBiasCfg:
    """Per-episode extrinsic calibration error (DreamWaQ++ Sec. Adversarial Observations)."""

    rpy_range: tuple[float, float, float] = (0.2, 0.15, 0.1)   # roll, pitch, yaw error ~ U(-r, r) [rad]
    xyz_range: tuple[float, float, float] = (0.1, 0.1, 0.1)    # x, y, z error ~ U(-r, r) [m]
    points_key: str = layout.POINTS
    mask_key: str = layout.POINTS_MASK
    sensor_pose_key: str = layout.SENSOR_POSE
    enabled: bool = True
    in_eval: bool = False                                       # keep the bias in evaluation mode

    def __post_init__(self) -> None:
        for name in ("rpy_range", "xyz_range"):
            r = getattr(self, name)
            if len(r) != 3 or not all(0.0 <= x <= 3.15 for x in r):
                raise ValueError(f"{name} must be 3 half-widths in [0, 3.15], got {r}")


def sample_extrinsic_error(n: int, rpy_range: tuple[float, float, float], xyz_range: tuple[float, float, float], *,
                           generator: torch.Generator, like: Tensor) -> tuple[Tensor, Tensor]:
    """E = (R_e, t_e) with rpy ~ U(-rpy_range, rpy_range), xyz ~ U(-xyz_range, xyz_range). Returns [n, 3, 3], [n, 3]."""
    half = like.new_tensor((*rpy_range, *xyz_range))                         # [6]
    e = uniform(-half, half, (n, 6), generator=generator, like=like)         # [n, 6]
    return rpy_to_matrix(e[:, :3]), e[:, 3:]


def apply_extrinsic_error(points: Tensor, mask: Tensor, sensor_pose: Tensor, r_err: Tensor, t_err: Tensor) -> Tensor:
    """p' = T_s E T_s^{-1} p (miscalibrated extrinsic), masked points stay 0.

    Args:
        points: [N, P, 3] body frame, computed with the true extrinsic T_s.
        mask: [N, P] bool validity.
        sensor_pose: [N, 7] T_s, sensor pose in the body frame (xyz, quaternion w x y z).
        r_err: [N, 3, 3] rotation of E (sensor frame).
        t_err: [N, 3] translation of E (sensor frame) [m].

    Returns:
        [N, P, 3] the points the robot computes with the biased extrinsic T_s E.
    """
    r_s, t_s = quat_to_matrix(sensor_pose[:, 3:]), sensor_pose[:, :3]       # [N, 3, 3], [N, 3]
    m = r_s @ r_err @ r_s.mT                                                 # [N, 3, 3] R_s R_e R_s^T
    b = t_s + (r_s @ t_err[..., None]).squeeze(-1) - (m @ t_s[..., None]).squeeze(-1)  # [N, 3]
    return transform_points(points, m, b) * mask[..., None]


class SensorBias(ObsTransform):
    """TorchRL wrapper of :func:`apply_extrinsic_error`; E resampled per robot at reset, kept in buffers."""

    def __init__(self, cfg: SensorBiasCfg = SensorBiasCfg(), *, generator: torch.Generator) -> None:
        super().__init__([cfg.points_key, cfg.mask_key, cfg.sensor_pose_key], [cfg.points_key], enabled=cfg.enabled,
                         in_eval=cfg.in_eval, generator=generator)
        self.cfg = cfg
        self.register_state("r_err", "t_err")

    def _process(self, td: TensorDictBase) -> TensorDictBase:
        if self.active:
            c = self.cfg
            td.set(c.points_key, apply_extrinsic_error(self.need(td, c.points_key), self.need(td, c.mask_key),
                                                       self.need(td, c.sensor_pose_key), self.r_err, self.t_err))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        points = self.need(tensordict_reset, self.cfg.points_key)                 # [N, P, 3]
        n = points.shape[0]
        rows, first = self.rows_to_reset(tensordict, points, self.r_err)
        if first:
            self.r_err = torch.eye(3, dtype=points.dtype, device=points.device).expand(n, 3, 3).clone()
            self.t_err = points.new_zeros(n, 3)
        idx = rows.nonzero().squeeze(-1)
        r, t = sample_extrinsic_error(idx.numel(), self.cfg.rpy_range, self.cfg.xyz_range,
                                      generator=self.rng(), like=points)
        self.r_err = self.r_err.index_copy(0, idx, r)
        self.t_err = self.t_err.index_copy(0, idx, t)
        return self._process(tensordict_reset)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._process(next_tensordict)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        return observation_spec
