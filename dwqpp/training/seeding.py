"""Every random generator of a run, by name, from the run's one seed.

A run has one seed (``TrainCfg.seed``; Ray worker i: ``seed + 1000 i``, training/collect.py). Each consumer gets its
own generator so that turning one mechanism off does not shift the draws of the others; :data:`DERIVATIONS` says
how each generator's seed follows from the run's. The offsets are those the released checkpoints were trained with,
kept so that a seed reproduces them draw for draw.

The global torch generator (``torch.manual_seed``) is seeded too: it initialises the networks and draws the
actions of TorchRL's ``ProbabilisticActor``, which takes no generator.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

DERIVATIONS: dict[str, Callable[[int], int]] = {
    "global": lambda s: s,                  # network initialisation, then the actor's action samples
    "env": lambda s: s,                     # commands, physics randomization, spawn, terrain curriculum, terrain
    "delay": lambda s: s * 7919 + 1,        # ProprioDelay
    "proprio_noise": lambda s: s * 7919 + 2,
    "sensor_bias": lambda s: s * 7919 + 3,
    "point_noise": lambda s: s * 7919 + 4,
    "roll_drop": lambda s: s * 7919 + 5,
    "loss": lambda s: s + 101,              # the composed loss (contrastive / versatility sampling)
    "rollout_noise": lambda s: s + 202,     # latent noise and the AdaBoot mask (build.RolloutNoise)
    "shuffle": lambda s: s + 303,           # minibatch permutations
    "failure": lambda s: s + 5,             # evaluation: the exteroception failure mode (Roll-Drop is off there)
}


def derived_seed(seed: int, name: str) -> int:
    """The seed of generator ``name`` in a run seeded with ``seed``."""
    if name not in DERIVATIONS:
        raise KeyError(f"no generator named {name!r}; the run's generators are {', '.join(DERIVATIONS)}")
    return DERIVATIONS[name](seed)


def generator(seed: int, name: str, device: torch.device | str = "cpu") -> torch.Generator:
    """A fresh generator ``name`` of a run seeded with ``seed``, on ``device``."""
    return torch.Generator(device=device).manual_seed(derived_seed(seed, name))


def seed_global(seed: int) -> None:
    """Seed torch's global generator for a run (network initialisation and the actor's action samples)."""
    torch.manual_seed(derived_seed(seed, "global"))
