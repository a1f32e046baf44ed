"""Learning-curve plot of a run's ``metrics.csv``."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

PANELS = (("reward_per_step", "reward / step"), ("track_err_xy", "xy tracking error [m/s]"),
          ("episode_length", "episode length [steps]"), ("terrain_level", "terrain level"))


def plot_learning_curve(metrics_csv: Path, png: Path) -> None:
    """Four panels against wall time [min]: reward per step, tracking error, episode length, terrain level (all
    robots, and the stairs-up robots where ``metrics.csv`` has their column)."""
    with Path(metrics_csv).open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{metrics_csv} has no rows")
    t = [float(r["wall_s"]) / 60 for r in rows]
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)

    def values(key: str) -> list[float]:
        return [float(r[key]) if r.get(key) not in (None, "", "nan") else float("nan") for r in rows]

    for ax, (key, label) in zip(axes.ravel(), PANELS, strict=True):
        ax.plot(t, values(key), lw=1, label="all robots")
        if key == "terrain_level" and "level_stairs_up" in rows[-1]:       # where the stairs-up robots are held
            ax.plot(t, values("level_stairs_up"), lw=1, label="stairs up")
            ax.legend(fontsize=7)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("wall time [min]")
    fig.suptitle(f"{Path(metrics_csv).parent.name}: {rows[-1]['iteration']} iterations, {rows[-1]['frames']} frames")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def metrics_at(metrics_csv: Path, iteration: int, keys: tuple[str, ...], window: int = 10) -> dict[str, float]:
    """Mean of ``keys`` over the ``window`` iterations of a run ending at ``iteration`` (inclusive).

    Raises ``ValueError`` naming the file when the run has not reached ``iteration`` or lacks a key.
    """
    with Path(metrics_csv).open() as f:
        rows = [r for r in csv.DictReader(f) if iteration - window < int(r["iteration"]) <= iteration]
    if len(rows) < window:
        raise ValueError(f"{metrics_csv}: has {len(rows)} of the {window} iterations ending at {iteration}; "
                         "train it further or ask for an earlier budget")
    missing = [k for k in keys if k not in rows[0]]
    if missing:
        raise ValueError(f"{metrics_csv}: no column {missing}")
    return {k: sum(float(r[k]) for r in rows) / len(rows) for k in keys}
