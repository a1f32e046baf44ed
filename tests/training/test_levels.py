"""Where the curriculum holds the stairs-up robots, from a checkpoint's state: a hand-computed case."""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch

from dwqpp.training.config import TrainCfg
from dwqpp.training.config_io import config_to_dict
from dwqpp.training.levels import stairs_up_level


def test_stairs_up_level_hand_case() -> None:
    """The default grid: 16 columns, stairs up on columns 7-9; rises 5-27 cm over 10 levels (22/9 cm per level)."""
    levels = torch.zeros(32, dtype=torch.long)
    levels[[7, 8, 9]] = 1                       # robots 7-9 and 23-25 are on columns 7-9
    levels[[23, 24, 25]] = 2
    state = {"config": config_to_dict(TrainCfg()), "terrain_levels": levels}
    out = stairs_up_level(state)
    assert out["stairs_up_level"] == pytest.approx(1.5)
    assert out["stairs_up_rise_cm"] == pytest.approx(5.0 + 22.0 * 1.5 / 9)      # 8.67 cm
    cfg = TrainCfg()
    terrain = dataclasses.replace(cfg.env.terrain, tile_types=("flat",), proportions=(1.0,))
    flat = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, terrain=terrain))
    assert math.isnan(stairs_up_level({"config": config_to_dict(flat), "terrain_levels": levels})["stairs_up_level"])
