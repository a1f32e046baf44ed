"""Pure observation functions: o^p_t (45) and the critic's privileged state, from simulator readouts."""

from __future__ import annotations

import torch
from torch import Tensor

from dwqpp.envs import layout
from dwqpp.envs.rotations import rotate_inverse

GRAVITY_WORLD = (0.0, 0.0, -1.0)


def base_state(qpos: Tensor, qvel: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Body-frame linear velocity, angular velocity and gravity direction, and the base quaternion.

    MuJoCo's free joint keeps the linear velocity in the world frame and the angular velocity in the body frame.
    qpos [..., 7 + A], qvel [..., 6 + A] -> v [..., 3], omega [..., 3], g [..., 3], quat [..., 4].
    """
    quat = qpos[..., 3:7]
    v = rotate_inverse(quat, qvel[..., 0:3])
    g = rotate_inverse(quat, torch.tensor(GRAVITY_WORLD, dtype=v.dtype, device=v.device).expand_as(v))
    return v, qvel[..., 3:6], g, quat


def proprio_obs(omega: Tensor, gravity: Tensor, command: Tensor, q_rel: Tensor, qd: Tensor,
                last_action: Tensor) -> Tensor:
    """o^p = [omega, g, c, q - q_default, qd, a_{t-1}], scaled as in ``layout``. [..., 45]."""
    scale_c = torch.tensor(layout.COMMAND_SCALE, dtype=command.dtype, device=command.device)
    return torch.cat(
        (
            omega * layout.ANG_VEL_SCALE,
            gravity,
            command * scale_c,
            q_rel * layout.JOINT_POS_SCALE,
            qd * layout.JOINT_VEL_SCALE,
            last_action,
        ),
        dim=-1,
    )


PRIVILEGED_FIELDS = (
    ("lin_vel", 3), ("ang_vel", 3), ("gravity", 3), ("command", 3), ("joint_pos", 12), ("joint_vel", 12),
    ("last_action", 12), ("push", 3), ("foot_pos", 12), ("foot_contact", 4), ("physics", 8),
)
PRIVILEGED_DIM = sum(n for _, n in PRIVILEGED_FIELDS)


def privileged_obs(v: Tensor, omega: Tensor, gravity: Tensor, command: Tensor, q_rel: Tensor, qd: Tensor,
                   last_action: Tensor, push: Tensor, foot_pos_b: Tensor, foot_contact: Tensor,
                   physics: Tensor) -> Tensor:
    """Critic state (DreamWaQ++ Sec. Privileged States), layout ``PRIVILEGED_FIELDS``. Returns [N, 75].

    physics = (payload, Kp factor, Kd factor, motor strength, CoM shift xyz, friction), centred near 0.
    """
    kw = {"dtype": physics.dtype, "device": physics.device}
    centre = torch.tensor([0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.7], **kw)
    scale = torch.tensor([1.0, 10.0, 10.0, 10.0, 20.0, 20.0, 20.0, 2.0], **kw)
    return torch.cat(
        (
            v * layout.LIN_VEL_SCALE,
            omega * layout.ANG_VEL_SCALE,
            gravity,
            command * torch.tensor(layout.COMMAND_SCALE, dtype=command.dtype, device=command.device),
            q_rel,
            qd * layout.JOINT_VEL_SCALE,
            last_action,
            push,
            foot_pos_b.flatten(1),
            foot_contact.to(v.dtype),
            (physics - centre) * scale,
        ),
        dim=-1,
    )


def all_finite(*xs: Tensor) -> bool:
    """Whether every element of the float tensors xs is finite, from one sum per tensor.

    A NaN or an infinity makes its sum non-finite; a False may also be an overflow of finite values, so callers
    re-check element-wise when this is False. Much cheaper than ``torch.isfinite(x).all()`` on large tensors.
    """
    return bool(torch.isfinite(torch.stack([x.sum() for x in xs]).sum()))
