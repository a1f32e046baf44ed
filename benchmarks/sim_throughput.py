"""Simulation throughput: the full env against the native MuJoCo ceiling, measured side by side in one run.

    python benchmarks/sim_throughput.py                 # N = 256 and 1024, blind and camera, default terrain mix
    python benchmarks/sim_throughput.py --num-envs 1024 --steps 100

Ceiling = the same MjModel, per-robot fields, robot states and joint targets, stepped with the same substeps by
``mujoco.batch.Batch`` on the same native threads, with nothing else (no observation, reward or TorchRL work),
interleaved step by step with the env on identical states.
It also prints the physics cost per robot-substep on ONE thread for every terrain kind of the training grid.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np
import torch
from mujoco import batch as mjbatch

from dwqpp.envs.backend import MujocoBatchBackend
from dwqpp.envs.box_slots import select_boxes
from dwqpp.envs.quadruped import QuadrupedCfg, QuadrupedEnv
from dwqpp.envs.terrain import TerrainCfg


def make_env(n: int, camera: bool, nthread: int, seed: int = 0) -> QuadrupedEnv:
    terrain = TerrainCfg()
    cfg = QuadrupedCfg(num_envs=n, camera=camera, nthread=nthread, terrain=terrain,
                       max_init_level=terrain.num_levels - 1)      # robots spread over every level and kind
    return QuadrupedEnv(cfg, seed=seed)


def actions(n: int, steps: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return 0.3 * torch.randn(steps, n, 12, generator=g)                  # a moving robot, not a statue


def time_env_and_ceiling(env: QuadrupedEnv, acts: torch.Tensor, warmup: int, nthread: int) -> tuple[float, float]:
    """Policy steps per second of the full env (TorchRL step, auto-resets included) and of the native ceiling.

    The ceiling is a second ``mujoco.batch.Batch`` of the same model with the same per-robot fields (terrain boxes,
    randomization), which before every step is given the env's exact state and joint targets and then steps the
    same substeps natively with nothing else; only that native call is timed (no untimed ``mj_forward`` before
    it: the env does not get one either). Interleaving the two on identical
    states keeps fallen or reset robots from making one side cheaper, and machine noise hits both alike.
    """
    n = env.batch_size[0]
    b = mjbatch.Batch(env.model, n, nthread=nthread, persistent=True)
    qpos, qvel, ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
    td = env.reset()
    t_env = t_ceil = 0.0
    q0 = np.asarray(env.cfg.robot.default_pose)
    for i in range(acts.shape[0]):
        for field in ("geom_pos", "geom_size", "geom_aabb", "geom_rbound", "body_mass", "body_ipos",
                      "actuator_gainprm", "actuator_biasprm", "geom_friction"):
            src = env.sim.batch.expanded(field)
            if src is not None:
                b.expand(field)[:] = src
        if i % 25 == 0:
            b.set_const()
        qpos[:] = env.sim.qpos().double().numpy()
        qvel[:] = env.sim.qvel().double().numpy()
        ctrl[:, env.index.actuators] = q0 + env.cfg.robot.action_scale * acts[i].double().numpy()
        # no untimed b.forward() here: the persistent batch would reuse that work in its first substep and the
        # ceiling would get ~15 % of its physics for free (measured: 139 vs 163 ms per step at N = 1024)
        t0 = time.perf_counter()
        b.step(nstep=env.cfg.physics.substeps)
        t1 = time.perf_counter()
        td["action"] = acts[i]
        td = env.step(td)["next"]
        done = td["done"]
        if done.any():
            td = env.reset(td.set("_reset", done))
        t2 = time.perf_counter()
        if i >= warmup:
            t_ceil += t1 - t0
            t_env += t2 - t1
    steps = (acts.shape[0] - warmup) * n
    return steps / t_env, steps / t_ceil


def per_kind_cost(env: QuadrupedEnv, robots: int = 128, steps: int = 60, repeats: int = 3) -> dict[str, list[float]]:
    """Physics microseconds per robot-substep on one thread, robots placed on tiles of one kind (all levels).

    The physics is deterministic (fixed placements and joint targets), so what varies between calls is the machine:
    every kind is timed ``repeats`` times, interleaved with the other kinds, and all timings are returned.
    """
    t = env.terrain
    placements: dict[str, torch.Tensor] = {}                     # kind -> robot xy [robots, 2]
    g = torch.Generator().manual_seed(0)
    for kind in sorted(set(t.tile_types)):
        cols = [c for c, k in enumerate(t.tile_types) if k == kind]
        lv = torch.randint(0, t.num_levels, (robots,), generator=g)
        cc = torch.tensor(cols)[torch.randint(0, len(cols), (robots,), generator=g)]
        xy = torch.tensor(t.tile_origins[lv.numpy(), cc.numpy(), :2]) + (torch.rand(robots, 2, generator=g) - 0.5) * 3
        placements[kind] = xy
    out: dict[str, list[float]] = {k: [] for k in placements}
    acts = actions(robots, steps, seed=1)
    q0 = np.asarray(env.cfg.robot.default_pose)
    for _ in range(repeats):
        for kind, xy in placements.items():
            sim = MujocoBatchBackend(env.model, env.index, robots, env.cfg.physics.substeps, 1, env.cfg.robot.kp,
                                     env.cfg.robot.kd)
            b = sim.batch
            qpos = b.bind("qpos")
            qpos[:] = env.model.qpos0
            qpos[:, :2] = xy.double().numpy()
            qpos[:, 2] = env.terrain_height(xy).double().numpy() + env.cfg.robot.spawn_height
            qpos[:, env.index.joint_qpos] = env.cfg.robot.default_pose
            if env.cfg.box_slots is not None:                  # each robot gets the terrain boxes around it
                c, h, _ = select_boxes(env.physics.boxes, xy, env.cfg.box_slots.window, env.cfg.box_slots.slots)
                sim.set_boxes(torch.arange(robots), c, h)
            b.forward()
            ctrl = b.bind("ctrl")
            for i in range(steps):
                if i == 5:
                    t0 = time.perf_counter()
                ctrl[:, env.index.actuators] = q0 + 0.25 * acts[i].double().numpy()
                b.step(nstep=env.cfg.physics.substeps)
            out[kind].append((time.perf_counter() - t0) / ((steps - 5) * robots * env.cfg.physics.substeps) * 1e6)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--num-envs", type=int, nargs="+", default=[256, 1024])
    p.add_argument("--steps", type=int, default=60)
    p.add_argument("--warmup", type=int, default=10)
    p.add_argument("--nthread", type=int, default=2)
    p.add_argument("--torch-threads", type=int, default=0,
                   help="intra-op threads of the env's tensor work (0: torch's default, every core)")
    p.add_argument("--kinds-only", action="store_true", help="only the per-kind physics cost (no env throughput)")
    p.add_argument("--repeats", type=int, default=3, help="timings per terrain kind, interleaved")
    args = p.parse_args()
    if args.torch_threads > 0:
        torch.set_num_threads(args.torch_threads)
    print(f"mujoco {mujoco.__version__}, torch {torch.__version__}, {args.nthread} physics threads, "
          f"{torch.get_num_threads()} torch thread(s), {args.steps - args.warmup} timed steps")
    print(f"{'N':>6} {'variant':>10} {'env steps/s':>12} {'ceiling':>10} {'ratio':>6}")
    env = None
    for n in [] if args.kinds_only else args.num_envs:
        for camera in (False, True):
            env = make_env(n, camera, args.nthread)
            acts = actions(n, args.steps, seed=0)
            rate, ceil = time_env_and_ceiling(env, acts, args.warmup, args.nthread)
            name = "camera" if camera else "blind"
            print(f"{n:>6} {name:>10} {rate:>12.0f} {ceil:>10.0f} {rate / ceil:>6.2f}")
    env = env if env is not None else make_env(64, False, 1)
    cfg_phys = env.cfg.physics
    print(f"\nphysics per robot-substep, 1 thread ({cfg_phys.cone} cone, {cfg_phys.iterations} iterations, "
          f"{cfg_phys.ls_iterations} line-search):")
    runs = per_kind_cost(env, repeats=args.repeats)
    props = dict(zip(env.cfg.terrain.tile_types, env.cfg.terrain.proportions, strict=True))
    for kind, us in runs.items():
        print(f"  {kind:>12}: {float(np.median(us)):6.1f} us  (median of {len(us)}: "
              + " ".join(f"{u:.1f}" for u in us) + ")")
    w = sum(props.get(k, 0.0) for k in runs)
    mixes = [sum(runs[k][r] * props.get(k, 0.0) for k in runs) / w for r in range(args.repeats)]
    print(f"  {'training mix':>12}: {float(np.median(mixes)):6.1f} us  (median of {len(mixes)}: "
          + " ".join(f"{m:.1f}" for m in mixes) + "; weighted by the default column proportions)")



if __name__ == "__main__":
    main()
