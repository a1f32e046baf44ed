"""What the reward terms and the critic say while a robot stalls on the 10 cm flight (session 19 diagnostic).

README "What remains", lead 1: the misses on the 10 cm flight are freezes (session 12: 3-5 s on three feet, a front
foot held up over the next tread). Here each checkpoint runs the protocol's scenario (10 cm flight, vx = 0.6 m/s,
256 robots, seed 0, deterministic policy as the protocol) and, for every alive robot-step on the course (first
riser to goal line, as ``metrics.stall_share``), records the training reward as the env pays it (the total x dt,
clipped at 0 when ``rewards.only_positive``, plus the once-per-fall termination cost), the unclipped sum of the
per-step terms, each weighted term, and the critic's V(s). The
style terms of the reward curriculum are set to their annealed weights at the checkpoint's iteration (Eq. 15), as
training paid them. Steps are split into stalled (forward speed < 0.1 m/s) and moving; a "clip" share is the share
of steps whose unclipped total is below 0, which the clip pays as 0. Prints per-step means (x dt, so x 50 per
second) and the terms that differ most between the two states. Then the exteroceptive decoder's height-map error
|h_hat - h| over the grid cells around the front feet (x 0.1-0.3 m ahead of the base, |y| <= 0.2 m) and over the
whole grid, for moving steps and for stalled steps split by how long the robot has stood: the memory keeps K scans
(0.5 s at 10 Hz) and the camera's nearest ray lands 0.38 m ahead, so after 0.5 s standing no kept point lies under
the front feet (by geometry). A diagnostic of the training signal only: the policy and the protocol's figures are
unchanged (its success must equal evaluate.py's).

    MUJOCO_GL=egl python benchmarks/eval_s19/reward_terms.py CKPT [CKPT ...]
"""

import argparse

import torch

from dwqpp.envs.sensors import height_scan_offsets
from dwqpp.evaluation import metrics as M
from dwqpp.evaluation import scenarios as S
from dwqpp.evaluation.runner import checkpoint_policy, run_scenario, scenario_env
from dwqpp.objectives.reward_curriculum import RewardCurriculum
from dwqpp.training.checkpoint import read_policy

p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
p.add_argument("checkpoints", nargs="+")
p.add_argument("--robots", type=int, default=256)
p.add_argument("--seed", type=int, default=0)
args = p.parse_args()

torch.set_num_threads(2)
sc = S.linear_stairs(0.10)
for path in args.checkpoints:
    state, cfg, label = read_policy(path, "ema")
    iteration = int(torch.load(path, map_location="cpu", weights_only=False)["iteration"])
    env = scenario_env(cfg, sc, args.robots, args.seed)
    base = env.base_env
    curriculum = RewardCurriculum(cfg.reward_curriculum)
    curriculum.iteration.fill_(iteration)
    base.set_reward_weights(curriculum.weights())                        # the style weights training paid
    policy = checkpoint_policy(cfg, state)
    critic = policy.agent.critic
    terms_rec, values, rewards = [], [], []
    inner = base._reward_terms

    def recording_terms(*a, inner=inner, terms_rec=terms_rec, weights=base._weights):
        terms = inner(*a)
        terms_rec.append(torch.stack(terms, -1) * weights)             # [N, K] weighted, x dt
        return terms

    base._reward_terms = recording_terms

    def act(td, policy=policy, critic=critic, values=values):
        td = policy(td)
        values.append(critic(td.clone())["state_value"][:, 0].clone())   # [N]
        return td

    inner_step = env.step

    def step(td, inner_step=inner_step, rewards=rewards):
        td = inner_step(td)
        rewards.append(td["next", "reward"][:, 0].clone())              # [N] as paid (clipped), x dt
        return td

    env.step = step
    out = run_scenario(cfg, act, sc, num_robots=args.robots, seed=args.seed, env=env, keep_records=True)
    r = out["records"]
    x, term, v = r["x"], r["term"], r["v"][..., 0]                       # [T, N]
    on = M.on_course(x, term, sc.tile.start_offset, sc.goal_x)                          # [T, N]
    stalled, moving = on & (v < 0.1), on & (v >= 0.1)
    W = torch.stack(terms_rec)                                           # [T, N, K]
    total, paid, value = W.sum(-1), torch.stack(rewards), torch.stack(values)       # [T, N]
    names = base.reward_term_names
    success = 100 * float(out["per_robot"]["success"].float().mean())
    print(f"{path} | {label} | iteration {iteration} | success {success:.1f} % | "
          f"only_positive {cfg.env.rewards.only_positive}")
    print(f"  course steps: stalled {int(stalled.sum())}, moving {int(moving.sum())}")
    print("  state   | paid reward x dt | unclipped total | clip share | V(s) q10/50/90")
    for name, m in (("stalled", stalled), ("moving", moving)):
        q = [round(float(t), 3) for t in torch.quantile(value[m], torch.tensor([0.1, 0.5, 0.9]))]
        print(f"  {name:7s} | {float(paid[m].mean()):.5f} | {float(total[m].mean()):.5f} | "
              f"{float((total[m] < 0).float().mean()):.3f} | {q}")
    ms, mm = W[stalled].mean(0), W[moving].mean(0)                       # [K]
    order = (ms - mm).abs().argsort(descending=True)
    print("  term | stalled | moving (mean x dt per step), by |difference|")
    for k in order[:8].tolist():
        print(f"    {names[k]:22s} {float(ms[k]):+.5f} {float(mm[k]):+.5f}")
    err = (r["h_hat"] - r["h"]).abs()                                    # [T, N, 187], 17 x 11 x-major grid
    if torch.isnan(err).all():
        continue                                                         # blind: no decoder
    xy = height_scan_offsets(cfg.env.height_scan)                        # [G, 2]
    front = (xy[:, 0] > 0.05) & (xy[:, 0] < 0.35) & (xy[:, 1].abs() < 0.25)
    err_front, err_all = err[..., front].mean(-1), err.mean(-1)          # [T, N]
    stood = torch.zeros_like(x)                                          # [T, N] seconds stalled so far
    for t in range(1, len(x)):
        stood[t] = torch.where(stalled[t], stood[t - 1] + base.dt, torch.zeros_like(stood[t]))
    print(f"  height-map error |h_hat - h| [m], front-feet cells ({int(front.sum())}) | whole grid")
    for name, m in (("moving", moving), ("stalled < 0.5 s", stalled & (stood < 0.5)),
                    ("stalled 0.5-2 s", stalled & (stood >= 0.5) & (stood < 2.0)),
                    ("stalled >= 2 s", stalled & (stood >= 2.0))):
        if m.any():
            print(f"    {name:16s} {float(err_front[m].mean()):.4f} | {float(err_all[m].mean()):.4f}  "
                  f"({int(m.sum())} steps)")
