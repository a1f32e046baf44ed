"""Average the weights of several checkpoints of one run into one checkpoint (post-hoc weight averaging).

    python recipes/average.py runs/x/checkpoint_it02000.pt runs/x/checkpoint_it02100.pt runs/x/checkpoint.pt \
        --out runs/x/average.pt

The result loads like any checkpoint in evaluate / export / play; its config and schedules are the last input's
(``dwqpp/training/averaging.py: average_checkpoints``). Use the checkpoints of one run (``--keep-every`` keeps them).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from dwqpp.training.averaging import average_checkpoints


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", type=Path, nargs="+")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args()
    missing = [str(c) for c in a.checkpoints if not c.exists()]
    if missing:
        raise SystemExit(f"checkpoints do not exist: {missing}")
    if a.out.resolve() in {c.resolve() for c in a.checkpoints}:
        raise SystemExit(f"--out {a.out} is one of the inputs")
    try:
        state = average_checkpoints(a.checkpoints)
    except ValueError as e:
        raise SystemExit(str(e)) from None
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_suffix(a.out.suffix + ".tmp")
    torch.save(state, tmp)
    tmp.replace(a.out)
    print(f"wrote {a.out}: the mean of iterations {[it for _, it in state['averaged_from']]}")


if __name__ == "__main__":
    main()
