r"""Compare training runs at equal wall time of a quiet machine: mean, min and max over the seeds of each group.

    python recipes/compare_runs.py --group e5 runs/exp_epochs/e5_s0 runs/exp_epochs/e5_s1 --s-per-iteration 6.1 \
        --group e2 runs/exp_epochs/e2_s0 runs/exp_epochs/e2_s1 --s-per-iteration 3.6 --minutes 10 15 20

A run's own clock counts whatever else shared the machine; the computation of an iteration does not. So each
group's budget of M minutes is converted to iterations with the s/iteration measured for its schedule on a quiet
machine (``benchmarks/train_iteration.py``), and each run is read at that iteration (``metrics.csv``, mean over the
``--window`` iterations ending there; ``dwqpp.training.curve.metrics_at``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dwqpp.training.curve import metrics_at

KEYS = ("reward_per_step", "track_err_xy", "episode_length", "terrain_level", "falls")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--group", nargs="+", action="append", required=True, metavar=("NAME", "RUN"),
                   help="a name, then the run folders (one per seed) of that group")
    p.add_argument("--s-per-iteration", type=float, action="append", required=True,
                   help="quiet-machine seconds per iteration of each group, in the order of --group")
    p.add_argument("--minutes", type=float, nargs="+", default=[20.0])
    p.add_argument("--window", type=int, default=10)
    a = p.parse_args()
    if len(a.s_per_iteration) != len(a.group):
        raise SystemExit(f"give one --s-per-iteration per --group ({len(a.group)}), got {len(a.s_per_iteration)}")
    for name, *runs in a.group:
        if not runs:
            raise SystemExit(f"--group {name} names no run folder")
        for r in runs:
            if not (Path(r) / "metrics.csv").exists():
                raise SystemExit(f"{r}: no metrics.csv (is it a run folder?)")
    print(f"{'minutes':>7} {'group':>8} {'iteration':>9} " + " ".join(f"{k + ' mean [min, max]':>34}" for k in KEYS))
    for minutes in a.minutes:
        for (name, *runs), spi in zip(a.group, a.s_per_iteration, strict=True):
            it = int(minutes * 60 / spi)
            try:
                rows = [metrics_at(Path(r) / "metrics.csv", it, KEYS, a.window) for r in runs]
            except ValueError as e:
                raise SystemExit(str(e)) from None
            cells = []
            for k in KEYS:
                v = [row[k] for row in rows]
                cells.append(f"{sum(v) / len(v):>12.4f} [{min(v):>8.4f}, {max(v):>8.4f}]")
            print(f"{minutes:>7.0f} {name:>8} {it:>9d} " + " ".join(f"{c:>34}" for c in cells))


if __name__ == "__main__":
    main()
