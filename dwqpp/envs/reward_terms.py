"""The reward as a registry of term functions over one step's readouts, with one source of weights.

Each entry of :data:`REWARD_TERMS` maps a :class:`RewardInputs` (what a step exposes) and the
:class:`~dwqpp.envs.rewards.RewardCfg` (the terms' settings) to a [N] value, by one of the pure functions of
:mod:`dwqpp.envs.rewards`. :class:`RewardTerms` holds the weights: ``RewardCfg``'s, x dt (docs/reference.md,
"Reward table"), the only place they are defined; the reward curriculum (DreamWaQ++ Eq. 15) reschedules the style
terms through :meth:`RewardTerms.set_weights`. r_t = Σ_k w_k dt f_k(x_t); a term whose weight is 0 is not computed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import torch
from torch import Tensor

from dwqpp.envs import rewards as R
from dwqpp.envs.observations import all_finite
from dwqpp.envs.rotations import heading_xy as _heading_xy


@dataclass(eq=False)
class RewardInputs:
    """One control step's readouts for the reward terms; every tensor [N, ...] on the env's device."""

    commands: Tensor             # [N, 3] (v_x, v_y, omega_z) commanded
    v: Tensor                    # [N, 3] body-frame linear velocity
    omega: Tensor                # [N, 3] body-frame angular velocity
    g: Tensor                    # [N, 3] body-frame gravity direction
    qd: Tensor                   # [N, A] joint velocities
    last_qd: Tensor              # [N, A] joint velocities one control step before
    tau: Tensor                  # [N, A] actuator torques
    qpos: Tensor                 # [N, nq] generalized positions
    feet: Tensor                 # [N, 4, 3] world foot positions
    foot_vel: Tensor             # [N, 4, 3] world foot velocities (finite difference over the control step)
    actions: Tensor              # [N, A] a_t (clamped)
    last_actions: Tensor         # [N, A] a_{t-1}
    last_actions2: Tensor        # [N, A] a_{t-2}
    contact: Tensor              # [N, 4] bool, foot touching the terrain (its touch sensor)
    calf: Tensor                 # [N, 4] bool, calf touching the terrain
    thigh: Tensor                # [N, 4] bool, thigh touching the terrain
    air_time: Tensor             # [N, 4] [s] since each foot left the ground
    air_time_at_touchdown: Tensor  # [N, 4] air time read at touchdowns (R.foot_touchdowns)
    first_contact: Tensor        # [N, 4] bool, touchdown this step
    terrain_height: Callable[[Tensor], Tensor]   # world xy [..., 2] -> exact terrain height [...]
    dt: float                    # control step [s]
    nominal_height: float        # the robot's nominal base height [m]

    @cached_property
    def qdd(self) -> Tensor:
        """[N, A] joint accelerations (finite difference)."""
        return (self.qd - self.last_qd) / self.dt

    @cached_property
    def base_height(self) -> Tensor:
        """[N] base height above the terrain under the base."""
        return self.qpos[:, 2] - self.terrain_height(self.qpos[:, :2])

    @cached_property
    def moving(self) -> Tensor:
        """[N] bool, commanded to walk (||v^cmd_xy|| > 0.1 m/s)."""
        return self.commands[:, :2].norm(dim=-1) > 0.1

    @cached_property
    def heading_xy(self) -> Tensor:
        """[N, 2] unit vector of the base's heading on the ground plane."""
        return _heading_xy(self.qpos[:, 3:7])

    def foot_height(self, lookahead: float) -> Tensor:
        """[N, 4] foot heights for the clearance term (R.foot_clearance_height)."""
        return R.foot_clearance_height(self.feet, self.foot_vel[..., :2], self.terrain_height, lookahead)


RewardTerm = Callable[[RewardInputs, R.RewardCfg], Tensor]

