"""Plain ELU multilayer perceptron, the building block of every network in :mod:`dwqpp.modules`."""

from __future__ import annotations

from itertools import pairwise

from torch import nn


class MLP(nn.Sequential):
    """x -> [Linear -> ELU] x len(hidden) -> Linear (no activation on the output unless ``out_act`` is given).

    Args:
        in_dim: input features.
        hidden: hidden widths, e.g. ``(512, 256, 128)``; ``()`` gives a single Linear.
        out_dim: output features.
        out_act: optional module applied to the output (e.g. ``nn.ELU()``).
    """

    def __init__(self, in_dim: int, hidden: tuple[int, ...], out_dim: int, out_act: nn.Module | None = None) -> None:
        dims = (in_dim, *hidden)
        layers: list[nn.Module] = []
        for d_in, d_out in pairwise(dims):
            layers += [nn.Linear(d_in, d_out), nn.ELU()]
        layers.append(nn.Linear(dims[-1], out_dim))
        if out_act is not None:
            layers.append(out_act)
        super().__init__(*layers)
        self.in_dim, self.out_dim = in_dim, out_dim
