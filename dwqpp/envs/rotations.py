"""Quaternion helpers (w, x, y, z convention, as MuJoCo), vectorised over any leading shape."""

from __future__ import annotations

import torch
from torch import Tensor


def quat_to_matrix(q: Tensor) -> Tensor:
    """Rotation matrix R(q) of a quaternion q = (w, x, y, z), normalised first. [..., 4] -> [..., 3, 3]."""
    q = q / q.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        (
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ),
        dim=-1,
    ).reshape(*q.shape[:-1], 3, 3)


def rotate_inverse(q: Tensor, v: Tensor) -> Tensor:
    """R(q)^T v: a world-frame vector expressed in the body frame. q [..., 4], v [..., 3] -> [..., 3]."""
    w = q[..., :1]
    u = -q[..., 1:]                                    # conjugate
    t = 2.0 * torch.linalg.cross(u, v, dim=-1)
    return v + w * t + torch.linalg.cross(u, t, dim=-1)


def rotate(q: Tensor, v: Tensor) -> Tensor:
    """R(q) v: a body-frame vector expressed in the world frame. q [..., 4], v [..., 3] -> [..., 3]."""
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * torch.linalg.cross(u, v, dim=-1)
    return v + w * t + torch.linalg.cross(u, t, dim=-1)


def yaw_of(q: Tensor) -> Tensor:
    """Heading angle psi [rad] of the body x axis projected on the ground plane. [..., 4] -> [...]."""
    w, x, y, z = q.unbind(-1)
    return torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def heading_xy(q: Tensor) -> Tensor:
    """Unit vector (cos psi, sin psi) of the body x axis projected on the ground plane (:func:`yaw_of`).
    [..., 4] -> [..., 2]."""
    yaw = yaw_of(q)
    return torch.stack((yaw.cos(), yaw.sin()), -1)


def quat_from_euler(roll: Tensor, pitch: Tensor, yaw: Tensor) -> Tensor:
    """q = Rz(yaw) Ry(pitch) Rx(roll) as (w, x, y, z). [...] x 3 -> [..., 4]."""
    cr, sr = torch.cos(roll / 2), torch.sin(roll / 2)
    cp, sp = torch.cos(pitch / 2), torch.sin(pitch / 2)
    cy, sy = torch.cos(yaw / 2), torch.sin(yaw / 2)
    return torch.stack(
        (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
         cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy),
        dim=-1,
    )
