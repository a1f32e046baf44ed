"""Watch a trained policy: robots on a chosen terrain with fixed commands, recorded to a rerun ``.rrd`` file.

    python recipes/play.py runs/dreamwaqpp/checkpoint.pt --terrain stairs_up --difficulty 0.3 --vx 0.6
    python recipes/play.py CKPT --terrain linear_stairs --step-rise 0.15 --seconds 10 --out stairs.rrd --spawn

The recording holds the terrain mesh, the robots' bodies, the exteroceptive memory coloured by age, the
reconstructed height map h_tilde against the true one, and commanded against estimated velocity.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import rerun as rr
import torch
from tqdm import trange

from dwqpp.envs.commands import CommandCfg
from dwqpp.envs.rotations import quat_to_matrix
from dwqpp.envs.terrain import single_tile_terrain
from dwqpp.envs.terrain_mesh import terrain_mesh
from dwqpp.envs.terrain_tiles import KINDS, TileParams
from dwqpp.training.build import make_agent, make_env
from dwqpp.training.checkpoint import WEIGHTS, WEIGHTS_HELP, load_policy_state
from dwqpp.transforms.base import set_evaluation


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", type=Path)
    p.add_argument("--terrain", choices=KINDS, default="stairs_up")
    p.add_argument("--difficulty", type=float, default=0.3, help="terrain difficulty in [0, 1]")
    p.add_argument("--step-rise", type=float, default=0.10, help="linear_stairs rise [m]")
    p.add_argument("--num-robots", type=int, default=4)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--vx", type=float, default=0.6)
    p.add_argument("--vy", type=float, default=0.0)
    p.add_argument("--yaw", type=float, default=0.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("play.rrd"))
    p.add_argument("--spawn", action="store_true", help="open the rerun viewer as well")
    p.add_argument("--weights", choices=WEIGHTS, default="auto", help=WEIGHTS_HELP)
    a = p.parse_args()
    if not 0.0 <= a.difficulty <= 1.0:
        raise SystemExit(f"--difficulty must be in [0, 1], got {a.difficulty}")
    if not 1 <= a.num_robots <= 256:
        raise SystemExit(f"--num-robots must be in [1, 256], got {a.num_robots}")
    try:
        state, cfg = load_policy_state(a.checkpoint, a.weights)
    except (ValueError, FileNotFoundError) as e:  # no such file; --weights ema on a checkpoint without an average
        raise SystemExit(str(e)) from None
    cmd = CommandCfg(lin_vel_x=(a.vx, a.vx), lin_vel_y=(a.vy, a.vy), yaw_rate=(a.yaw, a.yaw), min_norm=0.0,
                     resample_s=1e6)
    env_cfg = dataclasses.replace(cfg.env, num_envs=a.num_robots, commands=cmd, curriculum=False,
                                  episode_length_s=max(a.seconds + 1.0, 2.0))
    cfg = dataclasses.replace(cfg, env=env_cfg)
    rng = np.random.default_rng(a.seed)
    tile = (TileParams(kind="linear_stairs", step_rise=a.step_rise, step_run=0.3, num_steps=8)
            if a.terrain == "linear_stairs" else a.terrain)
    terrain = single_tile_terrain(tile, difficulty=a.difficulty, rng=rng)
    env = make_env(cfg, seed=a.seed, terrain=terrain)
    set_evaluation(env)
    agent = make_agent(cfg, seed=cfg.seed)
    agent.loss.load_state_dict(state)
    agent.noise.deterministic = True

    rr.init("dwqpp_play", spawn=a.spawn)
    rr.save(str(a.out))
    mesh = terrain_mesh(terrain)
    rr.log("world/terrain", rr.Mesh3D(vertex_positions=np.asarray(mesh.vertices, np.float32),
                                       triangle_indices=np.asarray(mesh.faces, np.uint32)), static=True)
    base = env.base_env
    parents = base.model.body_parentid
    robot_bodies = np.flatnonzero(np.arange(base.model.nbody) >= base.index.trunk_body)
    td = env.reset()
    steps = round(a.seconds / base.dt)
    for t in trange(steps, desc="play"):
        with torch.no_grad():
            td = agent.rollout_policy(td)
            td["action"] = td["loc"]                                   # deterministic: the action mean
        rr.set_time("step", sequence=t)
        _log_step(base, td, parents, robot_bodies)
        td = env.step(td)["next"]
    print(f"wrote {a.out} ({steps} steps, {a.num_robots} robots)")


def _log_step(base, td, parents: np.ndarray, bodies: np.ndarray) -> None:
    xpos = base.sim.body_pos().numpy()                                  # [N, nbody, 3]
    segs = [np.stack([xpos[:, parents[b]], xpos[:, b]], 1) for b in bodies if parents[b] >= bodies[0]]
    rr.log("world/robots/links", rr.LineStrips3D(np.concatenate(segs, 0), radii=0.012))
    rr.log("world/robots/bodies", rr.Points3D(xpos[:, bodies].reshape(-1, 3), radii=0.02))
    qpos = base.sim.qpos()
    rot, pos = quat_to_matrix(qpos[:, 3:7]), qpos[:, :3]
    if "memory_points" in td.keys():
        pts = torch.einsum("nij,npj->npi", rot, td["memory_points"]) + pos[:, None]
        mask = td["memory_mask"]
        age = td["memory_age"][mask].numpy()
        colors = np.stack([np.clip(1 - age / 25, 0, 1), 0.3 * np.ones_like(age), np.clip(age / 25, 0, 1)], -1)
        rr.log("world/memory", rr.Points3D(pts[mask].numpy(), colors=colors, radii=0.01))
    off = base.observe.scan_xy
    yaw = torch.atan2(rot[:, 1, 0], rot[:, 0, 0])
    c, s = yaw.cos()[:, None], yaw.sin()[:, None]
    xy = torch.stack((c * off[:, 0] - s * off[:, 1], s * off[:, 0] + c * off[:, 1]), -1) + pos[:, None, :2]
    h_true = td["height_scan"] + pos[:, 2:3]
    rr.log("world/height/true", rr.Points3D(torch.cat([xy, h_true[..., None]], -1).reshape(-1, 3).numpy(),
                                            colors=[80, 200, 80], radii=0.012))
    if "h_hat" in td.keys():
        h_hat = td["h_hat"] + pos[:, 2:3]
        rr.log("world/height/reconstructed", rr.Points3D(torch.cat([xy, h_hat[..., None]], -1).reshape(-1, 3).numpy(),
                                                         colors=[230, 120, 40], radii=0.012))
    cmd, v_hat, v = td["command"][0], td["v_hat"][0], td["base_lin_vel"][0]
    rr.log("velocity/vx/command", rr.Scalars(float(cmd[0])))
    rr.log("velocity/vx/estimated", rr.Scalars(float(v_hat[0])))
    rr.log("velocity/vx/true", rr.Scalars(float(v[0])))


if __name__ == "__main__":
    main()
