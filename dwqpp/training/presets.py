"""Named configs for the recipes (``--preset NAME``); a preset with a schedule is a run in declared phases.

``paper`` (the recipes' default) trains from scratch to the paper's training range (stairs to 27 cm, both runs of the
grid, slopes, discrete obstacles, gaps) in six phases. ``cpu`` has its first phase's settings as one run, for
experiments that set their own ``--iterations``; ``lineage`` is the released checkpoint's five phases; ``large`` is
paper-sized for a GPU. The schedules and the reasons for each phase: ``docs/training.md``.
"""

from __future__ import annotations

import dataclasses

from dwqpp.envs.terrain import TerrainCfg
from dwqpp.modules.actor_critic import ActorCriticCfg
from dwqpp.modules.context import ContextCfg
from dwqpp.training.config import Phase, TrainCfg


def cpu_preset() -> TrainCfg:
    """512 robots on the full curriculum grid, sized for a 2-core CPU, one phase (docs/experiments.md)."""
    return TrainCfg()


def smoke_preset() -> TrainCfg:
    """About a minute: few robots, a small terrain, a handful of iterations. For checking an install."""
    terrain = TerrainCfg(num_levels=2, num_cols=4, tile_size=4.0, border_size=1.0, platform_size=1.0)
    return dataclasses.replace(
        TrainCfg(), env=dataclasses.replace(TrainCfg().env, num_envs=64, terrain=terrain), iterations=5,
        checkpoint_every=2, ppo=dataclasses.replace(TrainCfg().ppo, compile=False),   # a minute: no compile
        out_dir="runs/smoke",
    )


def stairs_preset() -> TrainCfg:
    """Phase 4 of ``checkpoints/dreamwaqpp/``'s lineage (its model card): ``--preset stairs --resume`` after the CPU
    preset.

    On top of the CPU preset: 6 of 16 columns stairs-up (flat and rough keep theirs), first stair level 2 cm, yaw-rate
    commands within +-0.25 rad/s (straighter paths out of the stair pits), and a foot-clearance cost 1,000x DreamWaQ's
    (-10) measured against the riser 0.1 m ahead of each moving foot (``RewardCfg.foot_clearance_lookahead``): the
    gait learned with DreamWaQ's term swung its hind feet 4-5 cm high on average, and a stalled robot stood with a
    foot pressed against a riser (``docs/experiments.md``).
    """
    base = cpu_preset()
    env = base.env
    terrain = dataclasses.replace(env.terrain, proportions=(0.0625, 0.125, 0.0625, 0.0625, 0.375, 0.1875, 0.0625,
                                                             0.0625), min_step_height=0.02)
    rewards = dataclasses.replace(env.rewards, foot_clearance=-10.0, foot_clearance_lookahead=0.1)
    commands = dataclasses.replace(env.commands, yaw_rate=(-0.25, 0.25))
    return dataclasses.replace(base, env=dataclasses.replace(env, terrain=terrain, rewards=rewards, commands=commands),
                               iterations=3000)     # out_dir as the CPU preset's: --resume continues its run


# The released checkpoint's stairs phases as flags (its model card; docs/experiments.md, "The lineage of the released
# checkpoint"): a stairs-heavy grid from 2 cm, straighter commands, then the foot-clearance cost and its look-ahead
STAIRS_GRID = ("--env.terrain.proportions", "0.0625", "0.125", "0.0625", "0.0625", "0.375", "0.1875", "0.0625",
               "0.0625", "--env.commands.yaw-rate", "-0.25", "0.25")
