"""Learner throughput: training steps/s (collection + every update) against the env alone, in one run.

    python benchmarks/train_iteration.py                        # the CPU preset's sizes (512 robots x 24 steps)
    python benchmarks/train_iteration.py --epochs 2             # another PPO schedule, same sizes
    python benchmarks/train_iteration.py --epochs 1 --minibatches 8 --chunk 1536
    python benchmarks/train_iteration.py --blind                # add the blind DreamWaQ agent (fast path)
    python benchmarks/train_iteration.py --device cuda --num-envs 4096     # warp backend, everything on the GPU

Rows, all with the same robots, steps, terrain and PPO schedule, built from the same seed:
- env alone: the training env with its observation transforms, random actions, no policy and no learning;
- fast path: the trainer as configured by default (fused update on plain tensors, actor and critic compiled);
- eager path: ``--ppo.fused False --ppo.compile False`` (TorchRL's ClipPPOLoss over tensordicts);
- fast bf16 (where the hardware multiplies bf16 natively): the fast path with ``--ppo.precision bf16``.
Each training row times ``--iterations`` iterations after one warm-up iteration (which compiles); the env row times
the same number of frames after one warm-up rollout. The last line is ``learner ratio R`` = fast-path training
steps/s / env-alone steps/s (the default precision, fp32); the line before it gives R with bf16.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time

import torch

from dwqpp.objectives.fused_loss import native_bf16
from dwqpp.training.build import make_env
from dwqpp.training.config import TrainCfg, blind
from dwqpp.training.presets import PRESETS
from dwqpp.training.trainer import Trainer


def time_training(cfg: TrainCfg, iterations: int) -> tuple[float, float]:
    """(seconds per iteration, collection share) over ``iterations`` after one warm-up iteration."""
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
    return per_it, sum(collect[1:]) / (stamps[-1] - stamps[0])


def time_env_alone(cfg: TrainCfg, iterations: int) -> float:
    """Seconds per ``steps_per_env`` steps of the training env + transforms under random actions (after a warm-up)."""
    env = make_env(cfg, seed=cfg.seed)
    gen = torch.Generator(device=env.device).manual_seed(cfg.seed)
    n, steps = cfg.env.num_envs, cfg.ppo.steps_per_env
    td = env.reset()

    def rollout() -> None:
        nonlocal td
        for _ in range(steps):
            td["action"] = torch.randn(n, 12, generator=gen, device=env.device)   # the policy's initial std, 1
            _, td = env.step_and_maybe_reset(td)

    rollout()
    t0 = time.perf_counter()
    for _ in range(iterations):
        rollout()
    env.close()
    return (time.perf_counter() - t0) / iterations


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--num-envs", type=int, default=None)
    p.add_argument("--iterations", type=int, default=3)
    p.add_argument("--epochs", type=int, default=None, help="PPO epochs (default: the preset's)")
    p.add_argument("--minibatches", type=int, default=None, help="PPO minibatches per epoch (default: the preset's)")
    p.add_argument("--chunk", type=int, default=None, help="samples per forward/backward (default: the preset's)")
    p.add_argument("--torch-threads", type=int, default=0, help="0: torch's default (one per core)")
    p.add_argument("--blind", action="store_true", help="also time the blind DreamWaQ agent (fast path)")
    p.add_argument("--no-bf16", action="store_true", help="skip the bf16 row (timed by default where native)")
    p.add_argument("--device", default="cpu",
                   help="cpu: mujoco.batch on CPU threads; cuda / cuda:K: the warp backend with the env on that GPU")
    args = p.parse_args()
    base = PRESETS["cpu"]()
    env = base.env if args.num_envs is None else dataclasses.replace(base.env, num_envs=args.num_envs)
    if args.device != "cpu":
        env = dataclasses.replace(env, backend="warp", warp_device=args.device)
    ppo = dataclasses.replace(base.ppo, **{k: v for k, v in (("epochs", args.epochs),
                                                              ("minibatches", args.minibatches),
                                                              ("chunk", args.chunk)) if v is not None})
    out = tempfile.mkdtemp(prefix="dwqpp_bench_iter_")
    fast = dataclasses.replace(base, env=env, ppo=ppo, iterations=args.iterations + 1, checkpoint_every=10_000,
                               torch_threads=args.torch_threads, out_dir=f"{out}/fast")
    eager = dataclasses.replace(fast, ppo=dataclasses.replace(ppo, fused=False, compile=False),
                                out_dir=f"{out}/eager")
    if args.torch_threads > 0:
        torch.set_num_threads(args.torch_threads)
    frames = fast.frames_per_iteration
    env_s = time_env_alone(fast, args.iterations)
    rows = [("env alone", env_s, float("nan"))]
    rows.append(("DreamWaQ++ fast", *time_training(fast, args.iterations)))
    rows.append(("DreamWaQ++ eager", *time_training(eager, args.iterations)))
    bf16 = native_bf16(fast.env.device) and not args.no_bf16
    if bf16:
        rows.append(("DreamWaQ++ fast bf16", *time_training(
            dataclasses.replace(fast, ppo=dataclasses.replace(ppo, precision="bf16"), out_dir=f"{out}/bf16"),
            args.iterations)))
    if args.blind:
        rows.append(("blind fast", *time_training(dataclasses.replace(blind(fast), out_dir=f"{out}/blind"),
                                                  args.iterations)))
    print(f"{fast.env.num_envs} robots x {fast.ppo.steps_per_env} steps = {frames} frames/iteration, "
          f"{ppo.epochs} epochs x {ppo.minibatches} minibatches (chunks of {ppo.chunk}), "
          f"{torch.get_num_threads()} torch thread(s), device {fast.env.device}")
    print(f"{'row':>20} {'s/iteration':>12} {'collection':>11} {'steps/s':>9}")
    for name, s, share in rows:
        coll = "" if share != share else f"{100 * share:.0f}%"
        print(f"{name:>20} {s:>12.2f} {coll:>11} {frames / s:>9.0f}")
    print(f"fast / eager path speed-up: {rows[2][1] / rows[1][1]:.2f}x")
    if bf16:
        print(f"bf16 / fp32 fast path speed-up: {rows[1][1] / rows[3][1]:.2f}x")
        print(f"learner ratio with bf16 {env_s / rows[3][1]:.2f}")
    print(f"learner ratio {env_s / rows[1][1]:.2f}")


if __name__ == "__main__":
    main()
