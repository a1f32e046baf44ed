"""Rigid-body helpers for the exteroceptive transforms: rotations and SE(3) maps of point clouds.

Conventions: quaternions are (w, x, y, z) like MuJoCo; a pose (R, t) maps frame-B coordinates to frame-A ones,
x_A = R x_B + t; points are row vectors [..., 3], so ``R x`` over a cloud is ``x @ R.mT``.
"""

from __future__ import annotations

import torch
from torch import Tensor

from dwqpp.envs.rotations import quat_to_matrix

__all__ = ["inverse_transform_points", "quat_to_matrix", "rpy_to_matrix", "transform_points"]


def rpy_to_matrix(rpy: Tensor) -> Tensor:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for rpy = (roll, pitch, yaw) [rad]. [..., 3] -> [..., 3, 3]."""
    c, s = rpy.cos(), rpy.sin()
    cr, cp, cy = c.unbind(-1)
    sr, sp, sy = s.unbind(-1)
    r = torch.stack(
        (
            cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
            -sp, cp * sr, cp * cr,
        ),
        dim=-1,
    )  # fmt: skip
    return r.reshape(*rpy.shape[:-1], 3, 3)


def transform_points(points: Tensor, rot: Tensor, trans: Tensor) -> Tensor:
    """x' = R x + t for every point of a batch of clouds. points [N, P, 3], rot [N, 3, 3], trans [N, 3] -> [N, P, 3]."""
    return torch.baddbmm(trans[:, None, :], points, rot.mT)


def inverse_transform_points(points: Tensor, rot: Tensor, trans: Tensor) -> Tensor:
    """x' = R^T (x - t), the inverse of :func:`transform_points`. Shapes as there."""
    return torch.bmm(points - trans[:, None, :], rot)
