"""Exponential moving average of the trained weights (Polyak averaging), kept beside the PPO iterates.

Not in the paper. On this project's CPU budget the policy of one run swings between checkpoints: the 10 cm stair
success of one branch of the stairs phase read 19.5, 7.0, 7.8, 27.3, 22.7, 35.9 and 63.3 % over its last 545
iterations, and uniform averages of those checkpoints' weights read 44.9-56.2 % (``docs/experiments.md``). The
average is only read (evaluation, export, play); PPO keeps stepping the raw weights, so turning it on does not change
the training trajectory.

After every iteration, for each trained parameter theta (Polyak & Juditsky 1992):

    avg <- decay * avg + (1 - decay) * theta

so the mean age of the average is decay / (1 - decay) iterations (0.99: 99 iterations, about 9 minutes of the CPU
preset). The average starts at the weights of the iteration where it was turned on.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import Tensor, nn

from dwqpp.training.checkpoint import read_state, resolve_checkpoint


def polyak_(avg: list[Tensor], new: list[Tensor], decay: float) -> None:
    """In place: ``avg[i] <- decay * avg[i] + (1 - decay) * new[i]`` for every pair (shapes as the parameters)."""
    if not (0.0 <= decay < 1.0):
        raise ValueError(f"decay must be in [0, 1), got {decay}")
    if len(avg) != len(new):
        raise ValueError(f"avg has {len(avg)} tensors, new has {len(new)}")
    torch._foreach_lerp_(avg, new, 1.0 - decay)  # pyright: ignore[reportPrivateImportUsage]


class WeightAverage:
    """The average of ``module``'s trainable parameters, addressed by their ``state_dict`` keys.

    ``state_dict()`` gives the module's full state with the trainable entries replaced by their averages (loads
    into the same module); ``load_state_dict`` restores the averages from such a state. A parameter shared by two
    submodules (so under two keys, as the critic's height encoder in the contrastive head) is averaged once.
    """

    def __init__(self, module: nn.Module, decay: float) -> None:
        if not (0.0 < decay < 1.0):
            raise ValueError(f"decay must be in (0, 1), got {decay}")
        self.module, self.decay = module, decay
        live = module.state_dict(keep_vars=True)
        self.keys = [k for k, v in live.items() if isinstance(v, nn.Parameter) and v.requires_grad]
        if not self.keys:
            raise ValueError("module has no trainable parameters to average")
        first: dict[int, int] = {}                       # id(parameter) -> its slot in avg
        self._slot = [first.setdefault(id(live[k]), len(first)) for k in self.keys]    # key i -> avg[slot[i]]
        self._live = list({id(live[k]): live[k] for k in self.keys}.values())          # unique, in slot order
        self.avg = [p.detach().clone() for p in self._live]

    @torch.no_grad()
    def update(self) -> None:
        polyak_(self.avg, [p.detach() for p in self._live], self.decay)

    def state_dict(self) -> dict[str, Tensor]:
        state = self.module.state_dict()
        for k, i in zip(self.keys, self._slot, strict=True):
            state[k] = self.avg[i].clone()
        return state

    def load_state_dict(self, state: dict[str, Tensor]) -> None:
        missing = [k for k in self.keys if k not in state]
        if missing:
            raise KeyError(f"averaged state lacks {len(missing)} parameters, e.g. {missing[:3]}")
        for k, i in zip(self.keys, self._slot, strict=True):
            self.avg[i].copy_(state[k])


def average_checkpoints(paths: list[str | Path]) -> dict:
    """Uniform average of the weights of several checkpoints of one run (post-hoc weight averaging).

    Every floating-point tensor of ``model`` is averaged (those checkpoints' PPO iterates, not their moving
    averages); everything else (config, optimizer, schedules, ``iteration``) is the last checkpoint's, and a moving
    average it holds is dropped, so evaluate / export / play read the uniform average. Raises if the checkpoints'
    parameters differ in names or shapes.
    """
    if len(paths) < 2:
        raise ValueError(f"need at least 2 checkpoints to average, got {len(paths)}")
    states = [read_state(resolve_checkpoint(p)) for p in paths]
    base = states[-1]
    model = {}
    for k, v in base["model"].items():
        if torch.is_tensor(v) and v.is_floating_point():
            parts = [s["model"].get(k) for s in states]
            if any(p is None or p.shape != v.shape for p in parts):
                raise ValueError(f"{k}: missing or of another shape in one of {[str(p) for p in paths]}")
            model[k] = torch.stack(parts).mean(0)
        else:
            model[k] = v
    base = {k: v for k, v in base.items() if k not in ("model_ema", "ema_decay")}
    base["model"] = model
    base["averaged_from"] = [(str(p), s["iteration"]) for p, s in zip(paths, states, strict=True)]
    return base
