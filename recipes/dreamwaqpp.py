"""Train DreamWaQ++ on a simulated Go1 (env -> observation pipeline -> encoders -> losses -> collector -> PPO).

    python recipes/dreamwaqpp.py                      # the default schedule to 27 cm stairs (again: continue it)
    python recipes/dreamwaqpp.py --max-minutes 120    # ... stopping cleanly once the run has trained two hours
    python recipes/dreamwaqpp.py --preset smoke       # about a minute
    python recipes/dreamwaqpp.py --preset cpu --iterations 300   # one phase (the schedule's first), for experiments
    python recipes/dreamwaqpp.py --preset cpu --resume           # continue such a run
    python recipes/dreamwaqpp.py --preset lineage     # the released checkpoint's five phases, as one schedule
    python recipes/dreamwaqpp.py --preset large       # paper-sized
    python recipes/dreamwaqpp.py --help               # every field, e.g. --env.num-envs 1024 --ppo.lr 3e-4
"""

from __future__ import annotations

import argparse
import sys

import tyro

from dwqpp.training.checkpoint import CheckpointError
from dwqpp.training.config import TrainCfg
from dwqpp.training.presets import DEFAULT_PRESET, PRESETS
from dwqpp.training.schedule import ScheduleError, train_command
from dwqpp.training.trainer import SetupError, Trainer, summary


def parse(argv: list[str], default: TrainCfg | None = None) -> TrainCfg:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--preset", choices=sorted(PRESETS), default=DEFAULT_PRESET)
    known, rest = pre.parse_known_args(argv)
    base = default if default is not None else PRESETS[known.preset]()
    return tyro.cli(TrainCfg, default=base, args=rest,
                    description=__doc__ + f"\n--preset {{{','.join(sorted(PRESETS))}}}: the defaults the flags "
                                        f"below start from (this help shows {known.preset}'s)")


def main(cfg: TrainCfg) -> None:
    try:
        trainer = Trainer(cfg)                   # a resume's checkpoint is read and checked here
    except (CheckpointError, SetupError) as e:
        raise SystemExit(str(e)) from None
    print(summary(trainer, trainer.run()))


if __name__ == "__main__":
    try:                                         # the phases of a preset's schedule (the default), or one run
        print("\n".join(train_command(parse, sys.argv[1:])))
    except (CheckpointError, ScheduleError, SetupError) as e:
        raise SystemExit(str(e)) from None
