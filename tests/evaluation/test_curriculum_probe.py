"""The curriculum probe on the released checkpoint: low stairs promote, the grid's top level does not."""

from __future__ import annotations

from pathlib import Path

import pytest

from dwqpp.evaluation.curriculum_probe import format_rows, main, probe_levels
from dwqpp.training.checkpoint import read_policy

ROOT = Path(__file__).resolve().parents[2]
RELEASED = ROOT / "checkpoints" / "dreamwaqpp"


def test_released_checkpoint_promotes_on_low_stairs_and_not_at_the_top() -> None:
    state, cfg, _ = read_policy(RELEASED)
    top = cfg.env.terrain.num_levels - 1
    rows = probe_levels(cfg, state, kind="stairs_up", levels=[0, top], robots=12, commands="straight",
                        physics="nominal", seconds=10.0)
    low, high = rows
    assert low["rise_cm"] < high["rise_cm"]
    # the released policy climbs its lowest training stairs (7 cm) and not its top ones (16 cm: 0 % of the protocol's
    # 15 cm flight with nominal physics, checkpoints/dreamwaqpp/README.md)
    assert low["promoted"] >= 0.75 and high["promoted"] <= 0.25, rows
    assert low["climb_m"] > high["climb_m"]
    for r in rows:
        assert 0.0 <= r["promoted"] + r["demoted"] <= 1.0 and 0.0 <= r["fell"] <= 1.0
    lines = format_rows(rows)
    assert len(lines) == 3 and "rise [cm]" in lines[0]


def test_probe_refuses_a_kind_or_level_the_grid_lacks() -> None:
    state, cfg, _ = read_policy(RELEASED)
    with pytest.raises(ValueError, match="kind: the checkpoint's grid has no 'ramp' column"):
        probe_levels(cfg, state, kind="ramp", levels=[0])
    with pytest.raises(ValueError, match=r"levels must be in \[0, 9\]"):
        probe_levels(cfg, state, kind="stairs_up", levels=[10])
    with pytest.raises(SystemExit, match="--robots must be in"):
        main([str(RELEASED), "--robots", "0"])
    with pytest.raises(SystemExit, match="does not exist"):
        main([str(ROOT / "no_such_checkpoint.pt")])
