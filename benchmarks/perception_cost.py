"""What a larger exteroception costs per training iteration: more rays per scan against a longer memory.

    python benchmarks/perception_cost.py                  # the CPU preset's sizes, two alternating repeats
    python benchmarks/perception_cost.py --repeats 3 --iterations 6

Rows, each the trainer of the CPU preset (fused, compiled update) with one perception size, built from the same
seed, timed over ``--iterations`` iterations after one warm-up iteration (``train_iteration.time_training``); the
rows alternate ``--repeats`` times so that a drift of the host's speed shows as spread, not as a difference:
- 16 x 5: the preset (4 x 4 rays per scan, K = 5 scans: 80 memory points);
- 32 x 5: ``--env.sensor.rows 8`` (160 points, twice the rays);
- 16 x 10: ``--obs.memory.num-scans 10 --context.memory-scans 10`` (160 points, 1 s of memory).
The last line gives each row's mean s/iteration relative to the preset's.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile

from train_iteration import time_training

from dwqpp.training.presets import PRESETS


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--iterations", type=int, default=4)
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--torch-threads", type=int, default=2)
    args = p.parse_args()
    base = PRESETS["cpu"]()
    out = tempfile.mkdtemp(prefix="dwqpp_bench_perception_")
    sized = {
        "16 x 5": base,
        "32 x 5": dataclasses.replace(base, env=dataclasses.replace(
            base.env, sensor=dataclasses.replace(base.env.sensor, rows=8))),
        "16 x 10": dataclasses.replace(base, obs=dataclasses.replace(
            base.obs, memory=dataclasses.replace(base.obs.memory, num_scans=10)),
            context=dataclasses.replace(base.context, memory_scans=10)),
    }
    times: dict[str, list[float]] = {k: [] for k in sized}
    print(f"{'rays x scans':>13} {'repeat':>6} {'s/iteration':>12} {'collection':>11}")
    for rep in range(args.repeats):
        for name, cfg in sized.items():
            cfg = dataclasses.replace(cfg, iterations=args.iterations + 1, checkpoint_every=10_000,
                                      torch_threads=args.torch_threads, out_dir=f"{out}/{rep}_{name.replace(' ', '')}")
            s, share = time_training(cfg, args.iterations)
            times[name].append(s)
            print(f"{name:>13} {rep:>6} {s:>12.2f} {100 * share:>10.0f}%", flush=True)
    ref = sum(times["16 x 5"]) / len(times["16 x 5"])
    print("relative to 16 x 5: " + ", ".join(f"{k} {sum(v) / len(v) / ref:.2f}x" for k, v in times.items()))


if __name__ == "__main__":
    main()