CLEARANCE_5 = ("--env.rewards.foot-clearance", "-5.0", "--env.rewards.foot-clearance-lookahead", "0.1")
LINEAGE = (
    Phase(name="walk", until=424),
    Phase(name="stairs, clearance -5", until=675,
          flags=(*STAIRS_GRID, "--env.terrain.min-step-height", "0.02", "--env.rewards.foot-clearance", "-5.0")),
    Phase(name="clearance look-ahead", until=1025,
          flags=(*STAIRS_GRID, "--env.terrain.min-step-height", "0.02", *CLEARANCE_5)),
    Phase(name="clearance -10", until=1575,
          flags=(*STAIRS_GRID, "--env.terrain.min-step-height", "0.02", "--env.rewards.foot-clearance", "-10.0",
                 "--env.rewards.foot-clearance-lookahead", "0.1")),
    Phase(name="7-16 cm, lr 3e-4, average", until=2027,
          flags=(*STAIRS_GRID, "--env.terrain.min-step-height", "0.07", "--env.terrain.max-step-height", "0.16",
                 *CLEARANCE_5, "--ppo.lr", "3e-4", "--ppo.ema-decay", "0.99", "--keep-every", "100")),
)

# The default schedule: the lineage's first four phases, then the paper's stair range (7-27 cm: levels 0-9 at 7.0,
# 9.2, ..., 27.0 cm) with the released last phase's clearance cost (-5 with look-ahead), first at the walking lr
# and then at lr 3e-4 with the weight average, as the lineage's last phase (docs/training.md)
PAPER_RANGE = ("--env.terrain.min-step-height", "0.07", "--env.terrain.max-step-height", "0.27")
PAPER = (
    *LINEAGE[:4],
    Phase(name="7-27 cm", until=2400, flags=(*STAIRS_GRID, *PAPER_RANGE, *CLEARANCE_5, "--keep-every", "200")),
    Phase(name="7-27 cm, lr 3e-4, average", until=3000,
          flags=(*STAIRS_GRID, *PAPER_RANGE, *CLEARANCE_5, "--ppo.lr", "3e-4", "--ppo.ema-decay", "0.99",
                 "--keep-every", "200")),
)


def lineage_preset() -> TrainCfg:
    """The released checkpoint's five phases as one declared schedule (training/schedule.py), from scratch.

    ``python recipes/dreamwaqpp.py --preset lineage`` runs them one after another on one run folder, each a resume
    of the one before with its own flags, as the model card of ``checkpoints/dreamwaqpp/`` lists them; run it again
    to continue. It is the schedule, not the run: the released phases ran on earlier code (no action clamp in
    phases 1-4, the TorchRL loss path, other MuJoCo versions) and one draw of it is one draw (docs/experiments.md).
    """
    return dataclasses.replace(cpu_preset(), schedule=LINEAGE, iterations=LINEAGE[-1].until,
                               out_dir="runs/lineage")


def paper_preset() -> TrainCfg:
    """The default: from scratch to the paper's training range in six phases, 3,000 iterations (36.9 M frames).

    ``python recipes/dreamwaqpp.py`` runs the phases of :data:`PAPER` one after another on ``runs/dreamwaqpp``;
    run it again to continue where it stopped (``--max-minutes`` stops it cleanly).
    """
    return dataclasses.replace(cpu_preset(), schedule=PAPER, iterations=PAPER[-1].until)


def large_preset() -> TrainCfg:
    """Paper-sized: 4,096 robots, full-width networks (paper widths); for a big machine or a GPU backend.

    Collection runs in the learner's process by default; ``--collector ray --ray-workers W`` spreads the 4,096
    robots over W Ray workers (4,096 / W each, W a divisor of 4,096), ``--ray-address auto`` on a running cluster.
    ``--env.backend warp --env.warp-device cuda`` steps the physics with MuJoCo Warp on a GPU (``pip install -e
    ".[gpu]"``), with the env, the observation transforms, the networks and the PPO update on that GPU too (untested
    on a GPU so far: docs/scaling.md).
    """
    return dataclasses.replace(
        TrainCfg(), env=dataclasses.replace(TrainCfg().env, num_envs=4096), context=ContextCfg(),
        actor_critic=ActorCriticCfg(), iterations=5000, torch_threads=8,
        out_dir="runs/large",
    )


PRESETS = {"paper": paper_preset, "cpu": cpu_preset, "smoke": smoke_preset, "stairs": stairs_preset,
           "large": large_preset, "lineage": lineage_preset}
DEFAULT_PRESET = "paper"
