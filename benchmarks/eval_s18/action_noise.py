"""Do the freezes on the 10 cm flight survive action noise? (session 18 diagnostic, not the protocol).

Session 12's diagnostic found the misses to be freezes: 3-5 s on three feet with a front foot held up, the mean
action constant (a fixed point of the closed loop). Training acts with the sampled action loc + scale * eps (the
policy's own std, about 0.45 late in the stairs phase), so such a fixed point may be one the training rollouts never
sat in. Here each checkpoint runs the protocol's scenario (10 cm flight, 256 robots, seed 0, latents at their means
and v = v_hat as the protocol) with the action loc + f * scale * eps for each factor f: f = 0 is the protocol's
deterministic policy (its success must equal evaluate.py's); f > 0 says whether perturbing the actions frees them.
A diagnostic of the mechanism only: the issue's figures stay those of the deterministic policy.

    MUJOCO_GL=egl python benchmarks/eval_s18/action_noise.py CKPT [CKPT ...] [--factors 0 0.5 1]
"""

import argparse

import torch

from dwqpp.evaluation import scenarios as S
from dwqpp.evaluation.runner import checkpoint_policy, run_scenario
from dwqpp.training.checkpoint import read_policy

p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
p.add_argument("checkpoints", nargs="+")
p.add_argument("--factors", nargs="+", type=float, default=[0.0, 0.5, 1.0])
p.add_argument("--robots", type=int, default=256)
p.add_argument("--seed", type=int, default=0)
args = p.parse_args()
if any(not (0.0 <= f <= 2.0) for f in args.factors):
    p.error(f"--factors must lie in [0, 2], got {args.factors}")

torch.set_num_threads(2)
sc = S.linear_stairs(0.10)
print("checkpoint | weights | factor f | success [%] | falls [%] | stalled on the course [%] | mean policy std")
for path in args.checkpoints:
    state, cfg, label = read_policy(path, "ema")
    policy = checkpoint_policy(cfg, state)                                   # deterministic: one per checkpoint
    for f in args.factors:
        gen = torch.Generator().manual_seed(args.seed + 1234)
        stds: list[float] = []

        def noisy(td, policy=policy, f=f, gen=gen, stds=stds):
            td = policy(td)                                                  # action = loc, [N, 12]
            stds.append(float(td["scale"].mean()))
            if f > 0:
                td["action"] = td["loc"] + f * td["scale"] * torch.randn(td["loc"].shape, generator=gen)
            return td

        out = run_scenario(cfg, noisy, sc, num_robots=args.robots, seed=args.seed)
        pr = out["per_robot"]
        print(f"{path} | {label} | {f:g} | {100 * float(pr['success'].float().mean()):.1f} | "
              f"{100 * float(pr['fell'].float().mean()):.1f} | {100 * float(pr['stall_share'].nanmean()):.1f} | "
              f"{sum(stds) / len(stds):.3f}", flush=True)
