"""What a robot does while it stalls on the 10 cm flight (the protocol's scenario, 256 robots, seed 0).

Session 12 diagnostic (its output is in checkpoints/HISTORY.md, session 12). A stalled step: alive, on the course
(first riser to goal line), forward speed below 0.1 m/s (as ``metrics.stall_share``). For stalled and moving steps it
prints the estimator's forward speed v̂_x, the number of feet in contact, the highest foot's height above the
terrain (and how often it is a front foot; feet FL, FR, RL, RR), new calf contacts per second, where on the tread
the base stands, how much the policy's (mean) action changes per step, and how long the stalls last. Step shares
are pooled over robots (``stall_share`` averages per robot, so the two differ).

    MUJOCO_GL=egl python benchmarks/eval_s12/stall_diagnostic.py CKPT [CKPT ...]
"""

import sys

import torch

from dwqpp.evaluation import metrics as M
from dwqpp.evaluation import scenarios as S
from dwqpp.evaluation.runner import checkpoint_policy, run_scenario
from dwqpp.training.checkpoint import read_policy

QS = torch.tensor([0.1, 0.5, 0.9])


def quantiles(x: torch.Tensor) -> list[float]:
    return [round(float(q), 3) for q in torch.quantile(x.float(), QS)] if x.numel() else []


def stall_lengths(stalled: torch.Tensor, dt: float) -> torch.Tensor:
    """Durations [s] of the runs of True along time in a [T, N] mask, all robots pooled."""
    out = []
    for col in stalled.T.tolist():                       # diagnostic only: 256 columns, a few hundred steps
        run = 0
        for s in [*col, False]:
            if s:
                run += 1
            elif run:
                out.append(run * dt)
                run = 0
    return torch.tensor(out)


torch.set_num_threads(2)
for path in sys.argv[1:]:
    state, cfg, label = read_policy(path, "auto")
    sc = S.linear_stairs(0.10)
    policy, actions = checkpoint_policy(cfg, state), []

    def recorded(td, policy=policy, actions=actions):
        td = policy(td)
        actions.append(td["action"].clone())                                         # [N, 12]
        return td

    out = run_scenario(cfg, recorded, sc, num_robots=256, seed=0, keep_records=True)
    r = out["records"]
    dt = cfg.env.physics.control_dt                                                  # [s] per record step
    x, term = r["x"], r["term"]                                                      # [T, N]
    v, v_hat = r["v"][..., 0], r["v_hat"][..., 0]                                    # [T, N]
    on = M.on_course(x, term, sc.tile.start_offset, sc.goal_x)                      # [T, N] as M.stall_share
    stalled, moving = on & (v < 0.1), on & (v >= 0.1)
    contacts = r["foot_contact"].sum(-1)                                             # [T, N]
    top_h, top_foot = r["foot_h"].max(-1)                                            # [T, N] highest foot, its index
    calf_new = torch.diff(r["calf"], dim=0, prepend=r["calf"][:1]).clamp(min=0)      # [T, N] new contacts per step
    a = torch.stack(actions)                                                         # [T, N, 12]
    a_change = torch.diff(a, dim=0, prepend=a[:1]).norm(dim=-1)                      # [T, N] ||a_t - a_{t-1}||
    tread = torch.remainder(x - sc.tile.start_offset, sc.tile.step_run)              # [T, N] m past the last riser
    print(path, label, f"success {float(out['per_robot']['success'].float().mean()):.3f}")
    print(f"  stalled share of course steps {float(stalled.sum() / on.sum()):.3f}")
    for name, m in (("stalled", stalled), ("moving", moving)):
        print(f"  {name:8s} v_x q10/50/90 {quantiles(v[m])}  v_hat_x {quantiles(v_hat[m])}  "
              f"feet in contact {quantiles(contacts[m])}  highest foot [m] {quantiles(top_h[m])}, a front one "
              f"{float((top_foot[m] < 2).float().mean()):.2f}  "
              f"new calf contacts/s {float(calf_new[m].float().mean() / dt):.2f}  "
              f"base past the last riser [m] {quantiles(tread[m])}  ||a_t - a_t-1|| {quantiles(a_change[m])}")
    lengths = stall_lengths(stalled, dt)
    print(f"  stalls: {len(lengths)} ({len(lengths) / stalled.shape[1]:.2f} per robot), length q10/50/90 [s] "
          f"{quantiles(lengths)}, share of stalled time in stalls over 1 s "
          f"{float(lengths[lengths > 1.0].sum() / lengths.sum()) if len(lengths) else 0.0:.3f}")
    failed = ~out["per_robot"]["success"]
    print(f"  robots that missed the goal: {int(failed.sum())}; their stalled time [s] "
          f"{quantiles(stalled[:, failed].sum(0) * dt)}; the others' {quantiles(stalled[:, ~failed].sum(0) * dt)}")
