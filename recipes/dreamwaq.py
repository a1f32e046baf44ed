"""Train the blind DreamWaQ baseline, or any ablation of the paper's table, with the DreamWaQ++ pipeline.

    python recipes/dreamwaq.py                                  # blind DreamWaQ (no exteroception), same schedule
    python recipes/dreamwaq.py --ablation no_memory             # DreamWaQ++ without the exteroceptive memory
    python recipes/dreamwaq.py --ablation implicit_memory       # ... with an LSTM "implicit memory" encoder
    python recipes/dreamwaq.py --ablation no_fusion             # ... with z^pe = z^p ++ z^e (no mixer)
    python recipes/dreamwaq.py --ablation no_contrastive        # ... without Eq. 12
    python recipes/dreamwaq.py --ablation no_versatility        # ... without Eq. 13-14
    python recipes/dreamwaq.py --preset smoke --help            # every other field, as recipes/dreamwaqpp.py
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import tyro

from dwqpp.training.checkpoint import CheckpointError
from dwqpp.training.config import TrainCfg
from dwqpp.training.presets import DEFAULT_PRESET, PRESETS
from dwqpp.training.schedule import ScheduleError, train_command
from dwqpp.training.trainer import SetupError
from dwqpp.training.variants import ABLATIONS, apply_ablation


def parse(argv: list[str]) -> TrainCfg:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--preset", choices=sorted(PRESETS), default=DEFAULT_PRESET)
    pre.add_argument("--ablation", choices=ABLATIONS, default="blind")
    known, rest = pre.parse_known_args(argv)
    base = apply_ablation(PRESETS[known.preset](), known.ablation)
    base = dataclasses.replace(base, out_dir=base.out_dir.replace("dreamwaqpp", f"dreamwaq_{known.ablation}")
                               if base.out_dir == "runs/dreamwaqpp" else f"{base.out_dir}_{known.ablation}")
    return tyro.cli(TrainCfg, default=base, args=rest,
                    description=__doc__ + f"\n--preset {{{','.join(sorted(PRESETS))}}}: the defaults the flags "
                                        f"below start from; --ablation {{{','.join(ABLATIONS)}}} (this help shows "
                                        f"{known.preset}, {known.ablation})")


if __name__ == "__main__":
    try:                                         # the phases of a preset's schedule (the default), or one run
        print("\n".join(train_command(parse, sys.argv[1:])))
    except (CheckpointError, ScheduleError, SetupError) as e:
        raise SystemExit(str(e)) from None
