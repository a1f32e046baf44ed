"""Fuzz the training env: random and extreme actions at the corners of the randomization ranges, counting non-finite.

    python benchmarks/fuzz.py                          # 1,000,000 robot-steps: 512 robots, 8 corner blocks
    python benchmarks/fuzz.py --robot-steps 20000 --num-envs 64

The training env of the CPU preset (the curriculum grid of every terrain kind, robots spread over all its levels,
with its observation transforms) is stepped in blocks; each block draws one corner of the physics randomization
(every range collapsed to its low or its high end, e.g. the heaviest payload with the lowest friction) and one mix of
actions per step and robot: N(0, 1), N(0, 10^2), bang-bang +-100 (past the +-10 clamp), and a share of NaN / inf
actions (2 % of the rows). Counted: the env's non-finite resets (a robot whose physics or reward went non-finite, or
whose action was, is reset alone: ``("info", "nonfinite_resets")``), all resets, and any non-finite value that
reaches an observation key (after the transforms) or a reward; the last two must be 0. The PPO loss and the
checkpoint are guarded separately (``Trainer`` refuses a non-finite loss step and ``save_checkpoint`` non-finite
tensors; tests/training) and are not part of this run.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import torch

from dwqpp.envs.randomization import RandomizationCfg
from dwqpp.training.build import make_env
from dwqpp.training.presets import PRESETS

RANGES = ("payload", "kp_factor", "kd_factor", "motor_strength", "com_shift", "friction")


def corner(cfg: RandomizationCfg, bits: int) -> RandomizationCfg:
    """Every range collapsed to its low (bit 0) or high (bit 1) end; ``bits`` picks the corner."""
    ends = {}
    for i, name in enumerate(RANGES):
        lo, hi = getattr(cfg, name)
        v = hi if (bits >> i) & 1 else lo
        ends[name] = (v, v)
    return dataclasses.replace(cfg, **ends)


def actions(n: int, gen: torch.Generator) -> torch.Tensor:
    """[n, 12]: per robot one of N(0, 1), N(0, 10^2), bang-bang +-100; 2 % of the rows NaN or inf."""
    kind = torch.randint(0, 3, (n, 1), generator=gen)
    normal = torch.randn(n, 12, generator=gen)
    a = torch.where(kind == 0, normal, torch.where(kind == 1, 10.0 * normal, 100.0 * normal.sign()))
    bad = torch.rand(n, generator=gen) < 0.02
    poison = torch.tensor([float("nan"), float("inf"), -float("inf")])[torch.randint(0, 3, (n,), generator=gen)]
    a[bad, torch.randint(0, 12, (int(bad.sum()),), generator=gen)] = poison[bad]
    return a


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robot-steps", type=int, default=1_000_000)
    p.add_argument("--num-envs", type=int, default=512)
    p.add_argument("--blocks", type=int, default=8, help="corners of the randomization ranges, one per block")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    if a.robot_steps < a.num_envs * a.blocks:
        raise SystemExit(f"--robot-steps must be at least --num-envs x --blocks = {a.num_envs * a.blocks}")
    base = PRESETS["cpu"]()
    gen = torch.Generator().manual_seed(a.seed)
    steps_per_block = a.robot_steps // (a.num_envs * a.blocks)
    totals = {"robot_steps": 0, "resets": 0, "nonfinite_resets": 0, "nonfinite_obs": 0, "nonfinite_reward": 0}
    bad_keys: set[str] = set()
    t0 = time.perf_counter()
    for b in range(a.blocks):
        bits = int(torch.randint(0, 2 ** len(RANGES), (1,), generator=gen))
        env_cfg = dataclasses.replace(base.env, num_envs=a.num_envs, max_init_level=base.env.terrain.num_levels - 1,
                                      randomization=corner(base.env.randomization, bits))
        env = make_env(dataclasses.replace(base, env=env_cfg), seed=a.seed + b)
        td = env.reset()
        for _ in range(steps_per_block):
            td["action"] = actions(a.num_envs, gen)
            out, td = env.step_and_maybe_reset(td)
            nxt = out["next"]
            for key, val in nxt.items(True, True):
                name = key if isinstance(key, str) else "/".join(key)
                if torch.is_tensor(val) and val.is_floating_point() and not torch.isfinite(val).all():
                    if name == "reward":
                        totals["nonfinite_reward"] += int((~torch.isfinite(val)).any(-1).sum())
                    else:
                        totals["nonfinite_obs"] += int((~torch.isfinite(val)).reshape(a.num_envs, -1).any(-1).sum())
                        bad_keys.add(name)
            totals["resets"] += int(nxt["done"].sum())
            totals["robot_steps"] += a.num_envs
        totals["nonfinite_resets"] += int(env.base_env.task.info["nonfinite_resets"].sum())
        env.close()
        ends = ", ".join(f"{name} {'high' if (bits >> i) & 1 else 'low'}" for i, name in enumerate(RANGES))
        print(f"block {b + 1}/{a.blocks} ({ends}): {steps_per_block} steps x {a.num_envs} robots")
    print(f"{totals['robot_steps']:,} robot-steps in {time.perf_counter() - t0:.0f} s: {totals['resets']:,} resets, "
          f"{totals['nonfinite_resets']:,} of them non-finite (physics, reward or action); robot-steps with a "
          f"non-finite observation {totals['nonfinite_obs']} {sorted(bad_keys) or ''}, with a non-finite reward "
          f"{totals['nonfinite_reward']}")
    if totals["nonfinite_obs"] or totals["nonfinite_reward"]:
        raise SystemExit("a non-finite value reached an observation or a reward")


if __name__ == "__main__":
    main()
