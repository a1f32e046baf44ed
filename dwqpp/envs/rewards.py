"""Reward terms (DreamWaQ rewards, docs/reference.md, "Reward table"), each a pure function returning [N] >= 0.

``reward_*`` terms are >= 0 with positive weights, ``cost_*`` terms are >= 0 with negative weights; the weight
carries the sign. The env multiplies every weight by the policy dt (legged_gym convention, docs/reference.md,
"Reward table"). The five style terms of the reward curriculum (DreamWaQ++ Eq. 15, Table: initial weights) are
separate terms whose weights a scheduler anneals once per iteration through :meth:`QuadrupedEnv.set_reward_weights`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields

import torch
from torch import Tensor


def reward_lin_vel_tracking(cmd_xy: Tensor, v_xy: Tensor) -> Tensor:
    """exp(-4 ||v^cmd_xy - v_xy||^2). [N, 2] x2 -> [N]."""
    return torch.exp(-4.0 * (cmd_xy - v_xy).pow(2).sum(-1))


def reward_ang_vel_tracking(cmd_yaw: Tensor, omega_z: Tensor) -> Tensor:
    """exp(-4 (omega^cmd_z - omega_z)^2). [N] x2 -> [N]."""
    return torch.exp(-4.0 * (cmd_yaw - omega_z).pow(2))


def cost_lin_vel_z(v_z: Tensor) -> Tensor:
    """v_z^2 [(m/s)^2]. [N] -> [N]."""
    return v_z.pow(2)


def cost_ang_vel_xy(omega_xy: Tensor) -> Tensor:
    """||omega_xy||^2. [N, 2] -> [N]."""
    return omega_xy.pow(2).sum(-1)


def cost_orientation(gravity_xy: Tensor) -> Tensor:
    """||g_xy||^2 of the body-frame gravity direction. [N, 2] -> [N]."""
    return gravity_xy.pow(2).sum(-1)


def cost_joint_acc(qdd: Tensor) -> Tensor:
    """||qdd||^2 [(rad/s^2)^2]. [N, A] -> [N]."""
    return qdd.pow(2).sum(-1)


def cost_joint_power(tau: Tensor, qd: Tensor) -> Tensor:
    """sum_j |tau_j| |qd_j| [W]. [N, A] x2 -> [N]."""
    return (tau.abs() * qd.abs()).sum(-1)


def cost_body_height(height: Tensor, target: float) -> Tensor:
    """(h_des - h)^2, h = base height above the terrain under the base [m]. [N] -> [N]."""
    return (target - height).pow(2)


def cost_foot_clearance(foot_height: Tensor, foot_vel_xy: Tensor, target: float, speed_cap: float = 0.0) -> Tensor:
    """sum_f (p^des_z - p_z,f)^2 * ||v_xy,f||, foot heights above the terrain. [N, 4], [N, 4, 2] -> [N].

    ``speed_cap`` > 0 [m/s] replaces ||v_xy,f|| by min(||v_xy,f||, speed_cap) (not in DreamWaQ): a swinging foot then
    pays the same per step whatever its speed above the cap, so walking faster stops costing clearance in proportion
    (with the proportional term and a large weight, slowing down on stairs pays); RewardCfg.foot_clearance_speed_cap.
    """
    speed = foot_vel_xy.norm(dim=-1)                                                   # [N, 4]
    if speed_cap > 0.0:
        speed = speed.clamp(max=speed_cap)
    return ((target - foot_height).pow(2) * speed).sum(-1)


def lookahead_points(foot_xy: Tensor, foot_vel_xy: Tensor, distance: float, min_speed: float = 0.05) -> Tensor:
    """p_xy + distance * v_xy / ||v_xy|| for feet moving faster than ``min_speed`` [m/s], else p_xy.

    The foot-clearance height can be taken against max(terrain under the foot, terrain at this point), so a foot
    swinging low towards a stair riser pays for the riser's top before it hits it (``foot_clearance_lookahead``;
    not in DreamWaQ, whose term measures against the terrain under the foot only). [N, F, 2] x2 -> [N, F, 2].
    """
    speed = foot_vel_xy.norm(dim=-1, keepdim=True)                                     # [N, F, 1]
    step = foot_vel_xy * (distance / speed.clamp(min=min_speed))                       # [N, F, 2]
    return torch.where(speed > min_speed, foot_xy + step, foot_xy)


def foot_clearance_height(feet: Tensor, foot_vel_xy: Tensor, height: Callable[[Tensor], Tensor],
                          lookahead: float = 0.0) -> Tensor:
    """Foot height for :func:`cost_foot_clearance`: p_z - terrain(p_xy), or with ``lookahead`` > 0
    p_z - max(terrain(p_xy), terrain(:func:`lookahead_points`)). feet [N, F, 3], foot_vel_xy [N, F, 2],
    ``height`` maps xy [..., 2] -> [...] (the env's exact terrain height) -> [N, F]."""
    h = feet[..., 2] - height(feet[..., :2])                                           # [N, F]
    if lookahead > 0.0:
        h = torch.minimum(h, feet[..., 2] - height(lookahead_points(feet[..., :2], foot_vel_xy, lookahead)))
    return h


def cost_action_rate(a: Tensor, a_prev: Tensor) -> Tensor:
    """||a_t - a_{t-1}||^2. [N, A] x2 -> [N]."""
    return (a - a_prev).pow(2).sum(-1)


def cost_smoothness(a: Tensor, a_prev: Tensor, a_prev2: Tensor) -> Tensor:
    """||a_t - 2 a_{t-1} + a_{t-2}||^2. [N, A] x3 -> [N]."""
    return (a - 2 * a_prev + a_prev2).pow(2).sum(-1)


def cost_power_distribution(tau: Tensor, qd: Tensor) -> Tensor:
    """Var_j(tau_j * qd_j) over the 12 joints. [N, A] x2 -> [N]."""
    return (tau * qd).var(dim=-1, unbiased=False)


def cost_joint_torque(tau: Tensor) -> Tensor:
    """||tau||^2 [(N*m)^2]. [N, A] -> [N]."""
    return tau.pow(2).sum(-1)


def cost_joint_vel(qd: Tensor) -> Tensor:
    """||qd||^2. [N, A] -> [N]."""
    return qd.pow(2).sum(-1)


def foot_touchdowns(contact: Tensor, last_contact: Tensor, air_time: Tensor,
                    dt: float) -> tuple[Tensor, Tensor, Tensor]:
    """legged_gym's filtered touchdown detection: a contact that drops out for a single step is not a new step.

    contact_filt = contact | last_contact; a touchdown is contact_filt with air_time > 0 before this step.
    Returns (first_contact [N, 4] bool, air time at this step [N, 4] (read at touchdowns), the new air time).
    """
    contact_filt = contact | last_contact
    first = contact_filt & (air_time > 0)
    air = air_time + dt
    return first, air, torch.where(contact_filt, torch.zeros_like(air), air)


def reward_feet_air_time(air_time: Tensor, first_contact: Tensor, moving: Tensor, target: float = 0.5) -> Tensor:
    """sum_f (t_air,f - target) at each touchdown, only while commanded to move (legged_gym). [N, 4] x2, [N] -> [N].

    Not in DreamWaQ's table: it rewards stepping, which a 2-core budget needs to leave the stand-still optimum.
    Can be negative (short steps); the weight is >= 0.
    """
    return ((air_time - target) * first_contact.float()).sum(-1) * moving.float()


def cost_feet_air_excess(air_time: Tensor, moving: Tensor, limit: float) -> Tensor:
    """sum_f max(0, t_air,f - limit) while commanded to move [s]: a foot held in the air past ``limit`` pays a cost
    that grows with the hold (not in DreamWaQ). [N, 4], [N] bool -> [N].

    ``air_time`` is each foot's time since it left the ground (0 in contact). A still foot pays no clearance cost,
    so a policy that freezes on three feet with a front foot up at the clearance target loses only tracking reward,
    which a local change of action cannot recover; this cost falls with any action that brings the foot down
    earlier (RewardCfg.feet_air_excess, feet_air_limit). Measured (docs/experiments.md): at -1.0
    with a 0.5 s limit it moved the freeze (feet down, base just past the riser) rather than removing it.
    """
    return (air_time - limit).clamp(min=0.0).sum(-1) * moving.float()


def cost_collision(count: Tensor) -> Tensor:
    """Number of thigh and calf geoms touching the terrain. [N] -> [N]."""
    return count


RISER_REACH = 0.04    # [m] ahead of a foot's centre where feet_at_riser looks (RewardCfg's and the evaluation's)


def feet_at_riser(feet: Tensor, contact: Tensor, heading: Tensor, height: Callable[[Tensor], Tensor],
                  reach: float = RISER_REACH) -> Tensor:
    """Feet touching the terrain with the terrain ``reach`` ahead of them, along the base's heading, above their
    centre: a toe at a riser taller than the foot's radius. feet [N, F, 3] (foot centres), contact [N, F] bool,
    heading [N, 2] unit vectors (``dwqpp.envs.rotations.heading_xy``), ``height`` maps xy [..., 2] -> [...] (the
    env's exact terrain height) -> [N, F] bool.

    How a stalled robot stands on a flight it cannot climb (docs/experiments.md, "Where are the feet of a stalled
    robot?"): a toe pressed against the next riser, which a foot placed mid-tread does not touch. The test also
    holds for a swinging toe that touches a riser and, on the steepest patches of the roughest terrain, for a foot
    below a bump more than its radius higher within the reach.
    """
    ahead = feet[..., :2] + reach * heading[:, None, :]                                # [N, F, 2]
    return contact & (height(ahead) > feet[..., 2])


def cost_feet_stub(at_riser: Tensor) -> Tensor:
    """Number of feet touching the terrain at a riser (:func:`feet_at_riser`; not in DreamWaQ; legged_gym's
    feet_stumble, one flag per robot from the contact forces, here a count of feet from the terrain). [N, F] bool ->
    [N]."""
    return at_riser.sum(-1).float()


_SETTINGS = ("foot_clearance_target", "foot_clearance_lookahead", "foot_clearance_speed_cap",
             "feet_air_limit", "feet_stub_reach", "only_positive")                  # RewardCfg fields, not weights


@dataclass(frozen=True, kw_only=True)
class RewardCfg:
    """Weights before the x dt scaling. Zero disables a term (it is then not computed)."""

    lin_vel_tracking: float = 1.0
    ang_vel_tracking: float = 0.5
    lin_vel_z: float = -2.0
    ang_vel_xy: float = -0.05
    orientation: float = -0.2
    joint_acc: float = -2.5e-7
    joint_power: float = -2e-5
    body_height: float = -1.0
    foot_clearance: float = -0.01
    action_rate: float = -0.01
    smoothness: float = -0.01
    power_distribution: float = -1e-6
    collision: float = 0.0                       # not in DreamWaQ's table; available for experiments
    # once, on a fall (not on a time-out), x dt; not in DreamWaQ's table: with unclipped totals below 0 it keeps falling
    # from paying
    termination: float = 0.0
    feet_air_time: float = 0.0                   # legged_gym's stepping reward, not in DreamWaQ's table
    feet_air_excess: float = 0.0                 # cost_feet_air_excess: a foot held up too long (not in DreamWaQ)
    feet_stub: float = 0.0                       # cost_feet_stub: a toe touching a riser (not in DreamWaQ)
    # reward curriculum (Eq. 15): initial weights w_0 of the annealed style terms (paper Table: initial weight)
    style_joint_torque: float = -5e-6
    style_joint_vel: float = -6e-6
    style_joint_acc: float = -7.5e-8
    style_action_rate: float = -1.5e-5
    style_smoothness: float = -1.5e-5
    foot_clearance_target: float = 0.12          # p^des_z [m]
    # > 0: clearance measured against the higher of the terrain under a moving foot and this far ahead of it along its
    # velocity [m] (lookahead_points; 0 = DreamWaQ's term)
    foot_clearance_lookahead: float = 0.0
    # > 0: the clearance cost's foot-speed factor is capped here [m/s] (0 = DreamWaQ's, proportional to the speed)
    foot_clearance_speed_cap: float = 0.0
    feet_air_limit: float = 0.5                  # [s] air time past which feet_air_excess charges
    feet_stub_reach: float = RISER_REACH         # [m] ahead of a foot's centre where feet_stub looks for a riser
    # clip the total at 0 (legged_gym default): with negative totals and terminations, falling early would pay
    only_positive: bool = True

    def __post_init__(self) -> None:
        positive = ("lin_vel_tracking", "ang_vel_tracking", "feet_air_time")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in positive and v < 0:
                raise ValueError(f"{f.name} is a reward_* term: its weight must be >= 0, got {v}")
            if f.name not in positive and f.name not in _SETTINGS and v > 0:
                raise ValueError(f"{f.name} is a cost_* term: its weight must be <= 0, got {v}")
        if not (0.0 < self.foot_clearance_target <= 0.5):
            raise ValueError(f"foot_clearance_target must be in (0, 0.5] m, got {self.foot_clearance_target}")
        if not (0.0 <= self.foot_clearance_lookahead <= 0.5):
            raise ValueError(f"foot_clearance_lookahead must be in [0, 0.5] m (0 = off), "
                             f"got {self.foot_clearance_lookahead}")
        if not (0.0 <= self.foot_clearance_speed_cap <= 5.0):
            raise ValueError(f"foot_clearance_speed_cap must be in [0, 5] m/s (0 = off), "
                             f"got {self.foot_clearance_speed_cap}")
        if not (0.0 < self.feet_air_limit <= 5.0):
            raise ValueError(f"feet_air_limit must be in (0, 5] s, got {self.feet_air_limit}")
        if not (0.0 < self.feet_stub_reach <= 0.2):
            raise ValueError(f"feet_stub_reach must be in (0, 0.2] m, got {self.feet_stub_reach}")

    @property
    def term_names(self) -> tuple[str, ...]:
        """Per-step terms in weight order (``termination`` is paid once by the env after a fall, not per step)."""
        return tuple(f.name for f in fields(self) if f.name not in (*_SETTINGS, "termination"))

    @property
    def weights(self) -> tuple[float, ...]:
        return tuple(getattr(self, n) for n in self.term_names)
