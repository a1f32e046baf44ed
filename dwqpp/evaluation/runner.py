"""Run a policy on a scenario with N robots and reduce the records to the paper's metrics."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs import TransformedEnv

from dwqpp import keys
from dwqpp.envs import layout
from dwqpp.envs import rewards as R
from dwqpp.envs.commands import CommandCfg
from dwqpp.envs.quadruped import QuadrupedEnv
from dwqpp.envs.randomization import RandomizationCfg
from dwqpp.envs.rotations import heading_xy, yaw_of
from dwqpp.envs.sensors import SensorCfg
from dwqpp.envs.terrain import TerrainCfg, single_tile_terrain
from dwqpp.evaluation import metrics as M
from dwqpp.evaluation.scenarios import Scenario, protocol_starts
from dwqpp.training.build import make_agent, make_env, quadruped
from dwqpp.training.config import TrainCfg
from dwqpp.training.seeding import generator
from dwqpp.transforms.base import set_evaluation
from dwqpp.transforms.failures import ExteroFailure, FailureCfg

Policy = Callable[[TensorDictBase], TensorDictBase]

# The physics a scenario runs under. "randomized": the training ranges of env.randomization (payload, PD gains, motor
# strength, CoM, friction 0.2-1.25), drawn per robot at reset, without the random pushes; "nominal": the model's own
# values (no payload, nominal gains, no CoM shift, friction 1).
PHYSICS = ("randomized", "nominal")


def checkpoint_policy(cfg: TrainCfg, model_state: dict) -> Policy:
    """The deterministic policy of a checkpoint (latent means, v = v_hat, action = mean), writing its latents."""
    agent = make_agent(cfg, seed=cfg.seed)
    agent.loss.load_state_dict(model_state)
    agent.noise.deterministic = True

    @torch.no_grad()
    def act(td: TensorDictBase) -> TensorDictBase:
        td = agent.rollout_policy(td)
        td["action"] = td[keys.LOC]
        return td

    act.agent = agent                                   # type: ignore[attr-defined]  # the latent analysis hooks it
    return act


def protocol_randomization(r: RandomizationCfg, physics: str) -> RandomizationCfg:
    """The training's randomization ``r`` under the protocol's ``physics`` (:data:`PHYSICS`): no pushes either way."""
    if physics not in PHYSICS:
        raise ValueError(f"physics must be one of {PHYSICS}, got {physics!r}")
    return dataclasses.replace(r, push_vel=0.0, enabled=physics == "randomized")


def forward_command(vx: float) -> CommandCfg:
    """Every robot commanded (vx, 0, 0) for the whole episode (never resampled)."""
    return CommandCfg(lin_vel_x=(vx, vx), lin_vel_y=(0.0, 0.0), yaw_rate=(0.0, 0.0), min_norm=0.0, resample_s=1e6)


def scenario_env(cfg: TrainCfg, sc: Scenario, num_robots: int, seed: int,
                 physics: str = "randomized", *, start_yaw: float = 0.0,
                 start_joint_noise: float = 0.0) -> TransformedEnv:
    """The training env rebuilt on the scenario's tile, in evaluation mode, commands fixed to (vx, 0, 0), under
    ``physics`` (:data:`PHYSICS`).

    The robots start on a line across the tile, headings ~ U(-``start_yaw``, ``start_yaw``) [rad], joints at the
    default pose + N(0, ``start_joint_noise``^2) [rad]: by default all at heading +x in the default pose; the
    protocol's spread is ``scenarios.START_YAW``, ``scenarios.START_JOINT_NOISE`` (:func:`run_scenario`)."""
    cmd, randomization = forward_command(sc.vx), protocol_randomization(cfg.env.randomization, physics)
    sensor = cfg.env.sensor if sc.sensor == cfg.env.sensor.kind else _swap_sensor(cfg.env.sensor, sc.sensor)
    env_cfg = dataclasses.replace(cfg.env, num_envs=num_robots, commands=cmd, curriculum=False, max_init_level=0,
                                  episode_length_s=sc.seconds + 5.0, spawn_xy=0.0, spawn_yaw=start_yaw, sensor=sensor,
                                  spawn_line=0.4 * sc.tile_size / 2, spawn_joint_noise=start_joint_noise,
                                  randomization=randomization)
    cfg = dataclasses.replace(cfg, env=env_cfg)
    terrain = single_tile_terrain(sc.tile, cfg=TerrainCfg(num_levels=1, num_cols=1, tile_size=sc.tile_size),
                                  rng=np.random.default_rng(seed))
    extra = []
    if sc.failure != "none" and not cfg.blind:
        extra = [ExteroFailure(FailureCfg(mode=sc.failure), generator=generator(seed, "failure"))]
    env = make_env(cfg, seed=seed, terrain=terrain, extra=extra)
    set_evaluation(env)
    return env


