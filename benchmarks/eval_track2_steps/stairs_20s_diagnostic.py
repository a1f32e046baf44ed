"""Where robots that miss the 10 cm goal in 10 s are, whether they arrive given 20 s, how much of the flight they stand.

Session 10 diagnostic (its output is in checkpoints/HISTORY.md, session 10): a 30 m tile (not the protocol's 16 m),
so the 10 s figure differs from the protocol's by a few points.

    MUJOCO_GL=egl python benchmarks/eval_track2_steps/stairs_20s_diagnostic.py CKPT [CKPT ...]
"""

import dataclasses
import sys

import numpy as np
import torch

from dwqpp.evaluation import scenarios as S
from dwqpp.evaluation.runner import checkpoint_policy, run_scenario
from dwqpp.training.checkpoint import read_policy

QS = torch.tensor([0.1, 0.5, 0.9])


def quantiles(x: torch.Tensor) -> list[float]:
    return [round(float(q), 2) for q in torch.quantile(x, QS)]


torch.set_num_threads(2)
for path in sys.argv[1:]:
    state, cfg, label = read_policy(path, "auto")
    sc = S.linear_stairs(0.10)
    sc20 = dataclasses.replace(sc, seconds=20.0, goal_seconds=20.0, tile_size=30.0)
    out = run_scenario(cfg, checkpoint_policy(cfg, state), sc20, num_robots=256, seed=0, keep_records=True)
    r = out["records"]
    x, term, v = r["x"], r["term"], r["v"][..., 0]                                # [T, N]
    dt = 0.02
    alive = ~(term.cumsum(0) > 0)
    hit = (x >= sc.goal_x) & alive
    t_reach = torch.where(hit.any(0), hit.float().argmax(0) * dt, torch.full((x.shape[1],), float("inf")))
    print(path, label)
    ok10, ok20 = float((t_reach <= 10).float().mean()), float((t_reach <= 20).float().mean())
    print(f"  success 10 s {ok10:.3f}, 20 s {ok20:.3f}, fell {float(out['per_robot']['fell'].float().mean()):.3f}")
    fail = t_reach > 10
    x10 = x[round(10 / dt) - 1]
    edges = 1.0 + 0.3 * np.arange(10)
    print("  missed at 10 s: base x quantiles", quantiles(x10[fail]), "; risers passed (histogram)",
          np.bincount(np.searchsorted(edges, x10[fail].numpy()), minlength=11).tolist())
    on = (x > 1.0) & (x < sc.goal_x) & alive                                      # on the flight
    print(f"  share of the flight time below 0.1 m/s: {float(((v < 0.1) & on).sum() / on.sum()):.3f}; "
          f"mean v_x on the flight {float(v[on].mean()):.3f} m/s")
