"""Cost per control step of the dwqpp observation pipeline relative to the env step, in one run.

    python benchmarks/transforms.py --num-envs 1024 --steps 40 --threads 2 [--env auto|go1|toy]

The chain is the training pipeline: sensor bias -> point noise -> memory (K = 5), delay -> proprio noise ->
Roll-Drop -> history (H = 5). Steps go through ``step_and_maybe_reset`` (auto-resets included, as in a collector).
Bare-env blocks and chain blocks alternate; medians and the fastest blocks are reported (on a shared machine the
fastest block is the best estimate of the uncontended cost). ``--env auto`` uses the Go1 env when
``dwqpp.envs.quadruped`` builds, else the toy env of ``tests/toy_env.py``; it prints which one ran. Another env
plugs in through :func:`run_benchmark` (a ``(num_envs, seed) -> EnvBase`` factory).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import torch
from torchrl.envs import Compose, EnvBase, TransformedEnv

from dwqpp.transforms.delay import ProprioDelay
from dwqpp.transforms.history import ProprioHistory
from dwqpp.transforms.memory import ExteroceptiveMemory
from dwqpp.transforms.point_noise import PointNoise
from dwqpp.transforms.proprio_noise import ProprioNoise
from dwqpp.transforms.roll_drop import RollDrop
from dwqpp.transforms.sensor_bias import SensorBias

EnvFactory = Callable[[int, int], EnvBase]  # (num_envs, seed) -> env


def go1_factory(num_envs: int, seed: int) -> EnvBase:
    """The Go1 env, ``QuadrupedEnv(replace(QuadrupedCfg(), num_envs=N), seed=seed)``."""
    from dwqpp.envs import quadruped

    return quadruped.QuadrupedEnv(dataclasses.replace(quadruped.QuadrupedCfg(), num_envs=num_envs), seed=seed)


def toy_factory(num_envs: int, seed: int) -> EnvBase:
    """tests/toy_env.py with a 16 x 12 = 192-ray scan (the depth-scan size of docs/reference.md, "Measured costs")."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.toy_env import ToyScanEnv

    return ToyScanEnv(num_envs=num_envs, rays=(16, 12), max_steps=1000, generator=torch.Generator().manual_seed(seed))


def training_chain(seed: int) -> Compose:
    g = [torch.Generator().manual_seed(seed + i) for i in range(5)]
    return Compose(SensorBias(generator=g[0]), PointNoise(generator=g[1]), ExteroceptiveMemory(),
                   ProprioDelay(generator=g[2]), ProprioNoise(generator=g[3]), RollDrop(generator=g[4]),
                   ProprioHistory())


def _timed(fn: Callable, bucket: list[float]) -> Callable:
    def wrapper(*args: object) -> object:
        t0 = time.perf_counter()
        out = fn(*args)
        bucket.append(time.perf_counter() - t0)
        return out

    return wrapper


def _block(env: TransformedEnv, td: object, steps: int, action: torch.Tensor) -> tuple[float, object]:
    t0 = time.perf_counter()
    for _ in range(steps):
        td.set("action", action)
        _, td = env.step_and_maybe_reset(td)
    return (time.perf_counter() - t0) / steps, td


def run_benchmark(factory: EnvFactory, num_envs: int, steps: int, blocks: int = 5, seed: int = 0) -> dict:
    """Median ms per control step: bare env, env + chain, and the time spent inside each transform.

    The transforms' own time (``_step`` and auto-reset ``_reset`` calls, per step) is measured directly, so it is
    robust to a loaded machine; the difference of the two env timings adds TorchRL's handling of the extra keys
    but carries the noise of the env step.
    """
    base = factory(num_envs, seed)
    bare, chained = TransformedEnv(base), TransformedEnv(base, training_chain(seed))
    buckets: dict[str, list[float]] = defaultdict(list)
    for t in chained.transform:
        name = type(t).__name__
        t._step, t._reset = _timed(t._step, buckets[name]), _timed(t._reset, buckets[name])
    action = torch.zeros(chained.action_spec.shape)
    td_bare, td_chain = bare.reset(), chained.reset()
    _block(bare, td_bare, 3, action)                                     # warm-up
    _block(chained, td_chain, 3, action)
    t_bare, t_chain, per_t = [], [], defaultdict(list)
    for _ in range(blocks):
        dt, td_bare = _block(bare, td_bare, steps, action)
        t_bare.append(dt)
        for v in buckets.values():
            v.clear()
        dt, td_chain = _block(chained, td_chain, steps, action)
        t_chain.append(dt)
        for name, v in buckets.items():
            per_t[name].append(sum(v) / steps)
    ms = lambda x: 1e3 * statistics.median(x)  # noqa: E731
    per = {k: ms(v) for k, v in per_t.items()}
    chain_blocks = [sum(v[i] for v in per_t.values()) for i in range(blocks)]
    return {"env_ms": ms(t_bare), "env_chain_ms": ms(t_chain), "chain_ms": sum(per.values()),
            "env_min_ms": 1e3 * min(t_bare), "chain_min_ms": 1e3 * min(chain_blocks), "per_transform_ms": per}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=40, help="steps per timed block")
    ap.add_argument("--blocks", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--env", choices=("auto", "go1", "toy"), default="auto")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    factory, name = toy_factory, "toy (tests/toy_env.py, 192 rays)"
    if args.env in ("auto", "go1"):
        try:
            go1_factory(2, 0).reset()
            factory, name = go1_factory, "Go1 (dwqpp.envs.quadruped)"
        except Exception as err:  # the env is optional while it is being written
            if args.env == "go1":
                raise
            name += f"; Go1 env unavailable: {type(err).__name__}: {err}"
    print(f"env: {name}\nN = {args.num_envs}, torch threads = {torch.get_num_threads()}, "
          f"{args.blocks} x {args.steps} steps per variant")
    r = run_benchmark(factory, args.num_envs, args.steps, args.blocks)
    print(f"env step                   {r['env_ms']:8.2f} ms / step  (fastest block {r['env_min_ms']:.2f})")
    print(f"chain (inside transforms)  {r['chain_ms']:8.2f} ms / step  (fastest block {r['chain_min_ms']:.2f})   "
          f"ratio chain / env = {r['chain_ms'] / r['env_ms']:.3f} (fastest blocks "
          f"{r['chain_min_ms'] / r['env_min_ms']:.3f})")
    for k, v in r["per_transform_ms"].items():
        print(f"    {k:22s} {v:6.2f} ms")
    print(f"env step + chain           {r['env_chain_ms']:8.2f} ms / step   (difference "
          f"{r['env_chain_ms'] - r['env_ms']:+.2f} ms, includes TorchRL key handling and the env's noise)")


if __name__ == "__main__":
    main()
