"""Wall time of one full training iteration (collection + every update), DreamWaQ++ against blind DreamWaQ.

    python benchmarks/train_iteration.py                       # the CPU preset's sizes (512 robots x 24 steps)
    python benchmarks/train_iteration.py --num-envs 1024 --iterations 3
    python benchmarks/train_iteration.py --device cuda --num-envs 4096     # warp backend, everything on the GPU

Both agents use the same robots, steps, PPO schedule and terrain; the first iteration (warm-up) is not timed.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import torch

from dwqpp.training.config import PRESETS, blind
from dwqpp.training.trainer import Trainer


def time_iterations(cfg, iterations: int) -> tuple[float, float, float]:
    """(seconds per iteration, collection share, frames per second) over ``iterations`` after one warm-up."""
    trainer = Trainer(cfg)
    stamps: list[float] = []
    collect: list[float] = []
    orig = trainer._update

    def timed(batch):
        t0 = time.perf_counter()
        collect.append(t0 - (stamps[-1] if stamps else t0))
        out = orig(batch)
        stamps.append(time.perf_counter())
        return out

    trainer._update = timed
    trainer.run()
    per_it = (stamps[-1] - stamps[0]) / (len(stamps) - 1)
    share = sum(collect[1:]) / (stamps[-1] - stamps[0])
    return per_it, share, cfg.frames_per_iteration / per_it


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--num-envs", type=int, default=None)
    p.add_argument("--iterations", type=int, default=3)
    p.add_argument("--torch-threads", type=int, default=0, help="0: torch's default (one per core)")
    p.add_argument("--device", default="cpu",
                   help="cpu: mujoco.batch on CPU threads; cuda / cuda:K: the warp backend with the env on that GPU")
    args = p.parse_args()
    base = PRESETS["cpu"]()
    env = base.env if args.num_envs is None else dataclasses.replace(base.env, num_envs=args.num_envs)
    if args.device != "cpu":
        env = dataclasses.replace(env, backend="warp", warp_device=args.device)
    base = dataclasses.replace(base, env=env, iterations=args.iterations + 1, checkpoint_every=10_000,
                               torch_threads=args.torch_threads, out_dir="/tmp/dwqpp_bench_iter/pp")
    rows = []
    for name, cfg in (("DreamWaQ++", base), ("DreamWaQ (blind)", dataclasses.replace(
            blind(base), out_dir="/tmp/dwqpp_bench_iter/blind"))):
        rows.append((name, *time_iterations(cfg, args.iterations)))
    print(f"{cfg.env.num_envs} robots x {cfg.ppo.steps_per_env} steps = {cfg.frames_per_iteration} frames/iteration, "
          f"{cfg.ppo.epochs} epochs x {cfg.ppo.minibatches} minibatches, {torch.get_num_threads()} torch thread(s), "
          f"device {cfg.env.device}")
    print(f"{'agent':>18} {'s/iteration':>12} {'collection':>11} {'steps/s':>9}")
    for name, s, share, fps in rows:
        print(f"{name:>18} {s:>12.2f} {100 * share:>10.0f}% {fps:>9.0f}")
    print(f"DreamWaQ++ / blind iteration time: {rows[0][1] / rows[1][1]:.2f}x")


if __name__ == "__main__":
    main()
