"""What the terrain curriculum would do with a checkpoint's robots on one tile kind, level by level.

    python -m dwqpp.evaluation.curriculum_probe runs/dreamwaqpp/checkpoint.pt --kind stairs_up --levels 0 2 4

The checkpoint's own training grid, every robot pinned to tiles of ``--kind`` at one level, one episode of the
training length from each tile's spawn point, the deterministic policy; then the curriculum's rule
(``terrain_curriculum.level_moves``: promoted past half a tile, demoted under half the commanded distance) applied to
each robot's distance, as a reset would. ``--commands training`` keeps the run's command ranges (resampled as in
training), ``straight`` walks every robot at 0.6 m/s with its heading held. ``--physics`` as the protocol's
(``runner.PHYSICS``: randomized without pushes, or nominal). Where ``python -m dwqpp.training.levels`` says where a
run's curriculum holds the robots, this says why: the share each level promotes is what the policy can climb there.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import torch

from dwqpp.envs.terrain import tile_params
from dwqpp.envs.terrain_curriculum import level_moves
from dwqpp.evaluation.runner import PHYSICS, checkpoint_policy, forward_command, hold_heading, protocol_randomization
from dwqpp.training.build import make_env, quadruped
from dwqpp.training.checkpoint import WEIGHTS, CheckpointError, read_policy
from dwqpp.training.config import TrainCfg
from dwqpp.transforms.base import set_evaluation

COMMANDS = ("training", "straight")
STRAIGHT_VX = 0.6          # [m/s], the protocol's stair speed


def probe_cfg(cfg: TrainCfg, *, robots: int, commands: str, physics: str, seconds: float) -> TrainCfg:
    """The run's config with ``robots`` robots, the curriculum off, the probe's commands, physics and episode."""
    if commands not in COMMANDS:
        raise ValueError(f"commands must be one of {COMMANDS}, got {commands!r}")
    env = dataclasses.replace(cfg.env, num_envs=robots, curriculum=False, max_init_level=0, episode_length_s=seconds,
                              randomization=protocol_randomization(cfg.env.randomization, physics))
    if commands == "straight":
        env = dataclasses.replace(env, commands=forward_command(STRAIGHT_VX))
    return dataclasses.replace(cfg, env=env)


@torch.no_grad()
def probe_levels(cfg: TrainCfg, model_state: dict, *, kind: str, levels: list[int], robots: int = 48,
                 commands: str = "training", physics: str = "randomized", seconds: float | None = None,
                 seed: int = 0) -> list[dict]:
    """One episode per robot on ``kind`` tiles at each level; returns one row per level (shares in [0, 1]).

    Row: level, the tile's parameters at that level (``params``; its rise, slope and gap also as numbers), promoted,
    demoted, fell (terminated before the episode's end; a promoted robot that walks on past its tile's edge may drop
    off it and count here too), mean distance [m], mean height gained [m] (highest base height above the spawn's).
    """
    columns = cfg.env.terrain.columns
    on_kind = [c for c, k in enumerate(columns) if k == kind]
    if not on_kind:
        raise ValueError(f"kind: the checkpoint's grid has no {kind!r} column (it has {sorted(set(columns))})")
    top = cfg.env.terrain.num_levels - 1
    if not levels or any(not 0 <= lv <= top for lv in levels):
        raise ValueError(f"levels must be in [0, {top}] (the grid's levels), got {levels}")
    seconds = cfg.env.episode_length_s if seconds is None else seconds
    pcfg = probe_cfg(cfg, robots=robots, commands=commands, physics=physics, seconds=seconds)
    policy = checkpoint_policy(pcfg, model_state)
    env = make_env(pcfg, seed=seed)
    set_evaluation(env)
    base = quadruped(env)
    task, steps = base.task, pcfg.env.max_episode_steps
    cols = torch.tensor(on_kind)[torch.arange(robots) % len(on_kind)]                    # [N]
    rows = []
    for lv in levels:
        task.pin_tiles(torch.full((robots,), lv, dtype=torch.long), cols)
        td = env.reset()
        start_xy, z0 = task.start_xy.clone(), base.sim.qpos()[:, 2].clone()               # [N, 2], [N]
        alive = torch.ones(robots, dtype=torch.bool)
        dist, climb = torch.zeros(robots), torch.zeros(robots)
        for _ in range(steps):
            if commands == "straight":
                hold_heading(base)
            td = env.step(policy(td))
            qpos = base.sim.qpos()
            dist = torch.where(alive, (qpos[:, :2] - start_xy).norm(dim=-1), dist)            # [N], frozen at a fall
            climb = torch.where(alive, torch.maximum(climb, qpos[:, 2] - z0), climb)
            alive &= ~td["next", "terminated"][:, 0]
            td = td["next"]
        cmd_dist = task.commands[:, :2].norm(dim=-1) * seconds                              # [N]
        promote, demote = level_moves(dist, cmd_dist, cfg.env.terrain.tile_size)
        d = cfg.env.terrain.difficulties[lv]
        p = tile_params(cfg.env.terrain, kind, d)
        rows.append({"level": lv, "params": p, "rise_cm": 100 * p.step_rise, "slope": p.slope, "gap_m": p.gap_width,
                     "promoted": promote.float().mean().item(), "demoted": demote.float().mean().item(),
                     "fell": (~alive).float().mean().item(), "distance_m": dist.mean().item(),
                     "climb_m": climb.mean().item()})
    return rows


def format_rows(rows: list[dict]) -> list[str]:
    """The printed table: one line per level."""
    m = rows[0]["params"].measure() if rows else None
    what = "" if m is None else f"{m[0]} [{m[1]}]" if m[1] else m[0]
    lines = [f"{'level':>5} {what:>9} {'promoted':>9} {'demoted':>8} {'fell':>6} {'distance [m]':>13} "
             f"{'height gained [m]':>18}"]
    for r in rows:
        at = "" if m is None else r["params"].measure()[2]
        lines.append(f"{r['level']:>5} {at:>9} {100 * r['promoted']:>8.1f}% {100 * r['demoted']:>7.1f}% "
                     f"{100 * r['fell']:>5.1f}% {r['distance_m']:>13.2f} {r['climb_m']:>18.2f}")
    return lines


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", type=Path, help="a checkpoint file or run folder")
    p.add_argument("--kind", default="stairs_up", help="tile kind of the checkpoint's grid (default stairs_up)")
    p.add_argument("--levels", type=int, nargs="+", default=[0, 2, 4, 6])
    p.add_argument("--robots", type=int, default=48)
    p.add_argument("--commands", choices=COMMANDS, default="training")
    p.add_argument("--physics", choices=PHYSICS, default="randomized")
    p.add_argument("--seconds", type=float, default=None, help="episode length [s] (default: the training's)")
    p.add_argument("--weights", choices=WEIGHTS, default="auto")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--torch-threads", type=int, default=1)
    a = p.parse_args(argv)
    if not 1 <= a.robots <= 4096:
        raise SystemExit(f"--robots must be in [1, 4096], got {a.robots}")
    if a.seconds is not None and not (1.0 <= a.seconds <= 3600.0 and math.isfinite(a.seconds)):
        raise SystemExit(f"--seconds must be in [1, 3600], got {a.seconds}")
    if not a.checkpoint.exists():
        raise SystemExit(f"checkpoint: {a.checkpoint} does not exist")
    try:
        state, cfg, label = read_policy(a.checkpoint, a.weights)
    except (ValueError, CheckpointError) as e:
        raise SystemExit(str(e)) from None
    torch.set_num_threads(a.torch_threads)
    try:
        rows = probe_levels(cfg, state, kind=a.kind, levels=a.levels, robots=a.robots, commands=a.commands,
                            physics=a.physics, seconds=a.seconds, seed=a.seed)
    except ValueError as e:
        raise SystemExit(str(e)) from None
    print(f"{a.checkpoint}: {label} weights, {a.robots} robots per level on {a.kind}, {a.commands} commands, "
          f"{a.physics} physics, one {a.seconds or cfg.env.episode_length_s:g} s episode each")
    print("\n".join(format_rows(rows)))


if __name__ == "__main__":
    main()
