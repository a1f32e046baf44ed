"""The env step with three casts of the backend's float64 readouts to float32 tensors, interleaved in one run on
one env (torch's default threads): ``backend._f32`` now (torch's cast, NumPy's for read-only views), NumPy's for
all, and ``torch.from_numpy(a).to(torch.float32)`` for all (the earlier cast; it warns on the read-only views).

    python benchmarks/readout_cast.py --num-envs 1024 --rounds 6 --steps 20
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import torch

from dwqpp.envs import backend
from dwqpp.envs.quadruped import QuadrupedCfg, QuadrupedEnv
from dwqpp.envs.terrain import TerrainCfg

CASTS = {
    "now": backend._f32,                                                   # torch's cast, NumPy's for read-only views
    "numpy": lambda a: torch.from_numpy(a.astype(np.float32)),            # NumPy's for all
    "before": lambda a: torch.from_numpy(a).to(torch.float32),            # torch's for all (warns on read-only)
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--num-envs", type=int, default=1024)
    p.add_argument("--rounds", type=int, default=6)
    p.add_argument("--steps", type=int, default=20)
    a = p.parse_args()
    warnings.filterwarnings("ignore", message="The given NumPy array is not writable")
    terrain = TerrainCfg()
    env = QuadrupedEnv(QuadrupedCfg(num_envs=a.num_envs, camera=True, nthread=2, terrain=terrain,
                                    max_init_level=terrain.num_levels - 1), seed=0)
    g = torch.Generator().manual_seed(0)
    td = env.reset()
    totals = dict.fromkeys(CASTS, 0.0)
    for r in range(a.rounds + 1):                       # round 0 warms up
        for name, cast in CASTS.items():
            backend._f32 = cast
            t0 = time.perf_counter()
            for _ in range(a.steps):
                td["action"] = 0.3 * torch.randn(a.num_envs, 12, generator=g)
                td = env.step(td)["next"]
                if td["done"].any():
                    td = env.reset(td.set("_reset", td["done"]))
            if r > 0:
                totals[name] += time.perf_counter() - t0
    steps = a.rounds * a.steps * a.num_envs
    for name, t in totals.items():
        print(f"{name:7s} {steps / t:8.0f} robot-steps/s  ({t / (a.rounds * a.steps) * 1e3:.1f} ms per env step)")
    base = totals["before"]
    for name in ("now", "numpy"):
        print(f"throughput {name} / before: {base / totals[name]:.3f}x (N = {a.num_envs}, torch threads "
              f"{torch.get_num_threads()})")


if __name__ == "__main__":
    main()
