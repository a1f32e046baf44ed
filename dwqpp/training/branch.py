"""Branch a run from a checkpoint: a new ``out_dir`` that ``--resume`` continues, optionally with fresh random draws.

    python -m dwqpp.training.branch SRC.pt OUT_DIR [--reseed]

copies the checkpoint to ``OUT_DIR/checkpoint.pt`` and, where ``SRC``'s folder has one, its ``metrics.csv`` (the
resumed trainer drops the rows past the checkpoint's iteration). A resume restores every random generator (the
shuffle, the policy noise, the env, the transforms), so one command repeats a run draw for draw; ``--reseed`` empties
the saved generator states, and the resumed run's generators start from its own ``--seed`` instead: a replicate of
the same schedule with other draws, to measure the spread between branches (docs/experiments.md).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from dwqpp.training.checkpoint import read_state, save_state


def branch_checkpoint(src: Path, out_dir: Path, *, reseed: bool = False) -> Path:
    """Write ``out_dir/checkpoint.pt`` from ``src`` (generator states emptied if ``reseed``); return its path."""
    src, out_dir = Path(src), Path(out_dir)
    if not src.is_file():
        raise FileNotFoundError(f"src: no checkpoint at {src}")
    dst = out_dir / "checkpoint.pt"
    if dst.exists():
        raise FileExistsError(f"out_dir: {dst} exists; resume that run with --resume or choose another out_dir")
    state = read_state(src)
    if "generators" not in state:
        raise ValueError(f"src: {src} is not a training checkpoint (no 'generators' entry)")
    out_dir.mkdir(parents=True, exist_ok=True)
    if reseed:
        state["generators"] = {}
    save_state(state, dst)
    metrics = src.parent / "metrics.csv"
    if metrics.is_file():
        shutil.copyfile(metrics, out_dir / "metrics.csv")
    return dst


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m dwqpp.training.branch", description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("src", type=Path, help="checkpoint to branch from (checkpoint.pt or a kept checkpoint_itNNNNN.pt)")
    p.add_argument("out_dir", type=Path, help="the new run's folder; continue it with --resume --out-dir OUT_DIR")
    p.add_argument("--reseed", action="store_true",
                   help="drop the saved random-generator states: the resumed run draws from its own --seed")
    a = p.parse_args(argv)
    dst = branch_checkpoint(a.src, a.out_dir, reseed=a.reseed)
    print(f"wrote {dst}" + (" (generators reseeded from the resuming run's --seed)" if a.reseed else ""))


if __name__ == "__main__":
    main()