def _swap_sensor(s: SensorCfg, kind: str) -> SensorCfg:
    """Same number of points, another pattern (zero-shot sensor swap)."""
    if kind == "spinning_lidar":
        return dataclasses.replace(s, kind=kind, vfov_deg=45.0)
    return dataclasses.replace(s, kind=kind, vfov_deg=60.0)


@torch.no_grad()
def run_scenario(cfg: TrainCfg, policy: Policy, sc: Scenario, *, num_robots: int, seed: int = 0,
                 env=None, keep_records: bool = False, physics: str = "randomized",
                 starts: dict[str, float] | None = None,
                 on_step: Callable[[QuadrupedEnv, TensorDictBase, int], None] | None = None) -> dict:
    """Simulate ``sc`` for N robots; returns per-robot metric tensors and their summary.

    With ``keep_records`` the raw [T, N, ...] records are returned too, with the latents (``z_p``, ``z_e``,
    ``z_pe`` when the policy writes them) and the feet (height above the terrain, contact) for gait analysis.
    ``on_step(base_env, td, t)`` is called at every control step after the policy acted (videos: ``video.py``).
    ``starts``: the spread of the starts (:func:`protocol_starts`; default the protocol's); an ``env`` given has its
    own, so not both.
    """
    if env is not None and starts is not None:
        raise ValueError("run_scenario: give env or starts, not both (an env's starts are its spawn settings)")
    starts = protocol_starts() if starts is None else starts
    env = env if env is not None else scenario_env(cfg, sc, num_robots, seed, physics, start_yaw=starts["yaw"],
                                                   start_joint_noise=starts["joint_noise"])
    base = quadruped(env)
    td = env.reset()                                     # robots on a line across the tile (spawn_line)
    if sc.vx_max is not None:
        base.task.commands[:, 0] = torch.linspace(sc.vx, sc.vx_max, num_robots)
        td[layout.COMMAND_KEY] = base.task.commands.clone()
    x0 = base.sim.qpos()[:, 0].clone()
    steps = round(sc.seconds / base.dt)
    rec: dict[str, list[torch.Tensor]] = {k: [] for k in ("x", "term", "cmd", "v", keys.V_HAT, "calf", "dist", "h",
                                                           keys.H_HAT, keys.Z_P, keys.Z_E, keys.Z_PE, "foot_h",
                                                           "overflow", "foot_contact", "at_riser")}
    for t in range(steps):
        hold_heading(base)
        td = policy(td)
        if on_step is not None:
            on_step(base, td, t)
        if keep_records:
            for k in (keys.Z_P, keys.Z_E, keys.Z_PE):
                if k in td.keys():
                    rec[k].append(td[k].clone())
        td = env.step(td)
        nxt = td["next"]
        feet = base.sim.site_pos()[:, base.index.foot_sites]                            # [N, 4, 3]
        contact = base.sim.sensordata()[:, base.index.sensor_foot] > 0                  # [N, 4]
        rec["at_riser"].append(R.feet_at_riser(feet, contact, heading_xy(base.sim.qpos()[:, 3:7]),
                                               base.terrain_height))                    # [N, 4], a fixed reach
        if keep_records:
            rec["foot_h"].append(feet[..., 2] - base.terrain_height(feet[..., :2]))
            rec["foot_contact"].append(contact)
        rec["x"].append(base.sim.qpos()[:, 0] - x0)
        rec["term"].append(nxt["terminated"][:, 0].clone())
        rec["cmd"].append(nxt[layout.COMMAND_KEY][:, :2].clone())
        rec["v"].append(nxt[layout.BASE_LIN_VEL].clone())
        rec[keys.V_HAT].append(td[keys.V_HAT].clone() if keys.V_HAT in td.keys()
                               else torch.full((num_robots, 3), math.nan))
        rec["calf"].append(nxt[keys.INFO, "calf_collisions"].clone())
        rec["dist"].append(nxt[keys.INFO, "distance"].clone())
        rec["overflow"].append(nxt[keys.INFO, "box_overflow"].clone())
        rec["h"].append(td[layout.HEIGHT_SCAN].clone())
        rec[keys.H_HAT].append(td[keys.H_HAT].clone() if keys.H_HAT in td.keys()
                               else torch.full_like(td[layout.HEIGHT_SCAN], math.nan))
        td = nxt
    r = {k: torch.stack(v) for k, v in rec.items() if v}               # [T, N, ...]
    out = summarize(sc, r, base.dt, feet=base.cfg.robot.foot_sites)
    if keep_records:
        out["records"] = r
    return out