REWARD_TERMS: dict[str, RewardTerm] = {
    "lin_vel_tracking": lambda x, c: R.reward_lin_vel_tracking(x.commands[:, :2], x.v[:, :2]),
    "ang_vel_tracking": lambda x, c: R.reward_ang_vel_tracking(x.commands[:, 2], x.omega[:, 2]),
    "lin_vel_z": lambda x, c: R.cost_lin_vel_z(x.v[:, 2]),
    "ang_vel_xy": lambda x, c: R.cost_ang_vel_xy(x.omega[:, :2]),
    "orientation": lambda x, c: R.cost_orientation(x.g[:, :2]),
    "joint_acc": lambda x, c: R.cost_joint_acc(x.qdd),
    "joint_power": lambda x, c: R.cost_joint_power(x.tau, x.qd),
    "body_height": lambda x, c: R.cost_body_height(x.base_height, x.nominal_height),
    "foot_clearance": lambda x, c: R.cost_foot_clearance(x.foot_height(c.foot_clearance_lookahead),
                                                         x.foot_vel[..., :2], c.foot_clearance_target,
                                                         c.foot_clearance_speed_cap),
    "action_rate": lambda x, c: R.cost_action_rate(x.actions, x.last_actions),
    "smoothness": lambda x, c: R.cost_smoothness(x.actions, x.last_actions, x.last_actions2),
    "power_distribution": lambda x, c: R.cost_power_distribution(x.tau, x.qd),
    "collision": lambda x, c: R.cost_collision((x.calf.sum(-1) + x.thigh.sum(-1)).float()),
    "feet_air_time": lambda x, c: R.reward_feet_air_time(x.air_time_at_touchdown, x.first_contact, x.moving),
    "feet_air_excess": lambda x, c: R.cost_feet_air_excess(x.air_time, x.moving, c.feet_air_limit),
    "feet_stub": lambda x, c: R.cost_feet_stub(R.feet_at_riser(x.feet, x.contact, x.heading_xy, x.terrain_height,
                                                                c.feet_stub_reach)),
    "style_joint_torque": lambda x, c: R.cost_joint_torque(x.tau),
    "style_joint_vel": lambda x, c: R.cost_joint_vel(x.qd),
    "style_joint_acc": lambda x, c: R.cost_joint_acc(x.qdd),
    "style_action_rate": lambda x, c: R.cost_action_rate(x.actions, x.last_actions),
    "style_smoothness": lambda x, c: R.cost_smoothness(x.actions, x.last_actions, x.last_actions2),
}


class RewardTerms:
    """The weighted sum of the registry's terms for N robots, and the per-term means since the last read.

    Args:
        cfg: weights and settings; every per-step weight of ``cfg`` needs an entry in ``terms``.
        dt: control step [s]; weights are scaled by it.
        num_envs, device: batch size and device of the step's tensors.
        terms: the registry (default :data:`REWARD_TERMS`); pass an extended copy to add terms.
    """

    def __init__(self, cfg: R.RewardCfg, dt: float, num_envs: int, device: torch.device,
                 terms: dict[str, RewardTerm] | None = None) -> None:
        self.cfg, self.dt, self.terms = cfg, dt, terms if terms is not None else REWARD_TERMS
        self.names = cfg.term_names
        missing = [n for n in self.names if n not in self.terms]
        if missing:
            raise ValueError(f"reward term {missing[0]!r} of RewardCfg has no function in the registry")
        self.weights = torch.tensor(cfg.weights, dtype=torch.float32, device=device) * dt   # [K], x dt
        self._zero = torch.zeros(num_envs, device=device)
        self._sums = torch.zeros(len(self.names), dtype=torch.float64, device=device)    # Σ_steps of robot means
        self._steps = 0

    def __call__(self, x: RewardInputs) -> Tensor:
        """r = Σ_k w_k dt f_k(x) [N]; the per-term means of the finite robots are accumulated for :meth:`pop_means`."""
        values = [self.terms[n](x, self.cfg) if self.weights[i] != 0 else self._zero for i, n in enumerate(self.names)]
        weighted = torch.stack(values, -1) * self.weights                          # [N, K], x dt
        reward = weighted.sum(-1)                                                  # [N]
        if all_finite(weighted):
            self._sums += weighted.mean(0).double()
        else:                                                                      # blown-up robots are reset
            ok = torch.isfinite(weighted).all(-1)
            self._sums += (weighted[ok].sum(0) / max(int(ok.sum()), 1)).double()
        self._steps += 1
        return reward

    def set_weights(self, weights: dict[str, float]) -> None:
        """Overwrite term weights (before x dt), e.g. from the Eq. 15 reward curriculum; unknown names raise."""
        for name, w in weights.items():
            if name not in self.names:
                raise KeyError(f"unknown reward term {name!r}; terms are {self.names}")
            self.weights[self.names.index(name)] = w * self.dt

    def pop_means(self) -> dict[str, float]:
        """Mean weighted (x dt) value of every term per robot-step since the last call, then reset."""
        n = self._steps
        out = {name: float(v) / n if n else float("nan") for name, v in zip(self.names, self._sums, strict=True)}
        self._sums.zero_()
        self._steps = 0
        return out
