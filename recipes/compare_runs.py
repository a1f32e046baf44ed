r"""Compare training runs at equal wall time of a quiet machine (or at equal frames): mean, min and max over the
seeds of each group.

    python recipes/compare_runs.py --group e5 runs/exp_epochs/e5_s0 runs/exp_epochs/e5_s1 --s-per-iteration 6.1 \
        --group e2 runs/exp_epochs/e2_s0 runs/exp_epochs/e2_s1 --s-per-iteration 3.6 --minutes 10 15 20
    python recipes/compare_runs.py --group fp32 RUN RUN --group bf16 RUN RUN --iterations 100 200   # equal frames

A run's own clock counts whatever else shared the machine; the computation of an iteration does not. So each
group's budget of M minutes is converted to iterations with the s/iteration measured for its schedule on a quiet
machine (``benchmarks/train_iteration.py``), and each run is read at that iteration (``metrics.csv``, mean over the
``--window`` iterations ending there; ``dwqpp.training.curve.metrics_at``). ``--iterations`` reads every group at
the same iterations instead (equal frames where the groups share the frames per iteration); ``--keys`` picks the
``metrics.csv`` columns.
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
    p.add_argument("--s-per-iteration", type=float, action="append", default=[],
                   help="quiet-machine seconds per iteration of each group, in the order of --group")
    p.add_argument("--minutes", type=float, nargs="+", default=[20.0])
    p.add_argument("--iterations", type=int, nargs="+", default=None,
                   help="read every group at these iterations (no --s-per-iteration, no --minutes)")
    p.add_argument("--keys", nargs="+", default=list(KEYS), help=f"metrics.csv columns (default: {' '.join(KEYS)})")
    p.add_argument("--window", type=int, default=10)
    a = p.parse_args()
    if a.iterations is not None and a.s_per_iteration:
        raise SystemExit("--iterations reads every group at the same iterations: leave out --s-per-iteration")
    if a.iterations is None and len(a.s_per_iteration) != len(a.group):
        raise SystemExit(f"give one --s-per-iteration per --group ({len(a.group)}), got {len(a.s_per_iteration)}")
    for name, *runs in a.group:
        if not runs:
            raise SystemExit(f"--group {name} names no run folder")
        for r in runs:
            if not (Path(r) / "metrics.csv").exists():
                raise SystemExit(f"{r}: no metrics.csv (is it a run folder?)")
    keys = tuple(a.keys)
    if a.iterations is None:   # (label, iteration per group) at each budget
        points = [(f"{m:.0f}", [int(m * 60 / spi) for spi in a.s_per_iteration]) for m in a.minutes]
    else:
        points = [("equal", [it] * len(a.group)) for it in a.iterations]
    budget = "minutes" if a.iterations is None else "budget"
    print(f"{budget:>7} {'group':>8} {'iteration':>9} " + " ".join(f"{k + ' mean [min, max]':>34}" for k in keys))
    for label, its in points:
        for (name, *runs), it in zip(a.group, its, strict=True):
            try:
                rows = [metrics_at(Path(r) / "metrics.csv", it, keys, a.window) for r in runs]
            except ValueError as e:
                raise SystemExit(str(e)) from None
            cells = []
            for k in keys:
                v = [row[k] for row in rows]
                cells.append(f"{sum(v) / len(v):>12.4f} [{min(v):>8.4f}, {max(v):>8.4f}]")
            print(f"{label:>7} {name:>8} {it:>9d} " + " ".join(f"{c:>34}" for c in cells))


if __name__ == "__main__":
    main()
