"""Deployed-policy inputs recorded from a checkpoint's own policy on the protocol's stairs (the export's check).

Here rather than in ``training/export.py``: recording runs a scenario of the evaluation, and the export sits below
the evaluation.
"""

from __future__ import annotations

import torch
from torch import Tensor

from dwqpp import keys
from dwqpp.evaluation.runner import checkpoint_policy, scenario_env
from dwqpp.evaluation.scenarios import linear_stairs
from dwqpp.training.build import quadruped
from dwqpp.training.config import TrainCfg
from dwqpp.training.export import input_names


@torch.no_grad()
def recorded_inputs(cfg: TrainCfg, model_state: dict, *, num_robots: int = 8, seconds: float = 4.0,
                    every: int = 20, seed: int = 0, return_actions: bool = False) -> tuple:
    """Deployed-policy inputs recorded while the checkpoint's own policy walks up the protocol's 10 cm stairs.

    ``num_robots`` robots, one sample per robot every ``every`` control steps for ``seconds``: the observations a
    robot feeds the exported policy (unit-scale actions), unlike :func:`example_inputs`' standard normals, whose
    actions reach 10-25 and whose float32 rounding alone differs from float64 by 1e-5 in PyTorch as in ONNX.
    Returns the :func:`contract` inputs, each stacked over samples ([num_robots * samples, ...]), and with
    ``return_actions`` the policy's own action means for them as well ([num_robots * samples, 12]).
    """
    if not (1 <= num_robots <= 4096):
        raise ValueError(f"num_robots must be in [1, 4096], got {num_robots}")
    if every < 1:
        raise ValueError(f"every must be >= 1 control step, got {every}")
    env = scenario_env(cfg, linear_stairs(0.10, seconds=max(seconds, 1.0)), num_robots, seed)
    policy = checkpoint_policy(cfg, model_state)
    names = input_names(cfg)                             # no contract: that compiles a scene for its numbers
    samples: dict[str, list[Tensor]] = {k: [] for k in [*names, keys.LOC]}
    td = env.reset()
    for t in range(round(seconds / quadruped(env).dt)):
        td = policy(td)
        if t % every == 0:
            for k in samples:
                samples[k].append(td[k].clone())
        td = env.step(td)["next"]
    inputs = tuple(torch.cat(samples[k]) for k in names)
    return (inputs, torch.cat(samples[keys.LOC])) if return_actions else inputs
