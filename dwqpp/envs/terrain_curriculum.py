"""Game-inspired terrain curriculum (legged_gym ``_update_terrain_curriculum``), pure torch.

Parameters: docs/reference.md, "Terrain curriculum".

Each robot holds a terrain level (grid row, difficulty) and a column (tile kind). At its reset a robot that walked
more than half a tile is promoted, one that walked less than half its commanded distance is demoted, a robot that
passes the top level is sent to a random level, and levels never go below 0.
"""

from __future__ import annotations

import torch
from torch import Tensor


def update_levels(
    levels: Tensor,
    distance: Tensor,
    command_distance: Tensor,
    tile_size: float,
    num_levels: int,
    *,
    generator: torch.Generator,
) -> Tensor:
    """l' = l + [dist > tile/2] - [dist < 0.5·‖cmd_xy‖·T_ep and not promoted]; l' >= num_levels -> U{0..num_levels-1}.

    Args:
        levels: [N] int64 current levels of the robots being reset.
        distance: [N] planar distance walked from the spawn point this episode [m].
        command_distance: [N] ‖cmd_xy‖ · episode_length_s, the distance the command asked for [m].
        tile_size: tile side [m]; promotion needs more than half of it (reaching the tile edge from its centre).
        num_levels: number of levels; valid levels are 0 .. num_levels - 1.
        generator: draws the random level of robots that pass the top level.

    Returns:
        [N] int64 new levels, in [0, num_levels).
    """
    promote, demote = level_moves(distance, command_distance, tile_size)
    new = levels + promote.long() - demote.long()  # [N]
    rand = torch.randint(0, num_levels, new.shape, generator=generator, device=generator.device).to(new.device)
    return torch.where(new >= num_levels, rand, new.clamp(min=0))


def level_moves(distance: Tensor, command_distance: Tensor, tile_size: float) -> tuple[Tensor, Tensor]:
    """The rule's verdict on episodes: promote = dist > tile/2, demote = dist < 0.5·‖cmd_xy‖·T_ep and not promoted.

    Args: as :func:`update_levels` (distance [N], command_distance [N] in m, tile_size in m).

    Returns:
        promote [N] bool, demote [N] bool (never both).
    """
    promote = distance > 0.5 * tile_size  # [N] bool
    demote = (distance < 0.5 * command_distance) & ~promote
    return promote, demote


def initial_levels(num_envs: int, max_init_level: int, num_levels: int, *, generator: torch.Generator) -> Tensor:
    """l_0 ~ U{0..min(max_init_level, num_levels - 1)} (legged_gym ``max_init_terrain_level``). Returns [N] int64."""
    if max_init_level < 0:
        raise ValueError(f"max_init_level must be >= 0, got {max_init_level}")
    top = min(max_init_level, num_levels - 1)
    return torch.randint(0, top + 1, (num_envs,), generator=generator, device=generator.device)


def assign_columns(num_envs: int, num_cols: int, device: torch.device | str = "cpu") -> Tensor:
    """Column of each robot, dealt round-robin: col_n = n mod num_cols (the env's rule; legged_gym uses
    floor(n · num_cols / N), the same counts per column). Returns [N] int64."""
    if num_envs < 1 or num_cols < 1:
        raise ValueError(f"num_envs and num_cols must be >= 1, got {num_envs}, {num_cols}")
    return torch.arange(num_envs, device=device) % num_cols


def spawn_origins(tile_origins: Tensor, levels: Tensor, cols: Tensor) -> Tensor:
    """Spawn points of robots: tile_origins [L, C_tiles, 3] gathered at (levels [N], cols [N]) -> [N, 3]."""
    return tile_origins[levels, cols]


def levels_by_kind(levels: Tensor, cols: Tensor, columns: tuple[str, ...]) -> dict[str, float]:
    """Mean curriculum level of the robots on each tile kind: where the curriculum holds, say, the stairs-up robots.

    Args:
        levels: [N] int64 current level of each robot.
        cols: [N] int64 grid column of each robot.
        columns: the kind of each grid column (``TerrainCfg.columns``).

    Returns:
        kind -> mean level over the robots whose column has that kind, for every kind in ``columns`` (nan for a kind
        no robot is on).
    """
    kinds = sorted(set(columns))
    kind_of = torch.tensor([kinds.index(k) for k in columns], device=cols.device)[cols]  # [N]
    out = {}
    for i, kind in enumerate(kinds):
        mask = kind_of == i
        out[kind] = float(levels[mask].float().mean()) if bool(mask.any()) else float("nan")
    return out
