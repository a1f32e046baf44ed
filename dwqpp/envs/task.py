"""Velocity tracking on procedural terrain (DreamWaQ++ Sec. 4) as a task over :class:`QuadrupedPhysics`.

:class:`LocomotionTask` is dm_control's ``Task``: it owns every robot's episode state (commands, actions, the
terrain level, the sensor's scan clock) and turns physics readouts into rewards (reward_terms.py), terminations,
resets, the terrain curriculum, pushes and command resampling. The observations are built from the same state by
:func:`dwqpp.envs.observe.observe`. Random draws come from one CPU generator, in a fixed order.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from dwqpp.envs import rewards as R
from dwqpp.envs.commands import sample_commands
from dwqpp.envs.config import INFO_KEYS, QuadrupedCfg
from dwqpp.envs.observations import all_finite, base_state
from dwqpp.envs.physics import QuadrupedPhysics
from dwqpp.envs.randomization import sample_physics
from dwqpp.envs.reward_terms import RewardInputs, RewardTerms
from dwqpp.envs.rotations import quat_from_euler
from dwqpp.envs.terrain_curriculum import assign_columns, update_levels


class LocomotionTask:
    """Per-robot episode state and the step / reset logic of N robots; tensors on ``physics.device``.

    Args:
        cfg: the task.
        physics: the simulations the task reads and resets.
        generator: the CPU generator of every random draw (commands, randomization, spawn, curriculum).
    """

    def __init__(self, cfg: QuadrupedCfg, physics: QuadrupedPhysics, generator: torch.Generator) -> None:
        self.cfg, self.physics, self.gen = cfg, physics, generator
        self.dt = cfg.physics.control_dt
        N, A, P, dev, g = cfg.num_envs, cfg.robot.num_joints, cfg.sensor.num_points, physics.device, generator
        self.rewards = RewardTerms(cfg.rewards, self.dt, N, dev)

        def z(*shape: int, dtype: torch.dtype = torch.float32) -> Tensor:
            return torch.zeros(*shape, dtype=dtype, device=dev)

        self.actions = z(N, A)
        self.last_actions = z(N, A)
        self.last_actions2 = z(N, A)
        self.last_qd = z(N, A)
        self.commands = z(N, 3)
        self.physics_params = sample_physics(N, cfg.randomization, generator=g).to(dev)
        self.episode_step = z(N, dtype=torch.long)
        self.episode_start = z(N, dtype=torch.long)                # step an episode began at (staggered first ones)
        self.push = z(N, 3)
        self.push_age = z(N, dtype=torch.long)
        self.levels = torch.randint(0, cfg.max_init_level + 1, (N,), generator=g).to(dev)
        self.cols = assign_columns(N, physics.terrain.tile_origins.shape[1], dev)           # [N]
        self.start_xy = z(N, 2)
        self.prev_foot = z(N, 4, 3)
        self.air_time = z(N, 4)                                    # [s] since each foot left the ground
        self.last_contact = z(N, 4, dtype=torch.bool)
        self.prev_calf = z(N, 4, dtype=torch.bool)
        self.prev_thigh = z(N, 4, dtype=torch.bool)
        self.points = z(N, P, 3)                                   # the last scan, body frame at scan time
        self.points_mask = z(N, P, dtype=torch.bool)
        self.scan_age = z(N, dtype=torch.long)                     # control steps since the last scan
        self.scan_time = z(N)
        self.scan_phase = torch.randint(0, cfg.sensor.period_steps, (N,), generator=g).to(dev)
        self.scan_count = z(N, dtype=torch.long)
        self.info = {k: z(N) for k in INFO_KEYS}
        self.first_reset = True

    # ------------------------------------------------------------------------------------------------ reset
    def reset(self, ids: Tensor) -> None:
        """New episodes for robots ``ids`` [n]: terrain level (curriculum), spawn, physics draw, command, scan."""
        n, g, cfg, dev, ph = ids.numel(), self.gen, self.cfg, self.physics.device, self.physics
        qpos = ph.sim.qpos()
        if cfg.curriculum and not self.first_reset:
            dist = (qpos[ids, :2] - self.start_xy[ids]).norm(dim=-1)
            # the distance asked for is over the time the episode was allotted: the first episodes after a
            # (re)start begin at a random step (staggered time-outs), so they are shorter than episode_length_s
            allotted_s = (cfg.max_episode_steps - self.episode_start[ids]).float() * self.dt    # [n]
            cmd_dist = self.commands[ids, :2].norm(dim=-1) * allotted_s
            self.levels[ids] = update_levels(self.levels[ids], dist, cmd_dist, ph.terrain.tile_size,
                                             ph.terrain.tile_origins.shape[0], generator=g)
        origin = ph.tile_origins[self.levels[ids], self.cols[ids]]                         # [n, 3]
        xy = origin[:, :2] + (torch.rand(n, 2, generator=g).to(dev) * 2 - 1) * cfg.spawn_xy
        if cfg.spawn_line > 0 and cfg.num_envs > 1:
            xy[:, 1] += (ids.float() / (cfg.num_envs - 1) * 2 - 1) * cfg.spawn_line
        yaw = (torch.rand(n, generator=g).to(dev) * 2 - 1) * cfg.spawn_yaw
        new_qpos = torch.zeros(n, qpos.shape[1], device=dev)
        new_qpos[:, :2] = xy
        new_qpos[:, 2] = ph.terrain_height(xy) + cfg.robot.spawn_height
        zero = torch.zeros(n, device=dev)
        new_qpos[:, 3:7] = quat_from_euler(zero, zero, yaw)
        new_qpos[:, ph.jq] = ph.q0
        if cfg.spawn_joint_noise > 0:                                  # drawn only when asked: seeds keep their streams
            new_qpos[:, ph.jq] += cfg.spawn_joint_noise * torch.randn(n, ph.q0.shape[-1], generator=g).to(dev)
        self.physics_params[ids] = sample_physics(n, cfg.randomization, generator=g).to(dev)
        ph.sim.set_physics(ids, self.physics_params[ids])
        ph.sim.reset(ids, new_qpos, torch.zeros(n, ph.model.nv, device=dev))
        self._refresh_boxes(ids, xy)
        self.commands[ids] = sample_commands(n, cfg.commands, generator=g).to(dev)
        for buf in (self.actions, self.last_actions, self.last_actions2, self.last_qd, self.push):
            buf[ids] = 0.0
        self.push_age[ids] = 0
        if self.first_reset:   # spread time-outs over the episode (legged_gym)
            self.episode_step[ids] = torch.randint(0, cfg.max_episode_steps, (n,), generator=g).to(dev)
        else:
            self.episode_step[ids] = 0
        self.episode_start[ids] = self.episode_step[ids]
        self.start_xy[ids] = xy
        self.prev_foot[ids] = ph.feet()[ids]
        self.prev_calf[ids] = False
        self.air_time[ids] = 0.0
        self.last_contact[ids] = False
        self.prev_thigh[ids] = False
        for k in ("calf_collisions", "thigh_collisions", "distance"):
            self.info[k][ids] = 0.0
        if cfg.camera:
            self.scan_phase[ids] = (torch.randint(0, cfg.sensor.period_steps, (n,), generator=g).to(dev)
                                    if self.first_reset else (-self.episode_step[ids]) % cfg.sensor.period_steps)
            self.scan(ids)
        self.first_reset = False

    def teleport(self, ids: Tensor, qpos: Tensor, qvel: Tensor | None = None) -> None:
        """Put robots ``ids`` in state qpos [n, nq], qvel [n, nv] now, with their terrain boxes (tests, evaluation)."""
        qvel = torch.zeros(ids.numel(), self.physics.model.nv, device=self.physics.device) if qvel is None else qvel
        self.physics.sim.reset(ids, qpos, qvel)
        self._refresh_boxes(ids, qpos[:, :2])

    def pin_tiles(self, levels: Tensor, cols: Tensor) -> None:
        """Spawn every robot's next episodes on the grid tile (levels [N], cols [N]), each from its first step (no
        staggered start), for probes of one tile kind and level; with ``cfg.curriculum`` off the levels stay."""
        if levels.shape != self.levels.shape or cols.shape != self.cols.shape:
            raise ValueError(f"levels and cols must have shape {tuple(self.levels.shape)}, got "
                             f"{tuple(levels.shape)} and {tuple(cols.shape)}")
        self.levels[:], self.cols[:] = levels, cols
        self.first_reset = False

    def _refresh_boxes(self, ids: Tensor, xy: Tensor) -> None:
        overflow = self.physics.refresh_boxes(ids, xy)
        if overflow is not None:
            self.info["box_overflow"][ids] = torch.maximum(self.info["box_overflow"][ids], overflow)

    def scan(self, ids: Tensor) -> None:
        """A fresh scan for robots ``ids``: points and mask in the body frame, age 0, the scan time."""
        if ids.numel() == 0:
            return
        self.points[ids], self.points_mask[ids] = self.physics.scan(ids, self.scan_count[ids])
        self.scan_age[ids] = 0
        self.scan_time[ids] = self.episode_step[ids].float() * self.dt
        self.scan_count[ids] += 1

    # ------------------------------------------------------------------------------------------------ step
    def before_step(self, a: Tensor) -> tuple[Tensor, Tensor]:
        """The policy's action [N, A] -> (joint targets [N, A], robots whose action was non-finite [N]).

        A non-finite action becomes 0 and its robot is reset after the step; actions are clamped at
        ``cfg.action_clip``; the robots that walked off their terrain boxes get the boxes around them.
        """
        cfg = self.cfg
        if all_finite(a):
            bad_action = torch.zeros(cfg.num_envs, dtype=torch.bool, device=self.physics.device)
        else:
            bad_action = ~torch.isfinite(a).all(-1)
            a = torch.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)
        if cfg.action_clip > 0:
            self.info["action_clipped"] = (a.abs() > cfg.action_clip).float().mean(-1)   # [N] share of joints
            a = a.clamp(-cfg.action_clip, cfg.action_clip)
        self.last_actions2.copy_(self.last_actions)
        self.last_actions.copy_(self.actions)
        self.actions.copy_(a)
        if cfg.box_slots is not None:                       # the boxes around where each robot starts this step
            moved = self.physics.moved_from_boxes()
            if moved.numel():
                self._refresh_boxes(moved, self.physics.sim.qpos()[moved, :2])
        return self.physics.q0 + cfg.robot.action_scale * a, bad_action

    def after_step(self, qpos: Tensor, qvel: Tensor, blown: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Reward [N], terminated [N], truncated [N] of the step that ended in qpos [N, nq], qvel [N, nv]; then
        commands, pushes and scans for the next one. ``blown``: robots whose physics (or action) went non-finite."""
        cfg, ph = self.cfg, self.physics
        self.episode_step += 1
        v, omega, g, _ = base_state(qpos, qvel)
        qd = qvel[:, ph.jv]
        contact, calf, thigh, trunk = ph.contacts()
        feet = ph.feet()                                                             # [N, 4, 3]
        foot_vel = (feet - self.prev_foot) / self.dt
        first, at_touchdown, self.air_time = R.foot_touchdowns(contact, self.last_contact, self.air_time, self.dt)
        self.last_contact = contact
        self.prev_foot = feet
        reward = self.rewards(RewardInputs(
            commands=self.commands, v=v, omega=omega, g=g, qd=qd, last_qd=self.last_qd, tau=ph.sim.actuator_force(),
            qpos=qpos, feet=feet, foot_vel=foot_vel, actions=self.actions, last_actions=self.last_actions,
            last_actions2=self.last_actions2, contact=contact, calf=calf, thigh=thigh, air_time=self.air_time,
            air_time_at_touchdown=at_touchdown, first_contact=first, terrain_height=ph.terrain_height, dt=self.dt,
            nominal_height=cfg.robot.nominal_height))
        if cfg.rewards.only_positive:
            reward = reward.clamp(min=0.0)
        self.last_qd = qd

        # counters for evaluation
        self.info["calf_collisions"] += (calf & ~self.prev_calf).sum(-1).float()
        self.info["thigh_collisions"] += (thigh & ~self.prev_thigh).sum(-1).float()
        self.prev_calf, self.prev_thigh = calf, thigh
        self.info["distance"] = (qpos[:, :2] - self.start_xy).norm(dim=-1)
        self.info["terrain_level"] = self.levels.float()

        if not all_finite(qpos, qvel, reward):
            blown = blown | ~(torch.isfinite(qpos).all(-1) & torch.isfinite(qvel).all(-1) & torch.isfinite(reward))
        self.info["nonfinite_resets"] += blown.float()
        reward = torch.where(blown, torch.zeros_like(reward), reward)
        terminated = trunk | (g[:, 2] > -np.cos(cfg.max_tilt)) | blown
        if cfg.rewards.termination != 0.0:
            fell = terminated & ~blown
            reward = reward + (cfg.rewards.termination * self.dt) * fell.float()
        truncated = (self.episode_step >= cfg.max_episode_steps) & ~terminated

        self._resample_and_push(qvel)
        if cfg.camera:
            self.scan_age += 1
            due = ((self.episode_step + self.scan_phase) % cfg.sensor.period_steps == 0) & ~blown
            self.scan(due.nonzero().squeeze(-1))
        return reward, terminated, truncated

    def _resample_and_push(self, qvel: Tensor) -> None:
        cfg, g, dev = self.cfg, self.gen, self.physics.device
        every = round(cfg.commands.resample_s / self.dt)
        ids = (self.episode_step % every == 0).nonzero().squeeze(-1)
        if ids.numel():
            self.commands[ids] = sample_commands(ids.numel(), cfg.commands, generator=g).to(dev)
        self.push_age += 1
        self.push[self.push_age > round(1.0 / self.dt)] = 0.0                     # the push stays visible for 1 s
        rnd = cfg.randomization
        if rnd.enabled and rnd.push_vel > 0:
            every_p = round(rnd.push_interval_s / self.dt)
            ids = (self.episode_step % every_p == 0).nonzero().squeeze(-1)
            if ids.numel():
                dv = torch.zeros(ids.numel(), 3, device=dev)
                dv[:, :2] = (torch.rand(ids.numel(), 2, generator=g).to(dev) * 2 - 1) * rnd.push_vel
                qv = qvel[ids].clone()
                qv[:, :2] += dv[:, :2]
                self.physics.sim.set_qvel(ids, qv)
                self.push[ids] = dv
                self.push_age[ids] = 0
