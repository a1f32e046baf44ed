"""Where a run's terrain curriculum holds its robots: each tile kind's levels, read from a checkpoint.

    python -m dwqpp.training.levels runs/dreamwaqpp/checkpoint.pt [more checkpoints]

Prints, per tile kind of the checkpoint's grid, the number of robots on it, their mean level, the step rise (or
slope, gap) of that mean level, and a histogram over the levels. A run whose stairs-up robots stay on the lowest
levels trains on low steps whatever the grid's top level is.
"""

from __future__ import annotations

import argparse
import math
from collections import Counter
from pathlib import Path

from torch import Tensor

from dwqpp.envs.terrain import TerrainCfg, tile_params
from dwqpp.envs.terrain_curriculum import assign_columns, levels_by_kind
from dwqpp.training.checkpoint import CheckpointError, read_state, resolve_checkpoint
from dwqpp.training.config_io import config_from_dict


def _difficulty(difficulties: tuple[float, ...], level: float) -> float:
    """The difficulty at a fractional level, linear between the two levels around it."""
    lo = min(int(level), len(difficulties) - 1)
    hi = min(lo + 1, len(difficulties) - 1)
    return difficulties[lo] + (difficulties[hi] - difficulties[lo]) * (level - lo)


def _levels(state: dict) -> tuple[TerrainCfg, Tensor, Tensor]:
    """The checkpoint's terrain config, each robot's level [N] and column [N] (the env's ``assign_columns``).

    A run with Ray collection saves the levels of the learner's own env, which never steps: they are the initial
    draws, so they are refused here.
    """
    full = config_from_dict(state["config"])
    if full.collector != "local":
        raise ValueError(f"the checkpoint's run collected with --collector {full.collector}: its terrain levels are "
                         "the learner env's initial draws, not the workers' curriculum")
    levels = state["terrain_levels"].long()                                       # [N]
    return full.env.terrain, levels, assign_columns(levels.numel(), full.env.terrain.num_cols)


def stairs_up_level(state: dict) -> dict[str, float]:
    """The stairs-up robots' mean level in a checkpoint's state and the rise there [cm] (nan without stairs up)."""
    cfg, levels, cols = _levels(state)
    mean = levels_by_kind(levels, cols, cfg.columns).get("stairs_up", float("nan"))
    if math.isnan(mean):
        return {"stairs_up_level": mean, "stairs_up_rise_cm": mean}
    rise = tile_params(cfg, "stairs_up", _difficulty(cfg.difficulties, mean)).step_rise
    return {"stairs_up_level": mean, "stairs_up_rise_cm": 100.0 * rise}


def level_report(path: Path) -> list[str]:
    """The lines printed for one checkpoint (see the module docstring)."""
    state = read_state(path)
    cfg, levels, cols = _levels(state)
    means = levels_by_kind(levels, cols, cfg.columns)
    kind_of = [cfg.columns[c] for c in cols.tolist()]
    lines = [f"{path}: iteration {state['iteration']}, {levels.numel()} robots, {len(cfg.difficulties)} levels",
             f"{'kind':<14} {'robots':>6} {'mean level':>10} {'at the mean':>12}  robots per level 0.."]
    for kind, mean in means.items():
        on = [lv for lv, k in zip(levels.tolist(), kind_of, strict=True) if k == kind]
        hist = Counter(on)
        p = tile_params(cfg, kind, _difficulty(cfg.difficulties, mean)) if on else None
        m = None if p is None else p.measure()
        at = "" if m is None else f"{m[0]} {m[2]} {m[1]}".rstrip()               # "rise 11.4 cm", "slope 0.25"
        lines.append(f"{kind:<14} {len(on):>6} {mean:>10.2f} {at:>12}  "
                     + " ".join(str(hist.get(lv, 0)) for lv in range(len(cfg.difficulties))))
    return lines


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", nargs="+", help="checkpoint files or run folders")
    a = p.parse_args(argv)
    for c in a.checkpoints:
        try:
            print("\n".join(level_report(resolve_checkpoint(c))))
        except (CheckpointError, ValueError) as e:
            raise SystemExit(str(e)) from None


if __name__ == "__main__":
    main()
