"""The model card's tables from hand-made protocol results: the stair sweep by rise and run, the other sets by
scenario, and the seed beside its seeds."""

from __future__ import annotations

from dwqpp.evaluation.model_card import model_card, seed_standing, stair_sweep_table
from dwqpp.evaluation.seeds import seed_table


def results(physics: str, success: dict[str, float]) -> dict:
    sweep = [s for s in success if s.startswith("stairs_rise")]
    return {"robots": 4, "seed": 0, "physics": physics,
            "sets": {"locomotion": ["flat"], "stair_sweep": sweep},
            "checkpoints": {"run": {s: {"success_rate": v, "fall_rate": 1 - v, "track_err_mean": 0.1}
                                    for s, v in success.items()}}}


NOMINAL = results("nominal", {"flat": 1.0, "stairs_rise0.10_run0.3": 0.75, "stairs_rise0.15_run0.3": 0.5,
                              "stairs_rise0.10_run0.6": 0.25})
RANDOMIZED = results("randomized", {"flat": 0.5, "stairs_rise0.10_run0.3": 0.0, "stairs_rise0.15_run0.3": 1.0,
                                    "stairs_rise0.10_run0.6": 0.125})


def test_stair_sweep_table_by_rise_and_run() -> None:
    rows = stair_sweep_table({"nominal": NOMINAL, "randomized": RANDOMIZED})
    assert rows[0] == ("| rise | nominal, run 0.3 m | nominal, run 0.6 m | randomized, run 0.3 m | "
                       "randomized, run 0.6 m |")
    assert rows[2] == "| 10 cm | 75.0 | 25.0 | 0.0 | 12.5 |"
    assert rows[3] == "| 15 cm | 50.0 | – | 100.0 | – |"                    # no 15 cm flight with 0.6 m runs
    assert stair_sweep_table({"nominal": results("nominal", {"flat": 1.0})}) == []


def test_seed_standing_and_card() -> None:
    other = results("nominal", {"flat": 0.5, "stairs_rise0.10_run0.3": 0.25, "stairs_rise0.15_run0.3": 0.5,
                                "stairs_rise0.10_run0.6": 0.75})
    tables = {"nominal": seed_table({3: NOMINAL, 4: other})}
    standing = seed_standing({"nominal": NOMINAL}, tables, 3)
    assert standing[0] == "This run is seed 3."
    assert "| stairs_rise0.10_run0.3 | nominal | 75.0 | 50.0 (25.0-75.0) | 3, 4 |" in standing
    config = {"seed": 3, "blind": False, "schedule": ({"name": "walk", "until": 10, "flags": ()},
                                                     {"name": "stairs", "until": 20, "flags": ("--ppo.lr", "3e-4")})}
    card = model_card("x", policy="DreamWaQ++ on the Go1", command="python r.py", config=config,
                      state={"iteration": 20, "frames": 2048, "wall_s": 5400.0},
                      health={"skipped_steps": 0.0, "guard_stops": 2.0, "nonfinite_resets": 1.0,
                              "stairs_up_level": 1.5, "stairs_up_rise_cm": 8.67},
                      by_physics={"nominal": NOMINAL}, seeds=tables, pair="y")
    assert "Trained with `python r.py`: 20 iterations, 2,048 frames, 1.50 h" in card and "`checkpoints/y/`" in card
    assert "| walk | 10 | `(the preset)` |" in card and "| stairs | 20 | `--ppo.lr 3e-4` |" in card
    assert ("0 minibatch steps skipped on a non-finite loss, 2 updates stopped by the trust-region guard, 1 robots "
            "reset") in card
    assert "held the stairs-up robots at mean level 1.50, a rise of 8.7 cm." in card
    assert "| flat | nominal | 100.0 | 0.0 | 0.100 |" in card and "| 10 cm | 75.0 | 25.0 |" in card
