"""The 10 cm flight with the policy's sampled actions instead of their means (the protocol uses the means).

Session 12 diagnostic for the freezes (``stall_diagnostic.py``): the deterministic policy stands at a fixed point
(its action hardly changes while stalled); in training its actions are sampled. Same scenario, robots and seed as the
protocol; latents and v̂ stay deterministic, only a ~ N(loc, scale) replaces a = loc (action noise seeded).

    MUJOCO_GL=egl python benchmarks/eval_s12/sampled_actions.py CKPT [CKPT ...]
"""

import sys

import torch

from dwqpp.evaluation import scenarios as S
from dwqpp.evaluation.runner import checkpoint_policy, run_scenario
from dwqpp.training.checkpoint import read_policy

torch.set_num_threads(2)
for path in sys.argv[1:]:
    state, cfg, label = read_policy(path, "auto")
    policy, g = checkpoint_policy(cfg, state), torch.Generator().manual_seed(0)

    def sampled(td, policy=policy, g=g):
        td = policy(td)
        noise = torch.randn(td["loc"].shape, generator=g)                            # [N, 12]
        td["action"] = td["loc"] + td["scale"] * noise
        return td

    sc = S.linear_stairs(0.10)
    for name, pol in (("means", policy), ("sampled", sampled)):
        s = run_scenario(cfg, pol, sc, num_robots=256, seed=0)["summary"]
        print(f"{path} {label} {name:8s} success {s['success_rate']:.3f} falls {s['fall_rate']:.3f} "
              f"goal time {s['goal_time_median']:.2f} s stalled {s['stall_share_mean']:.3f}")