def hold_heading(base: QuadrupedEnv) -> None:
    """Yaw-rate commands that turn every robot back to heading +x (a P controller, clamped at 1 rad/s)."""
    yaw = yaw_of(base.sim.qpos()[:, 3:7])
    base.task.commands[:, 2] = (-0.5 * torch.atan2(yaw.sin(), yaw.cos())).clamp(-1.0, 1.0)


def summarize(sc: Scenario, r: dict[str, torch.Tensor], dt: float, feet: tuple[str, ...] = ()) -> dict:
    """Reduce [T, N] records to per-robot metrics and the scenario's table row; ``feet``: the robot's foot names,
    in the order of the records' foot axis (the row names its per-foot figures with them)."""
    term = r["term"]
    out = {
        "fell": M.fell(term),
        "distance": M.value_at_end(r["dist"], term),
        "calf_collisions": M.value_at_end(r["calf"], term),
        "track_err": M.tracking_error(r["cmd"], r["v"][..., :2], term),
        "est_err": M.abs_error(r[keys.V_HAT], r["v"], term),              # [N, 3]
        "recon_err": M.abs_error(r[keys.H_HAT], r["h"], term).mean(-1),  # [N]
    }
    if sc.goal_x is not None:
        out["success"] = M.reached_goal(r["x"], term, sc.goal_x, round(sc.goal_seconds / dt))
        out["goal_time"] = M.goal_time(r["x"], term, sc.goal_x, dt)                # [N] s, inf: never
        course_from = sc.tile.start_offset if sc.tile.kind in ("linear_stairs", "ramp") else 0.0   # first edge [m]
        out["stall_share"] = M.stall_share(r["v"][..., 0], r["x"], term, course_from, sc.goal_x)
        out["stalled_at_riser"], out["stalled_at_riser_feet"] = M.stalled_at_riser(
            r["at_riser"], r["v"][..., 0], r["x"], term, course_from, sc.goal_x)               # [N], [N, 4]
    else:
        out["success"] = ~out["fell"]
    summary = {
        "scenario": sc.name,
        "robots": int(term.shape[1]),
        "success_rate": float(out["success"].float().mean()),
        "fall_rate": float(out["fell"].float().mean()),
        "distance_mean_std": M.mean_std(out["distance"]),
        "calf_collisions_mean_std": M.mean_std(out["calf_collisions"]),
        "track_err_mean": float(out["track_err"].mean()),
        "est_err_xyz": [float(v) for v in out["est_err"].nanmean(0)],
        "recon_err_mean": float(out["recon_err"].nanmean()),
        "box_overflow_rate": float((r["overflow"][-1] > 0).float().mean()),   # robots short of box slots (want 0)
    }
    if sc.goal_x is not None:
        t = out["goal_time"]
        summary["goal_time_median"] = float(t.median())       # over all robots: inf when fewer than half arrive
        summary["stall_share_mean"] = float(out["stall_share"].nanmean())
        summary["stalled_at_riser_mean"] = float(out["stalled_at_riser"].nanmean())     # nan: none stalled
        summary["stalled_at_riser_feet"] = [float(v) for v in out["stalled_at_riser_feet"].nanmean(0)]  # [F]
        summary["feet"] = list(feet)
    return {"per_robot": out, "summary": summary}
