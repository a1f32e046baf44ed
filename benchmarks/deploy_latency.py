"""Latency of the robot-side runtime per policy step: input checks, o^p, history, SE(3) memory and the ONNX policy.

    python benchmarks/deploy_latency.py                 # the released DreamWaQ++ and blind exports, one robot

Exports each released checkpoint to a temporary folder, builds ``dwqpp.deploy.Runtime`` with one onnxruntime
thread, and times ``--steps`` calls of ``Runtime.step`` with a new point cloud every 5th step (10 Hz at 50 Hz),
the process pinned to one core. Prints the median and the 99th percentile per step.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from dwqpp.deploy import Runtime
from dwqpp.training.checkpoint import read_policy
from dwqpp.training.export import export

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=2000)
    a = p.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {0})
    rng = np.random.default_rng(0)
    print(f"{'export':>16} {'median':>9} {'p99':>9}   [ms per step, one core]")
    for name in ("dreamwaqpp", "dreamwaq_blind"):
        state, cfg, _ = read_policy(ROOT / "checkpoints" / name)
        with tempfile.TemporaryDirectory() as d:
            export(cfg, state, Path(d))
            rt = Runtime(d, threads=1)
            P = max(rt.points_per_scan, 1)
            times = []
            for k in range(a.steps + 50):
                q = rt.q0[None] + 0.05 * rng.standard_normal((1, 12)).astype(np.float32)
                pts = (np.float32([1.0, 0.0, -0.3]) + 0.1 * rng.standard_normal((1, P, 3))).astype(np.float32)
                t0 = time.perf_counter()
                rt.step(q, np.zeros((1, 12)), np.float32([[1, 0, 0, 0]]), np.zeros((1, 3)), np.float32([[0.5, 0, 0]]),
                        now=k * rt.dt, points=pts if k % 5 == 0 and rt.extero else None)
                if k >= 50:                                  # after the warm-up
                    times.append(time.perf_counter() - t0)
            t = np.array(times) * 1e3
            print(f"{name:>16} {np.median(t):>9.3f} {np.percentile(t, 99):>9.3f}")


if __name__ == "__main__":
    main()
