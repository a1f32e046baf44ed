"""Warp backend throughput against the CPU ``mujoco.batch`` backend, on the same model, states and joint targets.

    python benchmarks/warp_throughput.py --device cuda               # N = 4096 and 16384 on a GPU
    python benchmarks/warp_throughput.py --device cpu --num-envs 16 --steps 20 --warmup 5   # Warp's CPU device

One blind ``QuadrupedEnv`` reset per N (default training terrain, robots on every level, per-robot box slots)
gives both backends the same scene, randomized physics, box slots and spawn states; both then hold the same joint
targets q* = q0 + 0.25 a, a ~ 0.3 N(0, I) (a moving robot, not a statue). Only ``backend.step()`` is timed, which on
both sides includes the substep records and the non-finite check; no observation, reward or TorchRL work, no
resets. robot-steps/s = control steps x N / s; physics steps/s = that x substeps.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import torch

from dwqpp.envs.backend import SimBackend
from dwqpp.envs.box_slots import select_boxes
from dwqpp.envs.quadruped import QuadrupedCfg, QuadrupedEnv
from dwqpp.envs.terrain import TerrainCfg
from dwqpp.envs.warp_backend import WarpBackend, import_mujoco_warp


def cpu_env(n: int, nthread: int, seed: int = 0) -> QuadrupedEnv:
    """The CPU-backend env whose reset defines the scene and the states of both backends."""
    terrain = TerrainCfg()
    cfg = QuadrupedCfg(num_envs=n, camera=False, nthread=nthread, terrain=terrain,
                       max_init_level=terrain.num_levels - 1)
    env = QuadrupedEnv(cfg, seed=seed)
    env.reset()
    return env


def warp_twin(env: QuadrupedEnv, device: str, graph: bool) -> WarpBackend:
    """A WarpBackend in the state of ``env``'s robots: same physics parameters, box slots, qpos and qvel."""
    n, cfg = env.batch_size[0], env.cfg
    sim = WarpBackend(env.model, env.index, n, cfg.physics.substeps, cfg.robot.kp, cfg.robot.kd, device=device,
                      graph=graph)
    ids = torch.arange(n)
    sim.set_physics(ids, env.task.physics_params)
    sim.reset(ids, env.sim.qpos(), env.sim.qvel())
    if cfg.box_slots is not None:
        centres, halfs, _ = select_boxes(env.physics.boxes, env.sim.qpos()[:, :2], cfg.box_slots.window,
                                         cfg.box_slots.slots)
        sim.set_boxes(ids, centres, halfs)
    return sim


def time_steps(sim: SimBackend, targets: torch.Tensor, warmup: int) -> float:
    """Seconds per control step over targets [T, N, 12], the first ``warmup`` steps untimed."""
    sync = torch.cuda.synchronize if sim.device.type == "cuda" else (lambda: None)
    targets = targets.to(sim.device)
    for i in range(targets.shape[0]):
        if i == warmup:
            sync()
            t0 = time.perf_counter()
        sim.step(targets[i])
    sync()
    return (time.perf_counter() - t0) / (targets.shape[0] - warmup)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--num-envs", type=int, nargs="+", default=[4096, 16384])
    p.add_argument("--device", default="cuda", help="Warp device of the warp backend: cuda, cuda:K or cpu")
    p.add_argument("--steps", type=int, default=60)
    p.add_argument("--warmup", type=int, default=10)
    p.add_argument("--nthread", type=int, default=0, help="native threads of the CPU backend (0 = all cores)")
    p.add_argument("--no-cpu", action="store_true", help="skip the CPU backend (its env still builds the scene)")
    p.add_argument("--no-graph", action="store_true", help="launch Warp kernels one by one (no captured graph)")
    args = p.parse_args()
    if args.steps <= args.warmup:
        p.error("--steps must exceed --warmup")
    wp, mjw = import_mujoco_warp()
    torch.set_num_threads(1)
    wp.config.log_level = wp.LOG_WARNING            # no per-module load lines between the table rows
    wp.init()
    print(f"mujoco {mujoco.__version__}, mujoco-warp {mjw.__version__}, warp {wp.__version__}, torch "
          f"{torch.__version__}; warp device {args.device}: {wp.get_device(args.device).name}; "
          f"{args.steps - args.warmup} timed control steps")
    print(f"{'backend':>8} {'device':>24} {'N':>6} {'build s':>8} {'ms/step':>9} {'robot-steps/s':>14} "
          f"{'physics steps/s':>16}")
    for n in args.num_envs:
        env = cpu_env(n, args.nthread)
        S = env.cfg.physics.substeps
        g = torch.Generator().manual_seed(0)
        q0 = torch.tensor(env.cfg.robot.default_pose)
        targets = q0 + env.cfg.robot.action_scale * 0.3 * torch.randn(args.steps, n, 12, generator=g)
        rows = []
        if not args.no_cpu:
            state = env.sim.qpos(), env.sim.qvel()
            rows.append(("mujoco", f"cpu, {args.nthread or 'all'} threads", 0.0, time_steps(env.sim, targets,
                                                                                            args.warmup)))
            env.sim.reset(torch.arange(n), *state)     # the warp twin starts from the same spawn states
        t0 = time.perf_counter()
        sim = warp_twin(env, args.device, graph=not args.no_graph)
        build = time.perf_counter() - t0
        rows.append(("warp", wp.get_device(args.device).name, build, time_steps(sim, targets, args.warmup)))
        for name, dev, b, dt in rows:
            print(f"{name:>8} {dev:>24} {n:>6} {b:>8.1f} {dt * 1e3:>9.2f} {n / dt:>14.0f} {n * S / dt:>16.0f}")
        del sim, env


if __name__ == "__main__":
    main()
